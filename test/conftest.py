"""Test-wide environment: DDS on this host only, a domain nobody else uses, strict message fields.

Set before any test imports rclpy, by the package's one DDS-environment function (a user's own
ROS_AUTOMATIC_DISCOVERY_RANGE or ROS_DOMAIN_ID is respected). The domain's lease is held for the
whole session, so a concurrent `pjm run` or test suite never picks the suite's domain.
"""

from __future__ import annotations

import os

from pjm_sim.engines.common import local_dds_environment

DOMAIN_LEASE = local_dds_environment()  # held until the session ends
os.environ['ROS_PYTHON_CHECK_FIELDS'] = '1'

from ros_harness import ros  # noqa: E402, F401 - the fresh-Context fixture
