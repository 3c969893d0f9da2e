# Parameters of the task_streamer node (jaw_tasks/ros/nodes/streamer.py); defaults = the library's.
#   ros2 run jaw_lab task_streamer --ros-args --params-file config/task_streamer.yaml
task_streamer:
  ros__parameters:
    use_sim_time: true
    task: rest_to_open               # rest_to_open, open_to_close, clench_dev15, clench_dev10, clench_ip
    h_s: 0.001                       # time step of the simulation, s
    lookahead_steps: 1               # at tick t_i publish the targets up to t_(i+L); L >= clock period in steps (jaw-lab run: 20)
    min_subscribers: 1               # /jaw/target_pose readers before the first target (jaw-lab run: 2, 3 with markers)
    pace: clock                      # clock: release targets on /clock ticks; wall: every h_s of wall time (real time)
    task_options:
      duration_s: 0.0                # length of the run, s (0: the task default)
      bite_force_N: 0.0              # clench: target bite force, N (0: the paper value)
      force_ramp_s: -1.0             # clench: force ramp time, s (-1: the task default)
    model:                           # model whose postures the task uses (REST depends on it)
      variant: hemi
      fragment_mass: paper_126g
      scar: recommended
      joint: bilateral
      bite_planes: ''
      rmy: both_parts
      gravity: true
      muscle_damping_Ns_per_m: 1.0
      scar_stiffness_N_per_m: ''
      scar_damping_Ns_per_m: ''
      scar_pre_stretch_m: ''
      scar_jaw_point_m: ''
      scar_rest_length_m: ''
      bite_plane_offset_m: 0.0
      tmj_surface: curvilinear         # curvilinear (paper) | planar (40 deg, intact JawDemo)
      posterior_wall: as_joint         # as_joint | unilateral (JawDemo) | absent
      bite_planes_unilateral: false    # one-sided bite planes (ArtiSynth) instead of bilateral (paper)
      lateral_walls: ''                # comma-separated, e.g. 'RLTRL,LLTRL' (intact model)
      lateral_wall_clearance_m: 0.0    # m before a condyle meets its lateral wall
      frame_damping_Ns_per_m: ''       # N s/m ('' = the data's 20)
      frame_damping_Nms_per_rad: ''    # N m s/rad ('' = the data's 2e-4)
      contact_compliance_per_kg: 0.0   # 1/kg; > 0: compliant contact solve for redundant contacts
      rest_posture: equilibrium        # equilibrium (of this model) | data (the data's REST pose, observed)
