"""rclpy nodes of the simulated experiment: ``pjm_sim``, ``pjm_reference``, ``pjm_recorder``.

They wrap the ROS-free :mod:`pjm_sim` modules and share :mod:`pjm_control.nodes.ros_adapters`.
"""

__all__ = ['RECORDER_FAILED', 'RECORDER_READY']

RECORDER_READY = '/pjm_recorder/ready'
"""std_msgs/Empty, depth 1, transient local: a recorder has heard every recorded topic's publisher
(``pjm_sim`` with ``wait_for_recorder`` starts only after it)."""

RECORDER_FAILED = '/pjm_recorder/failed'
"""std_msgs/String, depth 1, transient local: a recorder can no longer record (the reason, one line:
a full disk, a failed write); ``pjm_sim`` then stops the run rather than go on unrecorded."""
