"""rclpy nodes of the controller (``pjm_controller``) and the helpers every pjm node shares.

Depends on :mod:`pjm_control` and ROS only; the ROS-free core never imports this package.
"""
