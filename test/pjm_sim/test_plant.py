"""Tests of the PyBullet plant :mod:`pjm_sim.plant` (no ROS).

The forward kinematics is checked against an analytic model written here from the published
youBot numbers (youbot_description: joint origins and axes; wheel radius and caster offset for
the base height; gripper palm and finger offsets for the fingertip point), independent of the
URDF file.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator

import numpy as np
import pybullet_data
import pytest

from pjm_control.controller_params import YOUBOT_JOINT_NAMES
from pjm_control.errors import ParameterError
from pjm_sim.plant import (
    DEFAULT_EE_LINK,
    DEFAULT_URDF,
    YOUBOT_Q0,
    InvalidCommandError,
    InvalidConfigError,
    ModelError,
    PhysicsParams,
    Simulator,
    SimulatorClosedError,
    SimulatorError,
)
from pjm_sim.run_config import SimParams

DEG = math.pi / 180.0
N = 8

# ----------------------------------------------------------------- published youBot numbers
BASE_HEIGHT = 0.0475 + 0.034  # wheel radius + wheel centre below base_link [m]
ARM_MOUNT = (0.143, 0.0, 0.046)  # arm_link_0 on base_link
# (translation, fixed rotation axis, fixed angle, joint axis sign) of arm joints 1..5
ARM = (
    ((0.024, 0.0, 0.096), 'z', 170.0 * DEG, -1.0),
    ((0.033, 0.0, 0.019), 'y', -65.0 * DEG, +1.0),
    ((0.0, 0.0, 0.155), 'y', 146.0 * DEG, +1.0),
    ((0.0, 0.0, 0.135), 'y', -102.5 * DEG, +1.0),
    ((-0.002, 0.0, 0.130), 'z', 167.5 * DEG, -1.0),
)
FINGERTIP = (0.004, 0.0, 0.046 + 0.0329)  # in arm_link_5: finger origin + finger length
LOWER = np.array([-10.0, -10.0, -2 * math.pi, 0.0, 0.0, -297 * DEG, 0.0, 0.0])
UPPER = np.array([10.0, 10.0, 2 * math.pi, 338 * DEG, 155 * DEG, 0.0, 205 * DEG, 335 * DEG])
VMAX = np.array([0.8, 0.8, 1.0] + [math.pi / 2] * 5)

IIWA_URDF = os.path.join(pybullet_data.getDataPath(), 'kuka_iiwa', 'model.urdf')


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == 'z':
        r = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    elif axis == 'y':
        r = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    else:
        raise ValueError(axis)
    t = np.eye(4)
    t[:3, :3] = r
    return t


def _trans(p: tuple[float, float, float]) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = p
    return t


def analytic_ee(q: np.ndarray) -> np.ndarray:
    """World position of the fingertip centre from the published youBot numbers."""
    t = _trans((q[0], q[1], BASE_HEIGHT)) @ _rot('z', q[2]) @ _trans(ARM_MOUNT)
    for (p, axis, fixed, sign), qi in zip(ARM, q[3:]):
        t = t @ _trans(p) @ _rot(axis, fixed) @ _rot(axis, sign * qi)
    return (t @ np.array([*FINGERTIP, 1.0]))[:3]


def random_q(rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
    lo = np.array([-2.0, -2.0, -math.pi, *LOWER[3:]]) + margin
    hi = np.array([2.0, 2.0, math.pi, *UPPER[3:]]) - margin
    return rng.uniform(lo, hi)


# ----------------------------------------------------------------- fixtures


@pytest.fixture
def sim() -> Iterator[Simulator]:
    s = Simulator()
    yield s
    s.close()


@pytest.fixture
def iiwa() -> Iterator[Simulator]:
    s = Simulator(SimParams(urdf_path=IIWA_URDF, ee_link='lbr_iiwa_link_7'))
    yield s
    s.close()


def fd_jacobian(s: Simulator, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    jac = np.zeros((3, s.n_joints))
    for i in range(s.n_joints):
        dq = np.zeros(s.n_joints)
        dq[i] = h
        jac[:, i] = (s.reset(q0=q + dq).ee_position - s.reset(q0=q - dq).ee_position) / (2 * h)
    return jac


# ----------------------------------------------------------------- model


def test_youbot_joints_and_limits(sim: Simulator) -> None:
    assert sim.joint_names == YOUBOT_JOINT_NAMES
    assert sim.n_joints == N
    assert sim.sample_time == pytest.approx(0.01)
    np.testing.assert_allclose(sim.lower_limits, LOWER, atol=1e-12)
    np.testing.assert_allclose(sim.upper_limits, UPPER, atol=1e-12)
    np.testing.assert_allclose(sim.velocity_limits, VMAX, atol=1e-12)
    assert sim.ee_link == DEFAULT_EE_LINK
    assert DEFAULT_URDF.is_file()


def test_default_q0_is_inside_limits_and_well_conditioned(sim: Simulator) -> None:
    st = sim.state
    q0 = np.array(YOUBOT_Q0)
    np.testing.assert_array_equal(st.q, q0)
    assert np.all(q0 - sim.lower_limits >= 0.5) and np.all(sim.upper_limits - q0 >= 0.5)
    assert 0.3 <= st.ee_position[0] <= 0.5  # in front of the platform centre
    assert abs(st.ee_position[1]) < 1e-9
    assert 0.3 <= st.ee_position[2] <= 0.5  # above the floor
    arm = st.jacobian[:, 3:]
    assert np.linalg.svd(arm, compute_uv=False).min() > 0.1  # arm alone can move x, y, z
    assert abs(arm[2, 1]) > 0.1  # arm_joint_2 moves the end effector in z


def test_forward_kinematics_matches_analytic_model(sim: Simulator) -> None:
    rng = np.random.default_rng(20230101)
    errs = []
    for _ in range(100):
        q = random_q(rng, margin=0.0)
        st = sim.reset(q0=q)
        np.testing.assert_allclose(st.q, q, atol=1e-12)
        errs.append(np.linalg.norm(st.ee_position - analytic_ee(q)))
    assert max(errs) < 1e-3  # measured ~1e-15 m


def test_jacobian_matches_finite_differences(sim: Simulator) -> None:
    rng = np.random.default_rng(7)
    for q in [np.array(YOUBOT_Q0)] + [random_q(rng, margin=0.01) for _ in range(4)]:
        jac = sim.reset(q0=q).jacobian
        assert jac.shape == (3, N)
        np.testing.assert_allclose(jac, fd_jacobian(sim, q), atol=1e-4)


def test_jacobian_matches_analytic_derivative(sim: Simulator) -> None:
    q = np.array(YOUBOT_Q0)
    h = 1e-6
    num = np.column_stack(
        [(analytic_ee(q + h * e) - analytic_ee(q - h * e)) / (2 * h) for e in np.eye(N)]
    )
    np.testing.assert_allclose(sim.state.jacobian, num, atol=1e-6)


# ----------------------------------------------------------------- velocity control


def test_velocity_tracking(sim: Simulator) -> None:
    """dq equals the command after a few steps; measured error ~1e-15 (exact MLCP solver)."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        sim.reset()
        cmd = rng.uniform(-0.9, 0.9, N) * VMAX
        for _ in range(3):
            prev = sim.step(cmd)
        st = sim.step(cmd)
        np.testing.assert_allclose(st.dq, cmd, atol=1e-9)
        np.testing.assert_allclose((st.q - prev.q) / sim.sample_time, cmd, atol=1e-9)
        nu = (st.ee_position - prev.ee_position) / sim.sample_time
        np.testing.assert_allclose(nu, prev.jacobian @ cmd, atol=0.02)  # first-order model


