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
"""

import os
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


def _simulator_and_recorder(context, config):
    """The two nodes that depend on the scenario's file: the simulator stops at its duration, the
    recorder stores the parameter files the nodes were given."""
    scenario_file = os.path.join(config, LaunchConfiguration('scenario').perform(context) + '.yaml')
    with open(scenario_file) as f:
        duration = float(yaml.safe_load(f)['pjm_reference']['ros__parameters']['duration'])
    files = [os.path.join(config, f'{name}.yaml') for name in ('pjm_sim', 'pjm_controller', 'pjm_reference')]
    # identify.yaml also has a pjm_controller section (excitation on): the controller gets the file too.
    return [
        Node(package='pjm_youbot', executable='pjm_sim', name='pjm_sim', output='screen',
             parameters=[os.path.join(config, 'pjm_sim.yaml'),
                         {'mode': 'lockstep', 'duration': duration,
                          'wait_for_recorder': LaunchConfiguration('record')}]),
        Node(package='pjm_youbot', executable='pjm_recorder', name='pjm_recorder', output='screen',
             condition=IfCondition(LaunchConfiguration('record')),
             parameters=[os.path.join(config, 'pjm_recorder.yaml'),
                         {'bag_path': LaunchConfiguration('bag_path'), 'use_sim_time': True,
                          'metadata_file': os.pathsep.join(files + [scenario_file])}]),
    ]


def generate_launch_description():
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    # A parameter file given as a list of strings and substitutions is their concatenation, which
    # every launch_ros release accepts; PathJoinSubstitution([config, [scenario, '.yaml']]) needs
    # launch >= 3.4.5 and fails on Jazzy's earlier releases (issue 10).
    scenario_file = [config, os.sep, LaunchConfiguration('scenario'), '.yaml']
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='regulation', choices=list(SCENARIOS),
                              description='Reference scenario: config/<scenario>.yaml'),
        DeclareLaunchArgument('record', default_value='true', description='Run the recorder'),
        DeclareLaunchArgument('bag_path', default_value=f'pjm_bags/{time.strftime("%Y%m%d-%H%M%S")}',
                              description='Bag directory to create (must not exist)'),
        OpaqueFunction(function=_simulator_and_recorder, args=[config]),
        Node(package='pjm_youbot', executable='pjm_controller', name='pjm_controller', output='screen',
             parameters=[os.path.join(config, 'pjm_controller.yaml'), scenario_file,
                         {'use_sim_time': True, 'autostart': True, 'state_timeout': 30.0}]),
        Node(package='pjm_youbot', executable='pjm_reference', name='pjm_reference', output='screen',
             parameters=[os.path.join(config, 'pjm_reference.yaml'), scenario_file,
                         {'use_sim_time': True}]),
    ])
