# jaw-lab run configuration (library and graph): the defaults, spelled out.
# Units: SI (s, m, N); CSA in mm^2 only inside the paper preset (see docs/controller.md).
h_s: 0.001                      # time step, s, (0, 0.01]
model:                          # the simulated patient
  variant: hemi                 # hemi | intact
  fragment_mass: paper_126g     # paper_126g | repo_as_coded_200g | intact_density_119g
  scar: recommended             # recommended | axial | repository | none (data README 3.5)
  joint: bilateral              # bilateral | unilateral
  bite_planes: []               # tasks add RBITE for clenching
  rmy: both_parts               # both_parts | anterior_only | separate_parts
  gravity: true
  muscle_damping_Ns_per_m: 1.0
  scar_stiffness_N_per_m: null  # per spring and axis, N/m, [0, 4000] (null: the scar set's)
  scar_damping_Ns_per_m: null   # N s/m, [0, 50] (null: the scar set's)
  scar_pre_stretch_m: null      # m, [0, 0.03], scar: recommended or axial (null: the set's 0.01)
  scar_rest_length_m: null      # m, [0, 0.06], scar: axial only (and required by it)
  scar_jaw_point_m: []          # [x, y, z] m, scar: recommended or axial ([]: the cut-face centroid)
  bite_plane_offset_m: 0.0      # bite plane moved down along its normal (a bolus), m, [0, 0.03]
  tmj_surface: curvilinear      # curvilinear (paper) | planar (40 deg, intact JawDemo)
  posterior_wall: as_joint      # as_joint | unilateral (JawDemo) | absent
  bite_planes_unilateral: false # one-sided bite planes (ArtiSynth) instead of bilateral (paper)
  lateral_walls: []             # intact model: RLTRL, LLTRL
  lateral_wall_clearance_m: 0.0 # m, [0, 0.005]
  frame_damping_Ns_per_m: null  # N s/m (null: the data's 20)
  frame_damping_Nms_per_rad: null  # N m s/rad (null: the data's 2e-4)
  contact_compliance_per_kg: 0.0   # 1/kg, [0, 0.01]; > 0: compliant solve for redundant contacts
  rest_posture: equilibrium     # equilibrium (of this model) | data (the data's REST pose; calibrated patients)
controller:                     # the tracking QP (paper Eq. 11)
  preset: paper                 # paper | normalized
  w_motion: 1.0
  w_force: 1.0
  w_l2: 0.1
  l2_weights: inverse_csa       # inverse_csa | uniform
  w_l1: 0.0
  w_damping: 0.0
  chase_time_s: 0.0             # 0: one step (the paper's finite differences)
  solver: active_set            # active_set (compiled) | daqp | osqp | osqp_refined
  failure_policy: raise         # raise | hold_previous
  bounds: {}                    # e.g. {RSP: [0.0, 0.0]} for a missing muscle
  max_target_displacement_m: 0.05
  max_target_force_N: 1000.0
  unilateral_constraints: []    # one-sided (push only, may open): any of RTMJ RPOST LTMJ LPOST RBITE LBITE; solver daqp
  activation_dynamics: none     # none | first_order (QP over excitations; Thelen/Winters, docs/model.md)
  activation_time_constant_s: 0.015
  deactivation_time_constant_s: 0.05
controller_model: null          # null: same as model; a model mapping for mismatch studies
kernel: compiled                # compiled (the whole run in one call; solver active_set, rigid contact) |
                                # fused (one compiled call per step; any solver) | reference (step by step);
                                # same solver: same bits
