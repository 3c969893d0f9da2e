# Parameters of the inverse_controller node (jaw_tasks/ros/nodes/controller.py); defaults = the library's.
#   ros2 run jaw_lab inverse_controller --ros-args --params-file config/inverse_controller.yaml
inverse_controller:
  ros__parameters:
    use_sim_time: true
    h_s: 0.001                       # time step of the simulation it drives, s
    lock_step: true                  # wait for complete targets (true) or track the latest (false)
    target_stream: false             # /jaw/target_pose is a sampled stream at its own rate (motion capture)
    stream:                          # with target_stream (docs/motion_capture.md)
      horizon_s: 0.03                # longest extrapolation past the newest sample, s
      delay_s: 0.0                   # read the stream this much in the past, s
      point: lower_incisor           # body point interpolated and tracked
      rotation_weight_m: 0.0         # rotation against translation, m/rad (0: the preset's)
      monitor: stop                  # plausibility monitor: stop (ERROR), hold (last plausible target) or off
    model:                           # the controller's own model (jaw_sim.model.ModelConfig)
      variant: hemi
      fragment_mass: paper_126g
      scar: recommended
      joint: bilateral
      bite_planes: ''
      rmy: both_parts
      gravity: true
      muscle_damping_Ns_per_m: 1.0
    controller:                      # the tracking QP (jaw_inverse.settings.ControllerConfig); live
      preset: paper
      w_motion: 1.0
      w_force: 1.0
      w_l2: 0.1
      l2_weights: inverse_csa
      w_l1: 0.0
      w_damping: 0.0
      chase_time_s: 0.0
      solver: daqp
      failure_policy: raise
      bounds: ''                     # 'NAME:LOWER:UPPER,...', e.g. 'RSM:0:0.3,LSM:0:0'
      max_target_displacement_m: 0.05
      max_target_force_N: 1000.0
