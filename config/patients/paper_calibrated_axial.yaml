# paper_calibrated_axial: patient calibrated by study calibrate_scar_axial (seed 1) to the hinge observations;
# objective 2.20 pp RMS over REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE.
# REST is taken as observed (rest_posture: data). Use: jaw-lab run TASK --config THIS_FILE
model:
  scar: axial
  scar_stiffness_N_per_m: 172.65819771570642
  scar_damping_Ns_per_m: 27.352948871263756
  scar_pre_stretch_m: 0.014467919466457995
  scar_rest_length_m: 0.04184068150429523
  scar_jaw_point_m:
  - 0.01787852047742132
  - -0.04014854163968012
  - 0.0250012936841
  rest_posture: data
