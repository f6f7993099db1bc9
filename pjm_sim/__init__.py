"""pjm_sim: the simulated experiment around the controller (plant, scenarios, recording, engines, report).

ROS-free except :mod:`pjm_sim.nodes` (its rclpy nodes) and :mod:`pjm_sim.engines.ros`; it depends
on :mod:`pjm_control`, never the reverse.
"""
