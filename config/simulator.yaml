# Parameters of the simulator node (jaw_tasks/ros/nodes/simulator.py); defaults = the library's (tests/test_ros_graph.py).
#   ros2 run jaw_lab simulator --ros-args --params-file config/simulator.yaml
simulator:
  ros__parameters:
    use_sim_time: true
    h_s: 0.001                       # time step, s
    initial_posture: REST            # IP, OPEN, CLOSE, DEV15, DEV10, REST
    duration_s: 0.5                  # sim time to run, s (0: until stopped); REST->OPEN lasts 0.5 s
    lock_step: true                  # step on /jaw/activations (true) or on the wall clock (false)
    activation_timeout_s: 10.0       # wall time to wait for an answer (real time: the first), s (then: error)
    realtime_wait_s: 0.001           # real time: how long a due step waits for its answer, s (then: late, holds)
    start_timeout_s: 60.0            # wall time to wait for a controller and subscribers, s
    min_subscribers: 1               # matched /jaw/state subscribers before the first step
    clock_period_s: 0.0              # sim time between /clock messages, s (0: every step; jaw-lab run: 10 steps)
    marker_rate_hz: 30.0             # /jaw/markers rate in sim time, Hz (0: off)
    marker_fragment_triangles: 1500  # fragment mesh size of the markers
    diagnostics_period_s: 1.0        # sim time between periodic /jaw/simulator/diagnostics, s (0: only the final)
    actuation_delay_steps: 0         # lock-step: apply each answer this many steps later (a known delay)
    model:                           # the simulated patient (jaw_sim.model.ModelConfig)
      variant: hemi
      fragment_mass: paper_126g
      scar: recommended
      joint: bilateral
      bite_planes: ''                # comma-separated, e.g. 'RBITE' (clench tasks)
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
