# Parameters of the recorder node (jaw_tasks/ros/nodes/recorder.py).
#   ros2 run jaw_lab recorder --ros-args --params-file config/recorder.yaml -p bag_path:=out/bag
recorder:
  ros__parameters:
    use_sim_time: true
    bag_path: ''                     # bag folder to create (required; must not exist)
    lock_step: true                  # transient-local readers (lock-step graph); false: volatile
    discovery_period_s: 1.0          # search for new topics every ... s of wall time (0: graph topics only)
    compression: zstd                # zstd, lz4 or none
    flush_every_messages: 1000       # close a chunk after this many messages
    flush_interval_s: 0.5            # close a chunk after this much receive time, s
    batch_messages: 64               # hand the queued messages to the writer process when this many are queued
    batch_interval_s: 0.02           # ... or when the oldest was queued this long ago (wall clock), s
    poll_period_s: 0.005             # take the received messages every ... s of wall time
