"""The interface contract: topics, layouts and the stamp rule."""

from __future__ import annotations

import pytest

from pjm_control import interface as itf


def test_topic_names_are_unique_and_absolute() -> None:
    names = [t.name for t in itf.TOPICS]
    assert len(names) == len(set(names))
    assert all(n.startswith('/') and itf.topic(n).relative == n[1:] for n in names)
    assert set(itf.STATE_TOPICS) <= set(names)


def test_unknown_topic_names_the_known_ones() -> None:
    with pytest.raises(KeyError, match='/joint_states'):
        itf.topic('/nope')


@pytest.mark.parametrize(('dims', 'length', 'shape'), [
    (itf.vector_layout(8), 8, (8,)),
    (itf.matrix_layout(3, 8), 24, (3, 8)),
    ((), 5, (5,)),
])
def test_layout_shape_inverts_the_layouts(dims: tuple[itf.ArrayDim, ...], length: int,
                                          shape: tuple[int, ...]) -> None:
    assert itf.layout_shape(dims, length) == shape


@pytest.mark.parametrize(('dims', 'length'), [
    (itf.vector_layout(8), 7),
    (itf.matrix_layout(3, 8), 8),
    ((itf.ArrayDim('cols', 8, 8),), 8),
    ((itf.ArrayDim('rows', 3, 3), itf.ArrayDim('cols', 8, 8)), 24),
])
def test_layout_shape_refuses_a_foreign_layout(dims: tuple[itf.ArrayDim, ...], length: int) -> None:
    with pytest.raises(ValueError):
        itf.layout_shape(dims, length)


@pytest.mark.parametrize('ts', [0.01, 0.001, 0.02, 1 / 3])
def test_step_time_of_a_step_stamp_is_k_ts_exactly(ts: float) -> None:
    for k in (0, 1, 7, 999, 3001, 123456):
        assert itf.step_time(itf.step_stamp_ns(k, ts), ts) == k * ts


def test_time_round_trip() -> None:
    for ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901):
        assert itf.time_to_ns(*itf.ns_to_time(ns)) == ns
    assert itf.step_time(1_500_000_000, 0.0) == 1.5
