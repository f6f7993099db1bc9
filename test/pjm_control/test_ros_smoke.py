"""The ROS 2 stack is installed and works: a real rclpy node over Fast DDS, fresh context."""

from __future__ import annotations

import time

import pytest
import rclpy


def test_real_node_publishes_and_receives():
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    context = rclpy.context.Context()
    assert rclpy.init(context=context) is None
    try:
        node = rclpy.create_node('pjm_smoke', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        got = []
        node.create_subscription(Float64MultiArray, 'smoke', got.append, 10)
        pub = node.create_publisher(Float64MultiArray, 'smoke', 10)
        deadline = time.monotonic() + 10.0
        while not got and time.monotonic() < deadline:
            pub.publish(Float64MultiArray(data=[1.0, 2.0]))
            executor.spin_once(timeout_sec=0.05)
        assert got and list(got[0].data) == [1.0, 2.0]
        from geometry_msgs.msg import Vector3
        with pytest.raises(AssertionError, match="'x' field must be of type 'float'"):
            Vector3(x=1)  # ROS_PYTHON_CHECK_FIELDS=1 rejects an int in a float field
        executor.shutdown()
        node.destroy_node()
    finally:
        context.try_shutdown()