def test_zero_command_holds_pose_against_gravity(sim: Simulator) -> None:
    q0 = sim.state.q.copy()
    for _ in range(200):
        st = sim.step(np.zeros(N))
    np.testing.assert_allclose(st.q, q0, atol=1e-9)
    assert st.time == pytest.approx(2.0)


def test_velocity_limits_are_enforced(sim: Simulator) -> None:
    cmd = np.array([5.0, -5.0, 5.0, 5.0, -5.0, 5.0, -5.0, 5.0])
    sim.reset(q0=np.array([0, 0, 0, 2.9, 1.3, -2.5, 1.8, 2.9]))
    prev = sim.step(cmd)
    np.testing.assert_allclose(sim.applied_command, np.sign(cmd) * VMAX)
    st = sim.step(cmd)
    np.testing.assert_allclose(st.dq, np.sign(cmd) * VMAX, atol=1e-9)
    np.testing.assert_allclose(st.q - prev.q, np.sign(cmd) * VMAX * sim.sample_time, atol=1e-9)


@pytest.mark.parametrize('joint', range(N))
@pytest.mark.parametrize('direction', [-1.0, 1.0])
def test_position_limits_hold(sim: Simulator, joint: int, direction: float) -> None:
    limit = UPPER[joint] if direction > 0 else LOWER[joint]
    q0 = np.array(YOUBOT_Q0)
    q0[joint] = limit - direction * 0.05  # start 0.05 inside the limit
    st = sim.reset(q0=q0)
    cmd = np.zeros(N)
    cmd[joint] = direction * VMAX[joint]
    others = [i for i in range(N) if i != joint]
    for _ in range(30):  # >= 0.3 s at full speed: well past the limit
        st = sim.step(cmd)
        assert LOWER[joint] - 1e-9 <= st.q[joint] <= UPPER[joint] + 1e-9
    assert st.q[joint] == pytest.approx(limit, abs=1e-9)
    assert abs(st.dq[joint]) < 1e-6
    np.testing.assert_allclose(st.q[others], q0[others], atol=1e-6)
    # Commanding back moves the joint off the limit at the commanded speed.
    sim.step(-cmd)
    st = sim.step(-cmd)
    assert direction * (limit - st.q[joint]) > 0.5 * VMAX[joint] * sim.sample_time
    assert st.dq[joint] == pytest.approx(-cmd[joint], abs=1e-3)


