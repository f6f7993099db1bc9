"""Build script for the pjm_youbot ament_python package (colcon or pip)."""

from __future__ import annotations

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'pjm_youbot'

setup(
    name=PACKAGE,
    version='0.1.0',
    description='PJM data-driven modelling and FREN control of a KUKA youBot (ROS 2 Jazzy)',
    python_requires='>=3.10',
    packages=find_packages(exclude=['test', 'test.*']),
    # The one copy of the bundled URDF: the simulator reads it next to its module (zip_safe=False).
    package_data={'pjm_sim': ['models/*.urdf']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/config/robots', glob('config/robots/*.yaml')),
        (f'share/{PACKAGE}/config/sweeps', glob('config/sweeps/*.yaml')),
        (f'share/{PACKAGE}/config/foxglove', glob('config/foxglove/*.json')),
        (f'share/{PACKAGE}/launch', glob('launch/*.py')),
    ],
    install_requires=[
        'numpy>=1.26,<3',
        'PyYAML>=6',
        'pybullet>=3.2.5',
        'rosbags>=0.10',
        'mcap>=1.1',  # reads the complete chunks of a bag a kill left unclosed (pjm report)
        'matplotlib>=3.6.3',  # Ubuntu 24.04's python3-matplotlib
        'setuptools',
    ],
    extras_require={
        # Only for machines without a ROS 2 install: Jazzy's rclpy and messages as PyPI wheels.
        'ros': [
            'ros-jazzy-rclpy[fastrtps]',
            'ros-jazzy-common-interfaces',
            'ros-jazzy-rosgraph-msgs',
        ],
        # wheel: test_installed_wheel.py builds the wheel without build isolation (setuptools < 70.1)
        # mcap-ros2-support: the viewer topics decode with the mcap-ros2 decoder (test/pjm_sim/test_visualization.py)
        # pytest-timeout: setup.cfg bounds every test, so a test that hangs fails with its stacks instead of
        # holding the whole run until CI's own limit
        'test': ['pytest>=7', 'pytest-timeout>=2.1', 'hypothesis>=6', 'ruff>=0.6', 'mypy>=1.8', 'wheel',
                 'mcap-ros2-support>=0.5'],
        # `pjm sweep`, `pjm init-study`, `pjm tune`: Dask executor, Optuna, parquet results.
        # rosdep has no keys for most of them: pip only (pjm_sim/extras.py says how, where they are missing).
        'sweep': ['dask[distributed]>=2024.1', 'optuna>=3.5', 'pandas>=2.0', 'pyarrow>=14'],
        # `make docs` (part of `make test`): the Sphinx project in doc/, as rosdoc2 builds it.
        'docs': ['sphinx>=7.2', 'myst-parser>=2.0'],
    },
    zip_safe=False,
    maintainer='pjm_youbot maintainers',
    maintainer_email='maintainers@users.noreply.pjmyoubot.example',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'pjm = pjm_sim.cli:main',
            'pjm_controller = pjm_control.nodes.controller:main',
            'pjm_sim = pjm_sim.nodes.sim:main',
            'pjm_reference = pjm_sim.nodes.reference:main',
            'pjm_recorder = pjm_sim.nodes.recorder:main',
            'pjm_graph = pjm_sim.nodes.graph:main',
        ],
    },
)
