"""jaw_tasks: experiment tasks, the ROS 2 node graph and its MCAP recording."""
