"""The viewer topics: what a run's bag holds for RViz / Foxglove, decoded as they would decode it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from pjm_control import interface as itf
from pjm_sim.engines.core import run_core
from pjm_sim.plant import DEFAULT_URDF, resolve_urdf
from pjm_sim.recording import MarkerSerializer, MessageFactory, TfSerializer, serialize
from pjm_sim.run_config import RunConfig
from pjm_sim.visualization import (
    BASE_CHAIN_COMMENT,
    MAX_PATH_POINTS,
    MAX_TRACE_POINTS,
    MarkerTrail,
    RobotModel,
    Transform,
)

VIEW = (itf.ROBOT_DESCRIPTION, itf.TF_STATIC, itf.TF, itf.MARKERS)
IIWA = {'urdf_path': 'kuka_iiwa/model.urdf', 'ee_link': 'lbr_iiwa_link_7',
        'q0': [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]}
IIWA_CONTROLLER = {
    'joint_names': [f'lbr_iiwa_joint_{i}' for i in range(1, 8)], 'init_joint_types': ['revolute'] * 7,
    'init_joint_axes': ['z', 'any', 'any', 'any', 'any', 'any', 'any'],
    'init_b0': [0.0, 0.05, 0.0, -0.05, 0.0, 0.03, 0.0], 'init_c0': [0.05, 0.0, 0.03, 0.0, 0.02, 0.0, 0.0],
    'init_d0': [0.0, -0.04, 0.0, 0.05, 0.0, -0.01, 0.0]}


def _decoded(bag: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every message of the bag's MCAP file, decoded by the mcap-ros2 decoder (what Foxglove uses)."""
    (storage,) = bag.glob('*.mcap')
    out: dict[str, list[tuple[int, Any]]] = {}
    with storage.open('rb') as f:
        for _, channel, message, decoded in make_reader(f, decoder_factories=[DecoderFactory()]
                                                        ).iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _run(tmp_path: Path, sections: dict[str, dict[str, Any]], duration: float) -> Path:
    sections = {**sections, 'pjm_reference': {**sections.get('pjm_reference', {}), 'duration': duration}}
    bag = tmp_path / 'bag'
    run_core(RunConfig.from_sections(sections, scenario='circle'), bag)
    return bag


def _compose(tf: list[Any], frame: str, root: str) -> tuple[np.ndarray, np.ndarray]:
    """The pose of ``frame`` in ``root`` from TransformStamped messages, walking up the tree."""
    by_child = {t.child_frame_id: t for t in tf}
    chain = []
    while frame != root:
        assert frame in by_child, f'the TF tree has no path from {root} to {frame}'
        chain.append(by_child[frame])
        frame = by_child[frame].header.frame_id
    p, q = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
    for t in reversed(chain):
        tr, rot = t.transform.translation, t.transform.rotation
        p = p + _rotate(q, np.array([tr.x, tr.y, tr.z]))
        q = _qmul(q, np.array([rot.x, rot.y, rot.z, rot.w]))
    return p, q


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    v = a[3] * b[:3] + b[3] * a[:3] + np.cross(a[:3], b[:3])
    return np.array([*v, a[3] * b[3] - a[:3] @ b[:3]])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    t = 2.0 * np.cross(q[:3], v)
    return v + q[3] * t + np.cross(q[:3], t)


@pytest.mark.parametrize('robot', ['youbot', 'iiwa'])
def test_tf_from_the_bag_composes_to_ee_pose_at_every_step(tmp_path: Path, robot: str) -> None:
    sections = {'pjm_sim': IIWA, 'pjm_controller': IIWA_CONTROLLER} if robot == 'iiwa' else {}
    ee_link = IIWA['ee_link'] if robot == 'iiwa' else 'ee_link'
    messages = _decoded(_run(tmp_path, sections, duration=1.0))
    assert set(VIEW) <= set(messages)
    assert len(messages[itf.ROBOT_DESCRIPTION]) == len(messages[itf.TF_STATIC]) == 1
    assert len(messages[itf.TF]) == len(messages[itf.EE_POSE]) == 101
    static = list(messages[itf.TF_STATIC][0][1].transforms)
    for (_, tf), (_, pose) in zip(messages[itf.TF], messages[itf.EE_POSE]):
        assert {t.header.stamp.nanosec for t in tf.transforms} == {pose.header.stamp.nanosec}
        p, q = _compose(static + list(tf.transforms), ee_link, 'odom')  # complete from odom to the ee link
        pp, pq = pose.pose.position, pose.pose.orientation
        np.testing.assert_allclose(p, [pp.x, pp.y, pp.z], rtol=0.0, atol=1e-6)
        assert abs(abs(float(q @ [pq.x, pq.y, pq.z, pq.w])) - 1.0) < 1e-9
    if robot == 'youbot':  # the base joints are one odom -> base_link transform
        first = messages[itf.TF][0][1].transforms[0]
        assert (first.header.frame_id, first.child_frame_id) == ('odom', 'base_link')


