"""Quaternion helpers against rotation matrices written here from the axis-angle formula."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pjm_control.rotation import IDENTITY, compose, quat_conj, quat_from_rpy, quat_mul, quat_rotate


def _matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w) by Rodrigues' formula on its axis and angle."""
    x, y, z, w = q
    s = math.sqrt(x * x + y * y + z * z)
    if s == 0.0:
        return np.eye(3)
    angle = 2.0 * math.atan2(s, w)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]) / s
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * k @ k


def _random_quat(rng: np.random.Generator) -> tuple[float, float, float, float]:
    v = rng.normal(size=4)
    return tuple(float(c) for c in v / np.linalg.norm(v))  # type: ignore[return-value]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(5)


def test_rotate_and_product_match_the_matrices(rng: np.random.Generator) -> None:
    for _ in range(50):
        a, b = _random_quat(rng), _random_quat(rng)
        v = rng.normal(size=3)
        np.testing.assert_allclose(quat_rotate(a, v), _matrix(a) @ v, atol=1e-12)
        np.testing.assert_allclose(_matrix(quat_mul(a, b)), _matrix(a) @ _matrix(b), atol=1e-12)


def test_conjugate_inverts_and_identity_is_neutral(rng: np.random.Generator) -> None:
    q = _random_quat(rng)
    np.testing.assert_allclose(quat_mul(q, quat_conj(q)), IDENTITY, atol=1e-15)
    assert quat_mul(IDENTITY, q) == q
    assert all(isinstance(c, float) for c in quat_conj(np.array(q)))  # plain floats from numpy input


def test_rpy_is_fixed_axes_x_then_y_then_z() -> None:
    roll, pitch, yaw = 0.3, -0.7, 1.9
    rz = _matrix((0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
    ry = _matrix((0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)))
    rx = _matrix((math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)))
    np.testing.assert_allclose(_matrix(quat_from_rpy(roll, pitch, yaw)), rz @ ry @ rx, atol=1e-12)


def test_compose_maps_a_point_through_both_poses(rng: np.random.Generator) -> None:
    a = ((0.1, -0.2, 0.3), _random_quat(rng))
    b = ((-0.5, 0.4, 0.05), _random_quat(rng))
    p = rng.normal(size=3)
    t, q = compose(a, b)
    in_b = np.array(b[0]) + _matrix(b[1]) @ p
    np.testing.assert_allclose(np.array(t) + _matrix(q) @ p, np.array(a[0]) + _matrix(a[1]) @ in_b, atol=1e-12)
