"""rclpy nodes of the simulated experiment: ``pjm_sim``, ``pjm_reference``, ``pjm_recorder``.

They wrap the ROS-free :mod:`pjm_sim` modules and share :mod:`pjm_control.nodes.ros_adapters`.
"""
