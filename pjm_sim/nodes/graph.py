"""``pjm_graph``: the four nodes of the experiment composed in one process, on one executor.

Like a component container: ``pjm_controller``, ``pjm_reference``, ``pjm_sim`` and ``pjm_recorder``
(:mod:`pjm_control.nodes.controller`, :mod:`pjm_sim.nodes.reference`, :mod:`pjm_sim.nodes.sim`,
:mod:`pjm_sim.nodes.recorder`) are built on rclpy's default context from one command line and spun
by one executor, with the parameters and parameter files of the four-process recipe
(doc/ros2_workflow.md): each node takes its own section of every ``--params-file`` (and ``/**``);
a ``-p`` value names its node (``-p pjm_sim:mode:=lockstep``), as every node sees an unprefixed
one. The recorder takes the controller's ``task`` (a ``pjm_recorder.task`` of its own must agree): with
``task: pose`` it records the task-pose topics too (doc/pose.md). The nodes behave as they do in their
own processes -- the simulator's start sequence, its lockstep or realtime timer, ``use_sim_time`` as
their files set it, the recorder's ready signal;
the messages between them still go through DDS (rclpy has no intra-process transport), but within
the process's one participant, and no process switch sits between a state and its command.

Options before ``--ros-args``: ``--executor`` (:data:`~pjm_control.nodes.ros_adapters.EXECUTOR_KINDS`;
default :data:`DEFAULT_EXECUTOR`, the fastest that shuts down cleanly: doc/performance.md) and
``--no-recorder`` (the three other nodes only; the simulator must then not ``wait_for_recorder``).

The process ends on Ctrl-C or SIGTERM (exit 0, the recorder's bag closed: the nodes are destroyed,
recorder first), a bad parameter is one line and exit 1, a bad option exit 2
(:func:`pjm_control.nodes.ros_adapters.spin_nodes`).
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from pjm_control.errors import ControlError
from pjm_control.nodes.controller import ControllerNode
from pjm_control.nodes.ros_adapters import EXECUTOR_KINDS, spin_nodes
from pjm_sim.nodes.recorder import RecorderNode
from pjm_sim.nodes.reference import ReferenceNode
from pjm_sim.nodes.sim import SimNode
from pjm_sim.recording import RecordingError

__all__ = ['DEFAULT_EXECUTOR', 'GRAPH_NAME', 'build_graph', 'main']

GRAPH_NAME = 'pjm_graph'
DEFAULT_EXECUTOR = 'events'
"""rclpy.experimental's EventsExecutor, spun with ``spin_once`` in a loop (doc/performance.md)."""


def build_graph(*, recorder: bool = True) -> list[Node]:
    """The nodes of the graph on rclpy's default context: controller, reference, simulator, recorder.

    The recorder comes last, so that a refused parameter of another node leaves no bag behind;
    what was built before an error is destroyed before it propagates.

    Args:
        recorder: Build the recorder too.

    Raises:
        ParameterError: a parameter is refused (names the node's key).
        ControlError: the controller's ``autostart`` failed to configure it.
        BagExistsError: the recorder's ``bag_path`` exists.
    """
    nodes: list[Node] = []
    try:
        nodes.append(ControllerNode())
        nodes.append(ReferenceNode())
        nodes.append(SimNode())
        if recorder:  # it records the task-pose topics when the controller's task is pose
            nodes.append(RecorderNode(task=nodes[0].params.task))
    except BaseException:
        for node in reversed(nodes):
            node.destroy_node()
        raise
    return nodes


def _options(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=GRAPH_NAME, description=__doc__.split('\n')[0],
                                     epilog='ROS arguments follow --ros-args, e.g. --ros-args --params-file '
                                            'config/pjm_sim.yaml -p pjm_sim:mode:=lockstep')
    parser.add_argument('--executor', choices=EXECUTOR_KINDS, default=DEFAULT_EXECUTOR,
                        help=f'the executor that spins the four nodes (default: {DEFAULT_EXECUTOR})')
    parser.add_argument('--no-recorder', action='store_true', help='leave the recorder out')
    return parser.parse_args(argv)


def main(args: list[str] | None = None) -> int:
    """Run the composed graph until Ctrl-C or SIGTERM; the recorder's bag is closed on the way out."""
    argv = list(sys.argv[1:] if args is None else args)
    options = _options(remove_ros_args(args=argv))

    def factory() -> list[Node]:
        nodes = build_graph(recorder=not options.no_recorder)
        rclpy.logging.get_logger(GRAPH_NAME).info(
            f'{", ".join(n.get_name() for n in nodes)} in one process, executor {options.executor}')
        return nodes

    return spin_nodes(factory, argv, (ControlError, RecordingError, OSError, ValueError), executor=options.executor)


if __name__ == '__main__':
    raise SystemExit(main())
