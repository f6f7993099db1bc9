"""Launch the PJM/FREN experiment: simulator, controller, reference and recorder nodes.

    ros2 launch pjm_youbot pjm.launch.py scenario:=circle bag_path:=runs/circle-bag

Parameters come from share/pjm_youbot/config: pjm_sim.yaml, pjm_controller.yaml,
pjm_reference.yaml overlaid by <scenario>.yaml, pjm_recorder.yaml. The controller, reference
and recorder run on the simulator's clock (use_sim_time true); the controller (a lifecycle node)
configures and activates itself (autostart); the simulator (a lifecycle node too) runs in
lockstep for the scenario's duration and, when recording, activates once the recorder has
published /pjm_recorder/ready, so the bag holds every step from t = 0 and, in its metadata, the
parameter files (stop with Ctrl-C once the run is over; the recorder closes its bag on the way
out). It is the README's four-process recipe (doc/ros2_workflow.md).

    ros2 launch pjm_youbot pjm.launch.py scenario:=circle composed:=true

``composed:=true`` runs the same four nodes with the same files and values in one process,
``pjm_graph`` (one executor, like a component container; doc/performance.md measures both).

The simulator and the recorder get the controller's ``task`` (pjm_controller.yaml, or the scenario
file's pjm_controller section), as ``pjm run`` sets them: with ``task: pose`` the simulator publishes the
6 x n /pjm/true_jacobian and the recorder also records the task-pose topics (doc/pose.md).
"""

import os
import tempfile
import time

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'pjm_youbot'
SCENARIOS = ('regulation', 'disturbance', 'circle', 'identify')  # pjm_sim.run_config.SCENARIOS

CONTROLLER_VALUES = {'use_sim_time': True, 'autostart': True, 'state_timeout': 30.0}
REFERENCE_VALUES = {'use_sim_time': True}


def _task(files):
    """pjm_controller's ``task`` in ``files`` (a later file's winning, as rcl applies them), default position."""
    task = 'position'
    for name in files:
        with open(name) as f:
            sections = yaml.safe_load(f) or {}
        task = sections.get('pjm_controller', {}).get('ros__parameters', {}).get('task', task)
    return task


def _graph(context, config):
    """The experiment's nodes: four processes, or with composed:=true one (pjm_graph)."""
    scenario_file = os.path.join(config, LaunchConfiguration('scenario').perform(context) + '.yaml')
    with open(scenario_file) as f:
        duration = float(yaml.safe_load(f)['pjm_reference']['ros__parameters']['duration'])
    task = _task([os.path.join(config, 'pjm_controller.yaml'), scenario_file])
    record = LaunchConfiguration('record').perform(context).lower() in ('true', '1')
    if LaunchConfiguration('composed').perform(context).lower() in ('true', '1'):
        return [_composed(context, config, scenario_file, duration, record, task)]
    return _simulator_and_recorder(context, config, scenario_file, duration, task) + [
        Node(package='pjm_youbot', executable='pjm_controller', name='pjm_controller', output='screen',
             parameters=[os.path.join(config, 'pjm_controller.yaml'), scenario_file, CONTROLLER_VALUES]),
        Node(package='pjm_youbot', executable='pjm_reference', name='pjm_reference', output='screen',
             parameters=[os.path.join(config, 'pjm_reference.yaml'), scenario_file, REFERENCE_VALUES]),
    ]


def _composed(context, config, scenario_file, duration, record, task):
    """pjm_graph with every node's files; the values the four processes get by -p go in one more file,
    a section per node (a dict would reach every node of the process: launch_ros writes it for /**)."""
    files = [os.path.join(config, f'{name}.yaml') for name in ('pjm_sim', 'pjm_controller', 'pjm_reference')]
    values = {
        'pjm_sim': {'mode': 'lockstep', 'duration': duration, 'wait_for_recorder': record, 'task': task},
        'pjm_controller': CONTROLLER_VALUES,
        'pjm_reference': REFERENCE_VALUES,
    }
    if record:
        files.append(os.path.join(config, 'pjm_recorder.yaml'))
        values['pjm_recorder'] = {'bag_path': LaunchConfiguration('bag_path').perform(context), 'use_sim_time': True,
                                  'metadata_file': os.pathsep.join(files[:3] + [scenario_file]), 'task': task}
    with tempfile.NamedTemporaryFile('w', prefix='pjm_graph_', suffix='.yaml', delete=False) as f:
        yaml.safe_dump({node: {'ros__parameters': v} for node, v in values.items()}, f)
    # No name=: it would rename every node of the process.
    return Node(package='pjm_youbot', executable='pjm_graph', output='screen',
                arguments=[] if record else ['--no-recorder'],
                parameters=[*files[:3], scenario_file, *files[3:], f.name])


def _simulator_and_recorder(context, config, scenario_file, duration, task):
    """The two nodes that depend on the scenario's file: the simulator stops at its duration, the
    recorder stores the parameter files the nodes were given."""
    files = [os.path.join(config, f'{name}.yaml') for name in ('pjm_sim', 'pjm_controller', 'pjm_reference')]
    # identify.yaml also has a pjm_controller section (excitation on): the controller gets the file too.
    return [
        Node(package='pjm_youbot', executable='pjm_sim', name='pjm_sim', output='screen',
             parameters=[os.path.join(config, 'pjm_sim.yaml'),
                         {'mode': 'lockstep', 'duration': duration, 'task': task,
                          'wait_for_recorder': LaunchConfiguration('record')}]),
        Node(package='pjm_youbot', executable='pjm_recorder', name='pjm_recorder', output='screen',
             condition=IfCondition(LaunchConfiguration('record')),
             parameters=[os.path.join(config, 'pjm_recorder.yaml'),
                         {'bag_path': LaunchConfiguration('bag_path'), 'use_sim_time': True, 'task': task,
                          'metadata_file': os.pathsep.join(files + [scenario_file])}]),
    ]


def generate_launch_description():
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    # The scenario's file is a path built in _graph, at launch time: a list of substitutions would
    # do for the four processes, but pjm_graph's one file of values needs the duration anyway.
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='regulation', choices=list(SCENARIOS),
                              description='Reference scenario: config/<scenario>.yaml'),
        DeclareLaunchArgument('record', default_value='true', description='Run the recorder'),
        DeclareLaunchArgument('bag_path', default_value=f'pjm_bags/{time.strftime("%Y%m%d-%H%M%S")}',
                              description='Bag directory to create (must not exist)'),
        DeclareLaunchArgument('composed', default_value='false',
                              description='Run the four nodes in one process (pjm_graph)'),
        OpaqueFunction(function=_graph, args=[config]),
    ])
