"""The launch file and the node parameter files.

The launch file must compile and start the four executables setup.py installs; where launch is
importable (a ROS 2 install; PyPI has no Jazzy launch) it is also run by launch's own machinery
against stand-in executables. The config files must be what the nodes declare (the dataclass
defaults, floats written as floats) and must be accepted by the real nodes through rcl's own
parameter-file parser.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import py_compile
import shutil
import sys
import types
from pathlib import Path

import pytest
import yaml

from executables import PACKAGE
from pjm_control import interface as itf
from pjm_control.controller_params import ControllerParams
from pjm_control.param_spec import ParamSet, specs_of
from pjm_sim.run_config import RecorderParams, RunConfig, ScenarioParams, SimParams

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'launch' / 'pjm.launch.py'
CONFIG = ROOT / 'config'
NODES = ('pjm_sim', 'pjm_controller', 'pjm_reference', 'pjm_recorder')
GRAPH = 'pjm_graph'  # the four nodes in one process (composed:=true)


def _console_scripts() -> dict[str, str]:
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    entries = ast.literal_eval(value)
                    return dict(e.replace(' ', '').split('=', 1) for e in entries)
    raise AssertionError('setup.py has no console_scripts')


def _launch_nodes() -> list[dict[str, object]]:
    tree = ast.parse(LAUNCH.read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'Node']
    out = []
    for call in calls:
        kw = {k.arg: k.value for k in call.keywords}
        out.append({k: (v.value if isinstance(v, ast.Constant) else v) for k, v in kw.items()})
    return out


def test_launch_file_compiles(tmp_path: Path) -> None:
    py_compile.compile(str(LAUNCH), cfile=str(tmp_path / 'launch.pyc'), doraise=True)
    tree = ast.parse(LAUNCH.read_text())
    assert any(isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description' for n in tree.body)
    assert 'get_package_share_directory' in LAUNCH.read_text()


def test_launch_file_starts_the_four_installed_executables_or_the_composed_graph() -> None:
    scripts = _console_scripts()
    nodes = _launch_nodes()
    assert sorted(str(n['executable']) for n in nodes) == sorted((*NODES, GRAPH))
    for node in nodes:
        assert node['package'] == 'pjm_youbot' and node['executable'] in scripts
        # a name would rename every node of the composed process
        assert node.get('name') == (None if node['executable'] == GRAPH else node['executable'])
    text = LAUNCH.read_text()
    assert "DeclareLaunchArgument('composed'" in text
    assert "DeclareLaunchArgument('scenario'" in text
    for name in ('pjm_sim.yaml', 'pjm_controller.yaml', 'pjm_reference.yaml', 'pjm_recorder.yaml'):
        assert name in text and (CONFIG / name).is_file()


# A stand-in for each node: records its arguments and the text of every parameter file it is given.
_RECORDING_EXE = """#!{python}
import json, sys
from pathlib import Path
args = sys.argv[1:]
files = [args[i + 1] for i, a in enumerate(args) if a == '--params-file']
record = {{'args': args, 'files': files, 'texts': [Path(f).read_text() for f in files]}}
(Path({out!r}) / (Path(sys.argv[0]).name + '.json')).write_text(json.dumps(record))
"""


def _stand_in_install(prefix: Path, out: Path) -> None:
    """A colcon-style install of pjm_youbot: ament index marker, the real config, fake executables."""
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    marker.parent.mkdir(parents=True)
    marker.touch()
    (prefix / 'share' / PACKAGE).mkdir(parents=True)
    (prefix / 'share' / PACKAGE / 'config').symlink_to(CONFIG)
    (prefix / 'lib' / PACKAGE).mkdir(parents=True)
    for name in (*NODES, GRAPH):
        exe = prefix / 'lib' / PACKAGE / name
        exe.write_text(_RECORDING_EXE.format(python=sys.executable, out=str(out)))
        exe.chmod(0o755)


def _launch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, arguments: dict[str, str]) -> dict[str, dict]:
    """Run the launch file with ``ros2 launch``'s machinery; return what each stand-in node received."""
    pytest.importorskip('launch.launch_description_sources',
                        reason='launch is not on PyPI: this runs where ROS 2 Jazzy is installed (colcon test)')
    from launch import LaunchDescription, LaunchService
    from launch.actions import IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    out = tmp_path / 'received'
    out.mkdir()
    _stand_in_install(tmp_path / 'install', out)
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(
        p for p in (str(tmp_path / 'install'), os.environ.get('AMENT_PREFIX_PATH', '')) if p))
    service = LaunchService(noninteractive=True)
    service.include_launch_description(LaunchDescription([IncludeLaunchDescription(
        PythonLaunchDescriptionSource(str(LAUNCH)), launch_arguments=list(arguments.items()))]))
    assert service.run() == 0
    return {p.stem: json.loads(p.read_text()) for p in out.glob('*.json')}


def _parameters(received: dict) -> dict[str, object]:
    """The node's parameters, later files overriding earlier ones as rcl applies them."""
    merged: dict[str, object] = {}
    for text in received['texts']:
        for section in yaml.safe_load(text).values():
            merged.update(section['ros__parameters'])
    return merged


