"""Test-wide environment: DDS on this host only, a run-unique domain, strict message fields.

Set before any test imports rclpy. A user's own ROS_AUTOMATIC_DISCOVERY_RANGE or ROS_DOMAIN_ID
is respected.
"""

from __future__ import annotations

import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
os.environ['ROS_PYTHON_CHECK_FIELDS'] = '1'

from ros_harness import ros  # noqa: E402, F401 # pyflakes: ignore - the fresh-Context fixture
