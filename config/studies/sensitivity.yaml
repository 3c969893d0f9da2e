# One-at-a-time sensitivity of the paper's outputs to the model's unknowns (data README sections 3.5, 5, 11).
#   jaw-lab study config/studies/sensitivity.yaml
# Baseline: the package's recommended hemi model. Ranges and why:
#   scar stiffness: the paper's 200 N/m halved and doubled (the paper gives the value, not its certainty);
#   scar pre-stretch: the package's 10 mm is a choice; 0 (force-free at IP, as the repository's springs) to 20 mm;
#   scar damping: not given; 0 (repository) to 5 N s/m (five times the package's assumed 1);
#   scar attachment: the cut-face centroid (baseline) vs the two repository points (med_scar, add3DScarTissue);
#   scar model: the repository's three 800 N/m springs anchored at IP (README 3.5);
#   fragment mass: the paper's 126 g vs the repository as coded (200 g) and the intact density (119 g);
#   RMY: both mylohyoid parts (baseline) vs the anterior part only (README 3.3, equally consistent);
#   joint: the paper's bilateral TMJ + posterior wall vs unilateral (as the repository codes them);
#   posterior wall: present (the paper) vs absent (README 11: whether the wall acts during clenching).
study: sensitivity
kind: sensitivity
seed: 0
baseline: {}
parameters:
  model.scar_stiffness_N_per_m: {values: [100.0, 400.0]}
  model.scar_pre_stretch_m: {values: [0.0, 0.005, 0.02]}
  model.scar_damping_Ns_per_m: {values: [0.0, 5.0]}
  model.scar_jaw_point_m: {values: [[0.039704382, 0.0025010928, 0.028764355], [0.04033628, 0.000796583, 0.035401429]]}
  model.scar: {values: [repository]}
  model.fragment_mass: {values: [repo_as_coded_200g, intact_density_119g]}
  model.rmy: {values: [anterior_only]}
  model.joint: {values: [unilateral]}
  model.posterior_wall: {values: [absent]}
tasks:
  - rest_to_open
  - {task: clench_ip, capacity: true}
  - {task: clench_dev10, capacity: true}
  - {task: clench_dev15, capacity: true}