def test_launch_runs_the_four_nodes_with_their_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = str(tmp_path / 'bag')
    received = _launch(tmp_path, monkeypatch, {'scenario': 'circle', 'bag_path': bag})
    assert sorted(received) == sorted(NODES)
    for name, got in received.items():
        assert got['args'][0] == '--ros-args' and Path(got['files'][0]).name == f'{name}.yaml', got
        assert Path(got['files'][0]).resolve() == (CONFIG / f'{name}.yaml').resolve()
    assert Path(received['pjm_reference']['files'][1]).resolve() == (CONFIG / 'circle.yaml').resolve()
    reference = _parameters(received['pjm_reference'])
    assert reference['scenario'] == 'circle' and reference['use_sim_time'] is True
    controller = _parameters(received['pjm_controller'])
    assert controller['autostart'] is True and controller['use_sim_time'] is True
    assert _parameters(received['pjm_recorder'])['bag_path'] == bag
    assert _parameters(received['pjm_sim'])['wait_for_recorder'] is True


def test_launch_composed_runs_the_graph_with_every_node_s_config(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    bag = str(tmp_path / 'bag')
    received = _launch(tmp_path, monkeypatch, {'scenario': 'circle', 'bag_path': bag, 'composed': 'true'})
    assert sorted(received) == [GRAPH]
    got = received[GRAPH]
    assert got['args'][0] == '--ros-args', got  # no option: the recorder is in
    sections: dict[str, dict[str, object]] = {}
    for text in got['texts']:  # per node, later files overriding earlier ones as rcl applies them
        for node, section in yaml.safe_load(text).items():
            sections.setdefault(node, {}).update(section['ros__parameters'])
    assert sorted(sections) == sorted(NODES)
    assert sections['pjm_reference']['scenario'] == 'circle' and sections['pjm_reference']['use_sim_time'] is True
    assert sections['pjm_controller']['autostart'] is True and sections['pjm_controller']['use_sim_time'] is True
    assert sections['pjm_sim']['mode'] == 'lockstep' and sections['pjm_sim']['wait_for_recorder'] is True
    assert sections['pjm_sim']['duration'] == 40.0 and sections['pjm_recorder']['bag_path'] == bag
    (tmp_path / 'again').mkdir()
    without = _launch(tmp_path / 'again', monkeypatch, {'composed': 'true', 'record': 'false'})[GRAPH]
    assert without['args'][0] == '--no-recorder'
    assert not any('pjm_recorder' in yaml.safe_load(text) for text in without['texts'])


def test_launch_without_recording_starts_no_recorder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    received = _launch(tmp_path, monkeypatch, {'record': 'false'})
    assert sorted(received) == sorted(set(NODES) - {'pjm_recorder'})
    assert _parameters(received['pjm_reference'])['scenario'] == 'regulation'
    assert _parameters(received['pjm_sim'])['wait_for_recorder'] is False


def _section(path: Path, node: str) -> dict[str, object]:
    doc = yaml.safe_load(path.read_text())
    assert list(doc) == [node] and list(doc[node]) == ['ros__parameters']
    return doc[node]['ros__parameters']


def _check_against(cls: type[ParamSet], values: dict[str, object], changed: dict[str, object]) -> None:
    """Every key of ``cls`` is in ``values`` with its default (but ``changed``), floats as floats."""
    specs = specs_of(cls)
    defaults = cls().to_dict()
    for key, value in values.items():
        if key in changed:
            assert value == changed[key], key
            continue
        assert key in specs, f'unknown key {key}'
        assert value == defaults[key], key
        kind = specs[key].kind
        if kind == 'double':
            assert isinstance(value, float), f'{key}: write {value!r} as a float'
        if kind == 'double_array':
            assert all(isinstance(v, float) for v in value), key
    assert set(values) | {k for k, v in defaults.items() if v == []} >= set(specs)


def test_node_config_files_are_the_defaults() -> None:
    _check_against(SimParams, _section(CONFIG / 'pjm_sim.yaml', 'pjm_sim'), {})
    _check_against(ControllerParams, _section(CONFIG / 'pjm_controller.yaml', 'pjm_controller'), {})
    _check_against(ScenarioParams, _section(CONFIG / 'pjm_reference.yaml', 'pjm_reference'),
                   {'sample_time': SimParams().sample_time, 'use_sim_time': True})
    _check_against(RecorderParams, _section(CONFIG / 'pjm_recorder.yaml', 'pjm_recorder'), {'use_sim_time': True})


@pytest.mark.parametrize('path', sorted(p for p in CONFIG.rglob('*.yaml') if p.parent.name != 'sweeps'),
                         ids=lambda p: str(p.relative_to(CONFIG)))  # sweep specs: test/pjm_sim/test_sweep.py
def test_every_config_file_loads_as_a_run_config(path: Path) -> None:
    RunConfig.load(path)


@pytest.mark.parametrize('scenario', ['regulation', 'disturbance', 'circle'])
def test_scenario_files_load_as_run_configs(scenario: str) -> None:
    config = RunConfig.load(CONFIG / f'{scenario}.yaml')
    assert config.scenario.scenario == scenario
    assert config.scenario.duration == (40.0 if scenario == 'circle' else 30.0)
    assert config.scenario == ScenarioParams(scenario=scenario, duration=config.scenario.duration)


def test_rcl_parses_the_controller_config(tmp_path: Path) -> None:
    """rcl's YAML parser reads a bare y/n as a bool: strings like the axis 'y' must be quoted."""
    import rclpy
    from rclpy.context import Context

    from pjm_control.nodes.controller import ControllerNode

    context = Context()
    rclpy.init(context=context, args=['--ros-args', '--params-file', str(CONFIG / 'pjm_controller.yaml')])
    try:
        node = ControllerNode(context=context)
        assert node.params == ControllerParams()
        node.destroy_node()
    finally:
        context.try_shutdown()


def test_nodes_accept_the_config_files(tmp_path: Path) -> None:
    import rclpy
    from rclpy.context import Context

    from pjm_sim.nodes.recorder import RecorderNode
    from pjm_sim.nodes.reference import ReferenceNode
    from pjm_sim.nodes.sim import SimNode

    files = ['pjm_sim.yaml', 'pjm_reference.yaml', 'circle.yaml', 'pjm_recorder.yaml']
    args = ['--ros-args']
    for name in files:
        args += ['--params-file', str(CONFIG / name)]
    args += ['-p', f'pjm_recorder:bag_path:={tmp_path / "bag"}']
    context = Context()
    rclpy.init(context=context, args=args)
    nodes = []
    try:
        nodes.append(SimNode(context=context))
        reference = ReferenceNode(context=context)
        nodes.append(reference)
        nodes.append(RecorderNode(context=context))
        assert nodes[0].params == SimParams()
        assert reference.get_parameter('scenario').value == 'circle'
        assert reference.get_parameter('use_sim_time').value is True
        assert reference.get_parameter('sample_time').value == 0.01
    finally:
        for node in reversed(nodes):
            node.destroy_node()
        context.try_shutdown()


def _load_launch_file(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """The launch file as a module, over stand-ins of launch and launch_ros (PyPI has no Jazzy launch): each
    stand-in keeps what it was given, ``LaunchConfiguration(name).perform(context)`` reads ``context[name]``."""
    def action(name: str) -> type:
        return type(name, (), {'__init__': lambda self, *args, **kwargs: self.__dict__.update(args=args, **kwargs)})

    class LaunchConfiguration:
        def __init__(self, name: str) -> None:
            self.name = name

        def perform(self, context: dict[str, str]) -> str:
            return context[self.name]

    stand_ins = {
        'launch': {'LaunchDescription': action('LaunchDescription')},
        'launch.actions': {'DeclareLaunchArgument': action('DeclareLaunchArgument'),
                           'OpaqueFunction': action('OpaqueFunction')},
        'launch.conditions': {'IfCondition': action('IfCondition')},
        'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
        'launch_ros': {}, 'launch_ros.actions': {'Node': action('Node')},
    }
    for name, attributes in stand_ins.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('pjm_launch_under_test', LAUNCH)
    assert spec is not None and spec.loader is not None
    launch_file = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launch_file)
    return launch_file


@pytest.mark.parametrize('composed', ['false', 'true'])
def test_the_launch_file_gives_the_controller_s_task_to_the_simulator_and_the_recorder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, composed: str) -> None:
    """Task pose through the launch file (doc/pose.md): the recorder then records the task-pose topics without
    a topic list, as `pjm run` and pjm_graph do; the default config keeps the position task."""
    launch_file = _load_launch_file(monkeypatch)
    context = {'scenario': 'regulation', 'record': 'true', 'bag_path': str(tmp_path / 'bag'), 'composed': composed}
    pose_config = tmp_path / 'config'
    shutil.copytree(CONFIG, pose_config)
    controller = pose_config / 'pjm_controller.yaml'
    controller.write_text(controller.read_text().replace('task: position', 'task: pose'))
    assert 'task: pose' in controller.read_text()
    for config, task in ((CONFIG, 'position'), (pose_config, 'pose')):
        nodes = launch_file._graph(context, str(config))
        if composed == 'true':
            (graph,) = nodes
            sections = yaml.safe_load(Path(graph.parameters[-1]).read_text())
            Path(graph.parameters[-1]).unlink()
            values = {n: sections[n]['ros__parameters'] for n in ('pjm_sim', 'pjm_recorder')}
        else:
            values = {n.executable: n.parameters[-1] for n in nodes if n.executable in ('pjm_sim', 'pjm_recorder')}
        assert values['pjm_sim']['task'] == values['pjm_recorder']['task'] == task, (config, values)
        recorder = RecorderParams.from_dict({k: v for k, v in values['pjm_recorder'].items()
                                             if k == 'task'})
        assert (itf.REFERENCE_POSE in recorder.topic_names()) == (task == 'pose')
