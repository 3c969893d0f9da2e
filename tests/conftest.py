"""Test-session setup shared by all tests: keep ROS 2 off the network.

The environment is set when pytest imports this file, before any test module
imports rclpy, the same way ``shared/ros_env.sh`` sets it: Fast DDS uses shared
memory only (no UDP, no multicast) on a domain id of this session's own (``ROS_DOMAIN_ID`` if set,
else one no other jaw_lab process on the machine holds: :func:`jaw_tasks.ros.domain.claim_domain`,
so two test sessions at once never cross their graphs), and the ament index finds the interface
packages of the running venv.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

os.environ['FASTDDS_BUILTIN_TRANSPORTS'] = 'SHM'
for _name in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY'):
    os.environ.pop(_name, None)
os.environ.setdefault('ROS_LOG_DIR', str(Path(tempfile.gettempdir()) / 'ros_log'))
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)

from jaw_tasks.ros.domain import ensure_domain  # noqa: E402 (after the environment above; imports no rclpy)

ensure_domain()