# ----------------------------------------------------------------- determinism


def _run(s: Simulator, q0: np.ndarray, cmds: np.ndarray) -> list:
    states = [s.reset(q0=q0)]
    states += [s.step(c) for c in cmds]
    return states


def _assert_identical(a: list, b: list) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.time == y.time
        for name in ('q', 'dq', 'ee_position', 'ee_orientation', 'jacobian'):
            assert np.array_equal(getattr(x, name), getattr(y, name)), name


def test_deterministic_across_instances_and_resets(sim: Simulator) -> None:
    rng = np.random.default_rng(11)
    cmds = rng.uniform(-1.5, 1.5, (60, N))  # some exceed velocity and position limits
    q0 = np.array(YOUBOT_Q0)
    q0[6] = UPPER[6] - 0.05
    first = _run(sim, q0, cmds)
    _run(sim, np.array(YOUBOT_Q0), cmds[::-1])  # something different in between
    again = _run(sim, q0, cmds)
    _assert_identical(first, again)
    with Simulator() as other:
        _assert_identical(first, _run(other, q0, cmds))


def test_two_simulators_are_independent(sim: Simulator) -> None:
    other = Simulator()
    try:
        q_other = other.state.q.copy()
        for _ in range(10):
            sim.step(np.full(N, 0.2))
        assert np.array_equal(other.state.q, q_other)
        np.testing.assert_allclose(other.step(np.zeros(N)).q, q_other, atol=1e-12)
        assert not np.allclose(sim.state.q, q_other)
    finally:
        other.close()
    sim.step(np.zeros(N))  # still alive after the other one closed


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize('index', [0, 4, 7])
def test_non_finite_command_is_rejected(sim: Simulator, bad: float, index: int) -> None:
    cmd = np.zeros(N)
    cmd[index] = bad
    before = sim.state
    with pytest.raises(InvalidCommandError) as info:
        sim.step(cmd)
    msg = str(info.value)
    assert YOUBOT_JOINT_NAMES[index] in msg
    assert f'index {index}' in msg
    assert repr(bad) in msg
    assert info.value.joints[0][:2] == (index, YOUBOT_JOINT_NAMES[index])
    assert sim.state is before  # nothing happened


