"""The simulator's step bookkeeping without ROS: t = 0 re-publication, late duplicates, the end."""

from __future__ import annotations

import numpy as np

from pjm_sim.lockstep import Decision, StepGate, max_steps

A, B = np.array([0.1, 0.0]), np.array([0.2, 0.0])


def test_max_steps_keep_t_within_the_duration() -> None:
    assert max_steps(0.0, 0.01) is None and max_steps(-1.0, 0.01) is None
    assert max_steps(2.0, 0.01) == 200 and max_steps(0.015, 0.01) == 1 and max_steps(0.03, 0.01) == 3


def test_each_command_steps_until_the_duration_then_the_end_is_told_once() -> None:
    gate = StepGate(duration=0.03, sample_time=0.01, republish_period=None)
    assert [gate.command(A) for _ in range(3)] == [Decision.STEP] * 3 and gate.k == 3 and gate.done
    assert [gate.command(A) for _ in range(3)] == [Decision.END, Decision.IGNORE, Decision.IGNORE]
    assert gate.k == 3
    gate.restart()
    assert gate.k == 0 and not gate.done and gate.command(A) is Decision.STEP


def test_realtime_ticks_stop_at_the_duration() -> None:
    gate = StepGate(duration=0.02, sample_time=0.01, republish_period=0.5)
    assert [gate.tick() for _ in range(4)] == [Decision.STEP, Decision.STEP, Decision.END, Decision.IGNORE]


def test_unlimited_duration_never_ends() -> None:
    gate = StepGate(duration=0.0, sample_time=0.01, republish_period=None)
    assert all(gate.command(np.array([float(k)])) is Decision.STEP for k in range(1000)) and not gate.done


def test_t0_is_due_every_period_until_the_first_command() -> None:
    gate = StepGate(duration=1.0, sample_time=0.01, republish_period=0.5)
    gate.published(now=10.0)  # activation published t = 0
    assert not gate.republish_due(now=10.4)
    assert gate.republish_due(now=10.5) and gate.republished == 1
    gate.published(now=10.5)
    assert not gate.republish_due(now=10.9) and gate.republish_due(now=11.0) and gate.republished == 2
    gate.published(now=11.0)
    assert gate.command(A) is Decision.STEP
    assert not gate.republish_due(now=100.0) and gate.republished == 2  # a command came: never again


def test_no_republication_without_a_period() -> None:
    gate = StepGate(duration=1.0, sample_time=0.01, republish_period=None)
    assert not gate.republish_due(now=1e9) and gate.republished == 0


def test_late_answers_to_the_copies_are_dropped_once_each_at_k1() -> None:
    gate = StepGate(duration=1.0, sample_time=0.01, republish_period=0.5)
    gate.published(now=0.0)
    assert gate.republish_due(now=1.0) and gate.republish_due(now=2.0)  # two copies of t = 0
    assert gate.command(A) is Decision.STEP and gate.k == 1
    assert gate.command(A) is Decision.DUPLICATE and gate.command(A) is Decision.DUPLICATE
    assert gate.republished == 0 and gate.k == 1
    assert gate.command(A) is Decision.STEP and gate.k == 2  # a third equal answer is a real command


def test_a_different_command_at_k1_is_not_a_duplicate() -> None:
    gate = StepGate(duration=1.0, sample_time=0.01, republish_period=0.5)
    gate.published(now=0.0)
    assert gate.republish_due(now=1.0)
    assert gate.command(A) is Decision.STEP and gate.command(B) is Decision.STEP and gate.k == 2
    assert gate.command(A) is Decision.STEP and gate.republished == 1  # past k = 1 nothing is dropped


def test_restart_forgets_the_first_command_and_the_copies() -> None:
    gate = StepGate(duration=1.0, sample_time=0.01, republish_period=0.5)
    gate.published(now=0.0)
    assert gate.republish_due(now=1.0) and gate.command(A) is Decision.STEP
    gate.restart()
    assert gate.k == 0 and gate.republished == 0
    assert gate.republish_due(now=0.0)  # nothing published since the restart: due at once
