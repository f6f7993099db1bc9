"""Shared test helper: a fresh rclpy Context, one executor and the nodes under test."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest


class Harness:
    """A context, an executor and the nodes under test; spins with deadlines."""

    def __init__(self, context) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.nodes: list = []

    def add(self, node):
        """Add a node to the executor; it is destroyed at teardown."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, done: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``done()`` or the deadline; True if done."""
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def close(self) -> None:
        """Shut the executor down, destroy every node (last added first) and the context."""
        self.executor.shutdown()
        for node in reversed(self.nodes):
            node.destroy_node()
        self.context.try_shutdown()

    def spin_for(self, seconds: float) -> None:
        """Spin for a while (a poll interval inside a loop with its own deadline)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)


@pytest.fixture
def ros() -> Iterator[Harness]:
    """A fresh Context per test, shut down afterwards with every node destroyed."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, args=[])
    harness = Harness(context)
    try:
        yield harness
    finally:
        harness.close()
