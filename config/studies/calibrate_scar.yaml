# Calibrate the scar (the model's biggest unknown, data README §3.5, §11) to the paper's Table 2
# hinge results: jaw-lab study config/studies/calibrate_scar.yaml --out out/calibrate_scar
# The result, paper_calibrated.yaml, is a patient for jaw-lab run/experiments --config.
study: calibrate_scar
kind: fit
seed: 1
h_s: 0.001
patient: {}                          # the paper's hemi model with the recommended scar ...
observations: paper_table2           # ... fitted to Stavness et al. 2010, Table 2 (8 muscles x 5 columns)
parameters:                          # 6 free parameters (bounds: data README §3.5 and the cut face)
  scar_stiffness_N_per_m: [0.0, 400.0]     # paper: 200 N/m
  scar_pre_stretch_m: [0.0, 0.03]          # package choice: 10 mm
  scar_damping_Ns_per_m: [0.0, 50.0]       # paper: "damped", no value
  scar_jaw_point_m[0]: [0.0, 0.03]         # attachment: cut-face centroid (14.5, -35.7, 25.0) mm +- 15 mm
  scar_jaw_point_m[1]: [-0.05, -0.02]
  scar_jaw_point_m[2]: [0.01, 0.04]
columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]
budget: {generations: 12, population: 5, polish_evaluations: 60}
profile: {steps: [0.01, 0.03, 0.1, 0.3], delta_pp: 1.0}
leave_one_out: true
predict: true                        # clenches, capacities, tracking errors: predicted, not fitted
result: paper_calibrated
