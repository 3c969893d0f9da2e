# Issue 27: the paper's tasks with bilateral vs one-sided joints and bite plane, without vs with
# excitation-activation dynamics (docs/controller.md "One-sided constraints and activation dynamics").
#   jaw-lab study config/studies/one_sided_activation.yaml
# Patients (the plant): the package's hemi model and the shipped calibrated patient whose bilateral TMJ
# pulls (config/patients/paper_calibrated_axial.yaml), each with the paper's bilateral constraints and
# with a joint, posterior wall and bite plane that only push (model.joint: unilateral,
# bite_planes_unilateral). Controllers: the paper's QP, the one-sided QP (solver daqp), each without and
# with first-order activation dynamics (Thelen/Winters, 15/50 ms). A plant and a controller that
# disagree (e.g. the paper's QP on a one-sided jaw) are mismatch runs: what the bilateral assumption
# costs a jaw whose joint cannot pull.
study: one_sided_activation
kind: runs
seed: 0
kernel: fused   # the one-sided QP and activation dynamics run in the fused loop, with daqp (as measured)
patients:
  - name: hemi
    model: {}
  - name: hemi_one_sided
    model: {joint: unilateral, bite_planes_unilateral: true}
  - name: calibrated_axial
    model: &axial
      scar: axial
      scar_stiffness_N_per_m: 172.65819771570642
      scar_damping_Ns_per_m: 27.352948871263756
      scar_pre_stretch_m: 0.014467919466457995
      scar_rest_length_m: 0.04184068150429523
      scar_jaw_point_m: [0.01787852047742132, -0.04014854163968012, 0.0250012936841]
      rest_posture: data
  - name: calibrated_axial_one_sided
    model:
      <<: *axial
      joint: unilateral
      bite_planes_unilateral: true
controllers:
  - name: paper
    settings: {solver: daqp}
  - name: one_sided
    settings: {solver: daqp, unilateral_constraints: [RTMJ, RPOST, RBITE]}
  - name: paper_activation
    settings: {solver: daqp, activation_dynamics: first_order}
  - name: one_sided_activation
    settings: {solver: daqp, unilateral_constraints: [RTMJ, RPOST, RBITE], activation_dynamics: first_order}
tasks:
  - rest_to_open
  - open_to_close
  - clench_dev15
  - clench_dev10
  - clench_ip
  - clench_release
  - wide_open
  - {task: clench_dev15, capacity: true}
  - {task: clench_ip, capacity: true}