def test_markers_hold_goal_path_and_trace_every_marker_period(tmp_path: Path) -> None:
    messages = _decoded(_run(tmp_path, {}, duration=1.0))
    markers = messages[itf.MARKERS]
    assert len(markers) == 11  # states 0, 10, ..., 100 (marker_period 0.1 s, Ts 0.01 s)
    references = [m for _, m in messages[itf.REFERENCE]]
    for i, (_, array) in enumerate(markers):
        goal, path, trace = array.markers
        assert (goal.ns, path.ns, trace.ns) == ('goal', 'reference_path', 'ee_trace')
        ref = references[10 * i].point
        assert (goal.pose.position.x, goal.pose.position.y, goal.pose.position.z) == (ref.x, ref.y, ref.z)
        assert len(path.points) == 11  # the path planned over the run's 1 s, every 0.1 s
        assert len(trace.points) == i + 2  # the samples so far and the current position
        assert goal.header.frame_id == 'odom'


def test_marker_lines_stay_small_on_long_runs() -> None:
    trail = MarkerTrail(every=10, n_steps=360_000, reference=lambda k: (0.001 * k, 0.0, 0.0))
    markers = ()
    for k in range(0, 20_000, 10):
        markers = trail.update(k, (0.0, 0.0, 0.0))
    assert len(markers[1].points) <= MAX_PATH_POINTS + 1
    assert len(markers[2].points) <= MAX_TRACE_POINTS + 1


def test_description_is_rooted_at_base_link_and_rebuilds_the_same_tf() -> None:
    model = RobotModel.from_urdf(DEFAULT_URDF)
    assert model.root == 'base_link' and [j.name for j in model.base_joints] == ['base_x', 'base_y', 'base_yaw']
    assert '<link name="world"' not in model.description and BASE_CHAIN_COMMENT in model.description
    again = RobotModel.from_description(model.description)
    q = {name: 0.1 * i for i, name in enumerate(model.joint_names)}
    assert again.transforms(q) == model.transforms(q) and again.static_transforms() == model.static_transforms()


def test_iiwa_meshes_become_file_uris_that_exist() -> None:
    model = RobotModel.from_urdf(resolve_urdf('kuka_iiwa/model.urdf'))
    uris = [part.split('"')[0] for part in model.description.split('filename="')[1:]]
    assert uris and all(u.startswith('file:///') and Path(u[len('file://'):]).is_file() for u in uris)
    static = model.static_transforms()
    assert (static[0].parent, static[0].child) == ('odom', 'lbr_iiwa_link_0')


def test_fast_tf_bytes_are_the_typestore_bytes() -> None:
    rng = np.random.default_rng(1)
    frames = [('odom', 'base_link'), ('base_link', 'arm_link_0'), ('a', 'bcdefg')]
    fast = TfSerializer()
    for _ in range(20):
        transforms = [Transform(p, c, tuple(rng.normal(size=3)), tuple(rng.normal(size=4))) for p, c in frames]
        stamp = int(rng.integers(0, 10**12))
        assert fast(stamp, transforms) == serialize(MessageFactory.tf_message(stamp, transforms), TfSerializer.MSGTYPE)


def test_fast_marker_bytes_are_the_typestore_bytes() -> None:
    trail = MarkerTrail(every=10, n_steps=3000, reference=lambda k: (0.001 * k, 0.2, -0.3))
    fast = MarkerSerializer()
    for k in range(0, 3001, 10):
        markers = trail.update(k, (0.01 * k, 2.0, 3.0))
        stamp = k * 10_000_000
        assert fast(stamp, 'odom', markers) == serialize(MessageFactory.marker_array(stamp, 'odom', markers),
                                                         MarkerSerializer.MSGTYPE), k
