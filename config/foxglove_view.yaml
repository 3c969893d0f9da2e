# Parameters of the foxglove_view node (jaw_tasks/ros/nodes/foxglove_view.py): the graph live in Foxglove.
#   ros2 run jaw_lab foxglove_view --ros-args --params-file config/foxglove_view.yaml
#   then in Foxglove: Open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765
foxglove_view:
  ros__parameters:
    use_sim_time: true
    host: 127.0.0.1                  # address the WebSocket server binds to (127.0.0.1: this machine only)
    port: 8765                       # TCP port of the server (0: any free port, logged)
    poll_period_s: 0.01              # forward the received messages every ... s of wall time