@pytest.mark.parametrize('cmd', [np.zeros(7), np.zeros(9), np.zeros((2, 8)), [], 'fast', None])
def test_wrong_length_command_is_rejected(sim: Simulator, cmd: object) -> None:
    with pytest.raises(InvalidCommandError, match='8|omega'):
        sim.step(cmd)  # type: ignore[arg-type]


def test_errors_are_value_errors() -> None:
    assert issubclass(InvalidCommandError, SimulatorError)
    assert issubclass(InvalidCommandError, ValueError)
    assert issubclass(InvalidConfigError, ValueError)


@pytest.mark.parametrize(
    ('kwargs', 'field'),
    [
        ({'sample_time': 0.0}, 'sample_time'),
        ({'sample_time': -0.01}, 'sample_time'),
        ({'sample_time': math.nan}, 'sample_time'),
        ({'substeps': 0}, 'substeps'),
        ({'substeps': 2.5}, 'substeps'),
        ({'sample_time': 2.0}, 'sample_time'),  # SimParams' bound (0, 1]
        ({'substeps': 1001}, 'substeps'),
        ({'gui': 'yes'}, 'gui'),
        ({'q0': (0.0, math.nan)}, r'q0\[1\]'),
    ],
)
def test_plant_parameters_are_the_pjm_sim_parameters(kwargs: dict, field: str) -> None:
    """The plant takes SimParams: a bad value is refused by the parameter set, naming the field."""
    with pytest.raises(ParameterError, match=f'^{field}: '):
        SimParams(**kwargs)


@pytest.mark.parametrize(
    ('kwargs', 'field'),
    [
        ({'max_force_scale': 0.0}, 'max_force_scale'),
        ({'gravity': -1.0}, 'gravity'),
        ({'gravity': 9}, 'gravity'),
        ({'solver_iterations': 0}, 'solver_iterations'),
        ({'exact_solver': 1}, 'exact_solver'),
    ],
)
def test_physics_validation_names_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=f'^{field}: '):
        PhysicsParams(**kwargs)


def test_physics_constants_reach_pybullet() -> None:
    """Motors too weak to hold the arm: it sags under gravity, and stays put without it."""
    weak = 1e-6
    with Simulator(physics=PhysicsParams(max_force_scale=weak)) as s:
        q0 = s.state.q.copy()
        for _ in range(20):
            st = s.step(np.zeros(N))
        assert np.abs(st.q - q0).max() > 1e-3
        with Simulator() as default:  # max_force_scale 10
            np.testing.assert_allclose(s.max_forces, default.max_forces * (weak / 10.0), rtol=1e-12)
    with Simulator(physics=PhysicsParams(max_force_scale=weak, gravity=0.0)) as s:
        q0 = s.state.q.copy()
        for _ in range(20):
            st = s.step(np.zeros(N))
        np.testing.assert_allclose(st.q, q0, atol=1e-9)


def test_reset_rejects_bad_q0(sim: Simulator) -> None:
    q = np.array(YOUBOT_Q0)
    q[5] = 0.1  # arm_joint_3 must be <= 0
    with pytest.raises(InvalidConfigError, match=r"arm_joint_3.*index 5"):
        sim.reset(q0=q)
    with pytest.raises(InvalidConfigError, match='8'):
        sim.reset(q0=np.zeros(3))
    with pytest.raises(InvalidConfigError, match='base_x'):
        sim.reset(q0=[math.nan] + list(YOUBOT_Q0[1:]))
    with pytest.raises(InvalidConfigError, match='^q0: expected 8 joint positions, got 7'):
        Simulator(SimParams(q0=(0.0,) * 7))
    with Simulator(SimParams(q0=(0.0,) * 8)) as s:  # zeros are at/inside every youBot limit
        np.testing.assert_array_equal(s.state.q, np.zeros(N))
        np.testing.assert_array_equal(s.reset().q, np.zeros(N))


