"""The message and executor helpers of ros_adapters (the parameter helpers: test_ros_params.py)."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from pjm_control import interface as itf
from pjm_control.nodes.ros_adapters import (
    EXECUTOR_KINDS,
    ArrayMessages,
    make_executor,
    matrix_msg,
    message_class,
    vector_msg,
)


def test_array_messages_are_the_bytes_of_vector_msg_and_matrix_msg() -> None:
    arrays = ArrayMessages()
    rng = np.random.default_rng(3)
    for shape in ((8,), (3, 8), (8,), (6, 8), (3, 8), (5,)):  # layouts reused across shapes and calls
        a = rng.normal(size=shape)
        mine, theirs = (arrays.vector(a), vector_msg(a)) if len(shape) == 1 else (arrays.matrix(a), matrix_msg(a))
        assert serialize_message(mine) == serialize_message(theirs), shape


def test_make_executor_knows_the_three_kinds_and_refuses_others() -> None:
    assert EXECUTOR_KINDS == ('events', 'single', 'multi')
    with pytest.raises(ValueError, match="executor 'fastest': use one of events, single, multi"):
        make_executor('fastest')


def test_message_class_is_the_rclpy_class_of_an_interface_type() -> None:
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    assert [message_class(itf.topic(name).msgtype) for name in (itf.CLOCK, itf.JOINT_STATES, itf.EE_POSE,
                                                                  itf.TRUE_JACOBIAN)] == [
        Clock, JointState, PoseStamped, Float64MultiArray]
