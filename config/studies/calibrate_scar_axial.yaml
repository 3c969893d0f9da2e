# The axial scar (scar: axial, damped along its line; data README §3.5) fitted from scratch with six free
# parameters, on the budget with which config/studies/calibrate_scar.yaml fits the zero-rest-length spring
# (its objective: 5.83 pp). jaw-lab study config/studies/calibrate_scar_axial.yaml --out out/calibrate_scar_axial
# The result, paper_calibrated_axial.yaml, is shipped as config/patients/paper_calibrated_axial.yaml.
study: calibrate_scar_axial
kind: fit
seed: 1
h_s: 0.001
patient:                             # the paper's hemi model with the axial scar at the cut-face centroid
  scar: axial
  scar_rest_length_m: 0.0
observations: paper_table2
parameters:                          # 6 free parameters; the jaw point's z stays at the centroid (25.0 mm)
  scar_stiffness_N_per_m: [0.0, 400.0]
  scar_pre_stretch_m: [0.001, 0.03]        # stretch beyond the rest length at IP (>= 1 mm: a line)
  scar_rest_length_m: [0.0, 0.06]
  scar_damping_Ns_per_m: [0.0, 50.0]       # along the line
  scar_jaw_point_m[0]: [0.0, 0.03]         # the bounds of calibrate_scar.yaml
  scar_jaw_point_m[1]: [-0.05, -0.02]
columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]
budget: {generations: 12, population: 5, polish_evaluations: 60}
profile: {steps: [0.01, 0.03, 0.1, 0.3], delta_pp: 1.0}
leave_one_out: true
predict: true                        # clenches, capacities, tracking errors: predicted, not fitted
result: paper_calibrated_axial