def test_bad_model_is_rejected(tmp_path: object) -> None:
    with pytest.raises(InvalidConfigError, match="^urdf_path: '/nonexistent/robot.urdf': no such file"):
        Simulator(SimParams(urdf_path='/nonexistent/robot.urdf'))
    with pytest.raises(ModelError, match='not found'):
        Simulator(SimParams(urdf_path=str(tmp_path)))  # a directory
    with pytest.raises(ModelError, match='no_such_link'):
        Simulator(SimParams(ee_link='no_such_link'))


# ----------------------------------------------------------------- API details


def test_state_arrays_are_read_only(sim: Simulator) -> None:
    st = sim.step(np.zeros(N))
    for a in (st.q, st.dq, st.ee_position, st.ee_orientation, st.jacobian):
        with pytest.raises(ValueError):
            a[0] = 1.0
    assert st.ee_orientation.shape == (4,)
    assert np.linalg.norm(st.ee_orientation) == pytest.approx(1.0)


def test_reset_restarts_time(sim: Simulator) -> None:
    sim.step(np.zeros(N))
    st = sim.reset()
    assert st.time == 0.0
    assert np.array_equal(st.dq, np.zeros(N))
    assert sim.step(np.zeros(N)).time == pytest.approx(sim.sample_time)


def test_close_is_idempotent_and_final() -> None:
    with Simulator() as s:
        s.step(np.zeros(N))
    s.close()
    with pytest.raises(SimulatorClosedError):
        s.step(np.zeros(N))
    with pytest.raises(SimulatorClosedError):
        s.reset()


def test_custom_sample_time_and_substeps() -> None:
    with Simulator(SimParams(sample_time=0.05, substeps=10)) as s:
        cmd = np.zeros(N)
        cmd[0] = 0.5
        st = s.step(cmd)
        assert st.time == pytest.approx(0.05)
        assert st.q[0] == pytest.approx(0.025, abs=1e-9)


# ----------------------------------------------------------------- another robot


def test_kuka_iiwa_works(iiwa: Simulator) -> None:
    assert iiwa.n_joints == 7
    assert iiwa.joint_names[0] == 'lbr_iiwa_joint_1'
    st = iiwa.state
    np.testing.assert_array_equal(st.q, np.zeros(7))  # zeros are inside the iiwa limits
    assert st.jacobian.shape == (3, 7)
    q = np.array([0.3, 0.5, -0.2, -1.0, 0.4, 0.8, 0.1])
    # lbr_iiwa_link_7 has a non-zero inertial origin: ee_position and the Jacobian must still
    # refer to the same point (the link frame origin).
    np.testing.assert_allclose(iiwa.reset(q0=q).jacobian, fd_jacobian(iiwa, q), atol=1e-4)
    iiwa.reset(q0=q)
    cmd = np.full(7, 0.3)
    for _ in range(3):
        st = iiwa.step(cmd)
    np.testing.assert_allclose(st.dq, cmd, atol=1e-9)


# ----------------------------------------------------------------- commanded and held joints

PANDA_URDF = os.path.join(pybullet_data.getDataPath(), 'franka_panda', 'panda.urdf')
PANDA_ARM = tuple(f'panda_joint{i}' for i in range(1, 8))
PANDA_FINGERS = ('panda_finger_joint1', 'panda_finger_joint2')


@pytest.fixture(scope='module')
def panda() -> Iterator[Simulator]:
    """The Panda commanding its 7 arm joints, fingers held half open, q0 by name."""
    s = Simulator(SimParams(urdf_path=PANDA_URDF, ee_link='panda_grasptarget', command_joints=PANDA_ARM,
                            q0_joints=('panda_joint2', 'panda_joint4') + PANDA_FINGERS,
                            q0=(-0.785, -2.356, 0.02, 0.02)))
    yield s
    s.close()


