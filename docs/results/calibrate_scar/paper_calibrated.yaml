# paper_calibrated: patient calibrated by study calibrate_scar (seed 1) to the hinge observations;
# objective 5.83 pp RMS over REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE.
# REST is taken as observed (rest_posture: data). Use: jaw-lab run TASK --config THIS_FILE
model:
  scar_stiffness_N_per_m: 43.67917150985988
  scar_damping_Ns_per_m: 35.72988311514483
  scar_pre_stretch_m: 0.02850655788022818
  scar_jaw_point_m:
  - 0.02934321516281202
  - -0.021083696526642028
  - 0.02196459410316122
  rest_posture: data
