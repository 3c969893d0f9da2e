"""jaw_sim: the hemimandibulectomy jaw model and its semi-implicit forward dynamics (no ROS)."""
