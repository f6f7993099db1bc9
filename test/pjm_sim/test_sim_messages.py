"""The bytes the ``pjm_sim`` node publishes (ROS-free): the factory's messages through rosbags, state by state."""

from __future__ import annotations

import numpy as np
import pytest

from pjm_control import interface as itf
from pjm_sim.plant import Simulator
from pjm_sim.recording import MessageFactory, deserialize, serialize
from pjm_sim.run_config import SimParams
from pjm_sim.sim_messages import STATE_TOPICS, SimMessages, start_line
from pjm_sim.visualization import RobotModel

F = MessageFactory


def _messages(params: SimParams) -> tuple[Simulator, SimMessages, RobotModel]:
    sim = Simulator(params)
    model = RobotModel.from_urdf(sim.urdf_path, frame_id=params.frame_id)
    return sim, SimMessages(sim=sim, params=params, model=model), model


def _type(name: str) -> str:
    return itf.topic(name).msgtype


def test_a_state_is_the_factory_messages_in_publishing_order() -> None:
    params = SimParams()
    sim, messages, model = _messages(params)
    try:
        sim.reset()
        s = sim.step(np.full(sim.n_commands, 0.1))
        t = itf.step_stamp_ns(1, params.sample_time)
        assert messages.topics == STATE_TOPICS
        expected = [serialize(F.clock(t), _type(itf.CLOCK)),
                    serialize(F.joint_state(t, sim.joint_names, s.q, s.dq), _type(itf.JOINT_STATES)),
                    serialize(F.pose_stamped(t, 'odom', s.ee_position, s.ee_orientation), _type(itf.EE_POSE)),
                    serialize(F.matrix_msg(s.jacobian), _type(itf.TRUE_JACOBIAN))]
        assert messages.state(1, s) == expected
        transforms = model.transforms(dict(zip(sim.joint_names, s.q.tolist())))
        assert messages.tf(1, s) == serialize(F.tf_message(t, transforms), _type(itf.TF))
        assert messages.static_tf() == serialize(F.tf_message(0, model.static_transforms()), _type(itf.TF_STATIC))
        assert deserialize(messages.description(), _type(itf.ROBOT_DESCRIPTION)).data == model.description
    finally:
        sim.close()


def test_a_measuring_plant_adds_the_truth_and_task_pose_the_6_row_jacobian() -> None:
    params = SimParams(ee_position_noise_std=1e-3, noise_seed=3, task='pose')
    sim, messages, _ = _messages(params)
    try:
        s = sim.reset()
        assert messages.topics == (*STATE_TOPICS, itf.TRUE_EE_POSE)
        data = messages.state(0, s)
        truth = deserialize(data[4], _type(itf.TRUE_EE_POSE)).pose.position
        np.testing.assert_array_equal([truth.x, truth.y, truth.z], sim.true_state.ee_position)
        assert not np.array_equal(s.ee_position, sim.true_state.ee_position)  # the measured one is noisy
        jacobian = deserialize(data[3], _type(itf.TRUE_JACOBIAN))
        assert [d.size for d in jacobian.layout.dim] == [6, sim.n_commands]
        np.testing.assert_array_equal(jacobian.data, sim.pose_jacobian(sim.true_state.q).ravel())
    finally:
        sim.close()


@pytest.mark.parametrize('duration, live_tf, tail', [
    (0.0, True, ', Ts = 0.01 s, realtime'),
    (2.0, False, ', Ts = 0.01 s, realtime, duration 2 s; tf2_msgs is not importable: no live /tf'),
])
def test_the_start_line_names_the_joints_the_mode_and_the_duration(duration, live_tf, tail) -> None:
    params = SimParams(duration=duration)
    with Simulator(params) as sim:
        line = start_line(sim=sim, params=params, live_tf=live_tf)
    assert line == f'{sim.n_commands} commanded joints {list(sim.command_joints)}' + tail


def test_the_start_line_names_the_held_joints() -> None:
    arm = [f'panda_joint{i}' for i in range(1, 8)]
    params = SimParams(urdf_path='franka_panda/panda.urdf', ee_link='panda_grasptarget', command_joints=tuple(arm))
    with Simulator(params) as sim:
        line = start_line(sim=sim, params=params, live_tf=True)
    assert line.startswith(f"7 commanded joints {arm}, held ['panda_finger_joint1', 'panda_finger_joint2'], Ts")