def test_q0_by_name_sets_only_the_named_joints(panda: Simulator) -> None:
    assert panda.joint_names == PANDA_ARM + PANDA_FINGERS
    assert panda.command_joints == PANDA_ARM and panda.n_commands == 7
    q = panda.reset().q
    expected = np.zeros(9)
    expected[[1, 3, 7, 8]] = (-0.785, -2.356, 0.02, 0.02)  # unnamed: 0, inside every Panda range
    np.testing.assert_array_equal(q, expected)


def test_held_joints_stay_put_while_the_commanded_ones_move(panda: Simulator) -> None:
    st = panda.reset()
    q0 = st.q.copy()
    for k in range(200):  # 2 s of large, changing arm motion (gravity, coupling on the fingers)
        st = panda.step(0.4 * np.sin(np.arange(7) + 0.05 * k))
    assert np.abs(st.q[:7] - q0[:7]).max() > 0.1  # the arm moved
    np.testing.assert_allclose(st.q[7:], q0[7:], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(st.dq[7:], 0.0, atol=1e-12)
    np.testing.assert_array_equal(panda.applied_command[7:], 0.0)


def test_command_order_is_command_joints_not_urdf_order() -> None:
    reversed_arm = tuple(reversed(PANDA_ARM))
    with Simulator(SimParams(urdf_path=PANDA_URDF, ee_link='panda_grasptarget', command_joints=reversed_arm,
                             q0_joints=('panda_joint4',) + PANDA_FINGERS, q0=(-1.0, 0.02, 0.02))) as s:
        s.reset()
        cmd = np.zeros(7)
        cmd[0] = 0.3  # panda_joint7
        st = s.step(cmd)
        assert st.q[6] == pytest.approx(0.003, abs=1e-9)
        np.testing.assert_allclose(st.q[:6], s.default_q0[:6], atol=1e-12)
        # The true Jacobian has one column per commanded joint, in command order; the finger's
        # true column (held, not commanded) is not in it.
        full = fd_jacobian(s, np.array(st.q))
        np.testing.assert_allclose(s.reset(q0=st.q).jacobian, full[:, [6, 5, 4, 3, 2, 1, 0]], atol=1e-4)
        assert s.reset().jacobian.shape == (3, 7)


def test_wrong_length_command_is_refused_naming_command_joints(panda: Simulator) -> None:
    panda.reset()
    with pytest.raises(InvalidCommandError, match=r"shape \(7,\) for command_joints \['panda_joint1'"):
        panda.step(np.zeros(9))
    with pytest.raises(InvalidCommandError, match="'panda_joint3' \\(index 2\\) = nan"):
        panda.step([0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'command_joints': ('panda_joint1', 'nope')},
     r"^command_joints\[1\]: 'nope' is not a movable joint of panda\.urdf; its movable joints: \['panda_joint1'"),
    ({'command_joints': ('panda_joint1', 'panda_joint1')}, r"^command_joints\[1\]: 'panda_joint1' is given twice"),
    ({'q0_joints': ('panda_hand_joint',), 'q0': (0.0,)}, r"^q0_joints\[0\]: 'panda_hand_joint' is not a movable"),
    ({'q0_joints': ('panda_joint1',), 'q0': (0.0, 1.0)}, r'^q0_joints: names 1 joints but q0 has 2 values'),
    ({'q0_joints': ('panda_joint4',), 'q0': (1.0,)}, r"joint 'panda_joint4' \(index 3\) = 1\.0 is outside its limits"),
])
def test_bad_joint_lists_are_refused_in_one_line(kwargs: dict[str, object], match: str) -> None:
    """Names and pairing are SimParams' rules, joints of the robot and limits the plant's."""
    with pytest.raises((InvalidConfigError, ParameterError), match=match) as info:
        Simulator(SimParams(urdf_path=PANDA_URDF, ee_link='panda_grasptarget', **kwargs))  # type: ignore[arg-type]
    assert '\n' not in str(info.value)
