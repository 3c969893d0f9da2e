# Parameters of the mocap_source node (jaw_tasks/ros/nodes/mocap_source.py); see docs/motion_capture.md.
#   ros2 run jaw_lab mocap_source --ros-args --params-file config/mocap_source.yaml -p file:=recording.c3d
mocap_source:
  ros__parameters:
    use_sim_time: true
    file: ''                         # tracking file to replay (.c3d, .trc, .csv, ArtiSynth .art/.txt); or input_topic
    format: auto                     # auto (by suffix), c3d, trc, csv, probe
    length_unit: ''                  # if the file does not declare it: m, cm, mm
    angle_unit: ''                   # CSV rotation vectors, if undeclared: rad, deg
    frame: ''                        # frame of the positions if the file does not say ('' = skull)
    point: ''                        # CSV: body point of the pose positions if the file does not say
    orientation_probe: ''            # ArtiSynth position probe data file: its axis-angle orientation probe
    probe_rate_hz: 0.0               # ArtiSynth probes: sample rate, Hz (0 = shared linear knots, else 100 Hz)
    tracker_to_skull: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]    # x_skull = R x_tracker + p (m): [x, y, z, qx, qy, qz, qw], or 12 (3x4) / 16 (4x4) values row by row
    static_trial_s: 0.0              # markers: the first static_trial_s of the file are a static trial in reference_posture, s (0 = none)
    marker_body_coordinates: ''      # markers: jaw markers' body coordinates, CSV marker,x_mm,y_mm,z_mm ('' = static trial or the file's own)
    skull_marker_coordinates: ''     # with static_trial_s: head markers' skull coordinates (same CSV); the trial fits tracker_to_skull
    reference_posture: IP            # posture of the static trial and of zero displacement
    displacement_of: ''              # pose files: values are displacements of this body point from reference_posture ('' = positions)
    max_gap_s: 0.25                  # longest gap between two samples with a pose that is bridged, s; a longer one is refused
    body_in_rigid_body: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]  # live: jaw body frame in the driver's rigid body
    input_topic: ''                  # live: a driver's geometry_msgs/PoseStamped topic to relay
    max_clock_extrapolation_s: 0.05  # live and pace wall: before the simulation starts, stamps up to this, s
    pace: clock                      # clock: on /clock ticks (lock-step); wall: on the sim clock as the wall runs it
    lookahead_s: 0.05                # pace clock: publish samples up to this far ahead of /clock, s
    min_subscribers: 1               # /jaw/target_pose readers before the first sample
    model:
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
