# Parameters of the inverse_controller node (jaw_tasks/ros/nodes/controller.py); defaults = the library's.
#   ros2 run jaw_lab inverse_controller --ros-args --params-file config/inverse_controller.yaml
inverse_controller:
  ros__parameters:
    use_sim_time: true
    h_s: 0.001                       # time step of the simulation it drives, s
    lock_step: true                  # wait for complete targets (true) or track the latest (false)
    max_bad_target_frames: 50        # bad /jaw/target_pose frames in a row a run survives (rejected, previous held)
    target_stream: false             # /jaw/target_pose is a sampled stream at its own rate (motion capture)
    stream:                          # with target_stream (docs/motion_capture.md)
      horizon_s: 0.03                # longest extrapolation past the newest sample, s
      delay_s: -1.0                  # read the stream this much in the past, s (-1: real time one measured sample interval, lock-step 0)
      blend_s: 0.02                  # real time: a late sample's correction of an extrapolated target blended in over this, s
      point: lower_incisor           # body point interpolated and tracked
      rotation_weight_m: 0.0         # rotation against translation, m/rad (0: the preset's)
      monitor: stop                  # plausibility monitor: stop (ERROR), hold (last plausible target) or off
      monitor_max_rotation_rad: 0.45       # monitor: largest rotation from IP (target or state), rad
      monitor_max_condyle_shift_m: 0.02    # monitor: largest condyle displacement from IP, m
      monitor_max_incisor_speed_m_s: 1.0   # monitor: largest incisor speed, m/s
      monitor_max_angular_speed_rad_s: 15.0  # monitor: largest angular speed, rad/s
      monitor_max_tracking_error_m: 0.01   # monitor: largest incisor distance from its target, m
      compensate_latency: true       # answer for the step the activations will be applied at (jaw_tasks.core.latency)
      actuation_delay_steps: 0       # known delay between answer and application, steps
      measure_latency: false         # real time: also compensate the lag measured on the wall clock
      step_wait_s: 0.001             # real time: the simulator's realtime_wait_s, s
    model:                           # the controller's own model (jaw_sim.model.ModelConfig)
      variant: hemi
      fragment_mass: paper_126g
      scar: recommended
      joint: bilateral
      bite_planes: ''
      rmy: both_parts
      gravity: true
      muscle_damping_Ns_per_m: 1.0
      scar_stiffness_N_per_m: ''       # per spring and axis, N/m ('' = the scar set's)
      scar_damping_Ns_per_m: ''        # N s/m ('' = the scar set's)
      scar_pre_stretch_m: ''           # m, scar: recommended or axial ('' = the set's 10 mm)
      scar_jaw_point_m: ''             # 'x,y,z' m, scar: recommended or axial ('' = the cut-face centroid)
      scar_rest_length_m: ''           # m, scar: axial only (required there, [0, 0.06])
      bite_plane_offset_m: 0.0         # bite plane moved down along its normal (bolus), m
      tmj_surface: curvilinear         # curvilinear (paper) | planar (40 deg, intact JawDemo)
      posterior_wall: as_joint         # as_joint | unilateral (JawDemo) | absent
      bite_planes_unilateral: false    # one-sided bite planes (ArtiSynth) instead of bilateral (paper)
      lateral_walls: ''                # comma-separated, e.g. 'RLTRL,LLTRL' (intact model)
      lateral_wall_clearance_m: 0.0    # m before a condyle meets its lateral wall
      frame_damping_Ns_per_m: ''       # N s/m ('' = the data's 20)
      frame_damping_Nms_per_rad: ''    # N m s/rad ('' = the data's 2e-4)
      contact_compliance_per_kg: 0.0   # 1/kg; > 0: compliant contact solve for redundant contacts
      rest_posture: equilibrium        # equilibrium (of this model) | data (the data's REST pose, observed)
    controller:                      # the tracking QP (jaw_inverse.settings.ControllerConfig); live
      preset: paper
      w_motion: 1.0
      w_force: 1.0
      w_l2: 0.1
      l2_weights: inverse_csa
      w_l1: 0.0
      w_damping: 0.0
      chase_time_s: 0.0
      solver: active_set             # active_set (compiled, in the node's one kernel call) | daqp | osqp | osqp_refined
      failure_policy: raise
      bounds: ''                     # 'NAME:LOWER:UPPER,...', e.g. 'RSM:0:0.3,LSM:0:0'
      max_target_displacement_m: 0.05
      max_target_force_N: 1000.0
      unilateral_constraints: ''       # 'RTMJ,RPOST,RBITE': these push only (one-sided; solver daqp)
      activation_dynamics: none        # none | first_order (refused in the graph: no excitation topic)
      activation_time_constant_s: 0.015
      deactivation_time_constant_s: 0.05
