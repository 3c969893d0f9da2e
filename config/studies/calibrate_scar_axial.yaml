# Does a rest length help? The axial scar (scar: axial, damped along its line; data README §3.5) fitted
# to the paper's Table 2 hinge columns, at the jaw point of the shipped zero-rest-length fit
# (config/patients/paper_calibrated.yaml), a tiny budget: compare its objective with that fit's 5.83 pp.
# jaw-lab study config/studies/calibrate_scar_axial.yaml --out out/calibrate_scar_axial
study: calibrate_scar_axial
kind: fit
seed: 1
h_s: 0.001
patient:                             # the paper's hemi model, axial scar at the calibrated attachment
  scar: axial
  scar_rest_length_m: 0.0
  scar_jaw_point_m: [0.02934321516281202, -0.021083696526642028, 0.02196459410316122]
observations: paper_table2
parameters:                          # 4 free parameters (ranges: jaw_sim/model_config.py, data README §3.5)
  scar_stiffness_N_per_m: [0.0, 400.0]
  scar_pre_stretch_m: [0.001, 0.03]        # stretch beyond the rest length at IP (>= 1 mm: a line)
  scar_rest_length_m: [0.0, 0.06]          # 0: the zero-rest-length spring's elastic force
  scar_damping_Ns_per_m: [0.0, 50.0]       # along the line
columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]
budget: {generations: 4, population: 5, polish_evaluations: 40}
profile: {steps: [0.03, 0.1, 0.3], delta_pp: 1.0}
leave_one_out: false
predict: false
result: paper_calibrated_axial
