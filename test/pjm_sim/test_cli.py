"""`pjm run` and `pjm report` from the command line."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from cli_run import run_with_params
from pjm_sim.cli import Progress, main
from pjm_sim.recording import OPEN_METADATA_FILE
from pjm_sim.run_config import RunConfig

PJM = [sys.executable, '-m', 'pjm_sim.cli']


@dataclass
class Recorded:
    """One `pjm run`: its exit code, its folder and what it printed."""

    code: int
    out: Path
    stdout: str


@pytest.fixture(scope='module')
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    """One `pjm run regulation --engine core` with its figures, for the tests that read or report a run (a test
    that writes into the folder works on a copy)."""
    out = tmp_path_factory.mktemp('cli') / 'run'
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(['run', 'regulation', '--engine', 'core', '--duration', '1.0', '--out', str(out)])
    return Recorded(code, out, stdout.getvalue())


def _copy(recorded: Recorded, tmp_path: Path) -> Path:
    return Path(shutil.copytree(recorded.out, tmp_path / 'run'))


def test_run_writes_everything_and_report_reproduces_it(recorded, tmp_path, report_json_only):
    out = recorded.out
    assert recorded.code == 0
    for name in ('params.yaml', 'report.json', 'report.md', 'bag/metadata.yaml',
                 'figures/fig1_estimation_regulation_paper.png', 'figures/fig3_memberships_regulation_paper.png',
                 'figures/figA2_fren_input_regulation_paper.png', 'figures/path_3d_regulation_paper.png'):
        assert (out / name).exists(), name
    assert 'settling time' in recorded.stdout
    first = (out / 'report.json').read_text()
    report = json.loads(first)
    assert report['engine'] == 'core' and report['duration_s'] == pytest.approx(1.0)
    copy = _copy(recorded, tmp_path)
    (copy / 'report.json').unlink()
    assert main(['report', str(copy)]) == 0
    assert (copy / 'report.json').read_text() == first
    assert main(['report', str(copy / 'bag'), '--out', str(tmp_path / 'again')]) == 0
    assert (tmp_path / 'again' / 'report.json').read_text() == first
    config = RunConfig.load(out / 'params.yaml')
    assert config.scenario.duration == 1.0


@pytest.mark.usefixtures('report_json_only')
def test_params_file_overrides(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('pjm_controller:\n  ros__parameters:\n    xi: 0.1\n'
                      'pjm_reference:\n  ros__parameters:\n    goal_offset: [0.1, 0.0, 0.0]\n')
    out = tmp_path / 'run'
    assert main(['run', 'regulation', '--engine', 'core', '--duration', '0.2', '--params', str(params),
                 '--out', str(out)]) == 0
    config = RunConfig.load(out / 'params.yaml')
    assert config.controller.xi == 0.1 and config.scenario.goal_offset == (0.1, 0.0, 0.0)


@pytest.mark.usefixtures('report_json_only')
def test_excitation_flag_overrides_the_params_file_and_the_scenario(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('pjm_controller:\n  ros__parameters:\n    excitation: nullspace\n')
    for scenario, extra, expected in (('regulation', ['--params', str(params), '--excitation', 'none'], 'none'),
                                      ('regulation', ['--excitation', 'nullspace'], 'nullspace'),
                                      ('identify', ['--excitation', 'none'], 'none')):
        out = tmp_path / f'{scenario}-{expected}-{len(extra)}'
        assert main(['run', scenario, '--engine', 'core', '--duration', '0.2', *extra, '--out', str(out)]) == 0
        assert RunConfig.load(out / 'params.yaml').controller.excitation == expected, extra


def _assert_refused_before_anything_runs(tmp_path, capsys, text: str, words: str) -> None:
    """pjm run with the params file ``text`` exits 2 with one line containing ``words``, writing nothing."""
    params = tmp_path / 'p.yaml'
    params.write_text(text)
    out = tmp_path / 'run'
    assert main(['run', 'regulation', '--engine', 'core', '--params', str(params), '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('pjm: error: ') and words in err[0], err
    assert not out.exists()


@pytest.mark.parametrize('text, words', [
    ('pjm_controller:\n  ros__parameters:\n    etta: 0.5\n', 'etta: unknown parameter'),
    ('pjm_controller:\n  ros__parameters:\n    mu: 1\n', 'mu: expected a float'),
    ('pjm_controller:\n  ros__parameters:\n    xi: 2.0\n', 'xi: value 2.0 is outside (0, 1)'),
    ('pjm_controller:\n  ros__parameters:\n    eta: [5.0, 0.5, 0.1]\n', 'eta[0]: value 5.0 violates'),
    ('pjm_contoller:\n  ros__parameters:\n    mu: 1.0\n', 'pjm_contoller: unknown node section'),
])
def test_bad_params_exit_before_anything_runs(tmp_path, capsys, text, words):
    _assert_refused_before_anything_runs(tmp_path, capsys, text, words)


PANDA_SIM = ('pjm_sim:\n  ros__parameters:\n    urdf_path: franka_panda/panda.urdf\n'
             '    ee_link: panda_grasptarget\n')
PANDA_ARM = '[' + ', '.join(f'panda_joint{i}' for i in range(1, 8)) + ']'


def _panda_controller(joint_names: str) -> str:
    seven = ', '.join(['0.0'] * 7)
    return (f'pjm_controller:\n  ros__parameters:\n    joint_names: {joint_names}\n'
            f'    init_joint_types: [{", ".join(["revolute"] * 7)}]\n'
            f'    init_joint_axes: [z, any, any, any, any, any, none]\n'
            f'    init_b0: [{seven}]\n    init_c0: [{seven}]\n    init_d0: [{seven}]\n')


@pytest.mark.parametrize('text, words', [
    # The controller's joint_names against the sim's command_joints (here: every movable joint).
    (PANDA_SIM + _panda_controller(PANDA_ARM),
     "pjm_controller joint_names ['panda_joint1', 'panda_joint2', 'panda_joint3', 'panda_joint4', 'panda_joint5', "
     "'panda_joint6', 'panda_joint7'] differ from the simulated robot's movable joints (pjm_sim command_joints "
     "empty) ['panda_joint1', 'panda_joint2', 'panda_joint3', 'panda_joint4', 'panda_joint5', 'panda_joint6', "
     "'panda_joint7', 'panda_finger_joint1', 'panda_finger_joint2']"),
    # The same joints in another order are refused too: the command carries no names.
    (PANDA_SIM + f'    command_joints: {PANDA_ARM}\n' + _panda_controller(
        '[panda_joint2, panda_joint1, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]'),
     "differ from pjm_sim command_joints ['panda_joint1', 'panda_joint2'"),
    (PANDA_SIM + '    command_joints: [panda_joint1, gripper]\n',
     "command_joints[1]: 'gripper' is not a movable joint of panda.urdf"),
    ('pjm_sim:\n  ros__parameters:\n    q0_joints: [base_x]\n    q0: [0.1, 0.2]\n',
     'q0_joints: names 1 joints but q0 has 2 values'),
    ('pjm_sim:\n  ros__parameters:\n    command_joints: [base_x, base_x]\n',
     "command_joints[1]: 'base_x' is given twice"),
])
def test_joint_lists_are_checked_before_anything_runs(tmp_path, capsys, text, words):
    _assert_refused_before_anything_runs(tmp_path, capsys, text, words)


def test_unknown_scenario_and_busy_folder_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(['run', 'spiral'])
    assert info.value.code == 2 and "invalid choice: 'spiral'" in capsys.readouterr().err
    busy = tmp_path / 'busy'
    busy.mkdir()
    (busy / 'keep.txt').write_text('mine')
    assert main(['run', 'regulation', '--engine', 'core', '--out', str(busy)]) == 2
    assert 'not empty' in capsys.readouterr().err
    assert sorted(p.name for p in busy.iterdir()) == ['keep.txt']


def test_report_on_missing_path(tmp_path, capsys):
    assert main(['report', str(tmp_path / 'nothing')]) == 2
    assert 'no such run folder or bag' in capsys.readouterr().err


@pytest.mark.parametrize('signum, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize('engine', ['core', 'ros'])
def test_sigint_and_sigterm_close_the_bag_and_still_report(tmp_path, engine, signum, code):
    out = tmp_path / 'run'
    proc = subprocess.Popen([*PJM, 'run', 'circle', '--engine', engine, '--duration', '600.0', '--out', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:  # until some steps are recorded
            bags = list(out.glob('bag/*.mcap'))
            if bags and bags[0].stat().st_size > 100_000:
                break
            time.sleep(0.05)
        proc.send_signal(signum)
        # a hang guard, not a measure: the report and figures after the signal took > 60 s at load 11-20
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, stderr
    report = json.loads((out / 'report.json').read_text())
    assert report['interrupted'] and 0 < report['duration_s'] < 600.0 and not report['recovered']
    assert (out / 'bag' / 'metadata.yaml').exists() and (out / 'figures' / 'fig7b_errors_circle_paper.png').exists()
    assert f'interrupted ({signal.Signals(signum).name})' in stderr
    assert '100%' not in stderr and 'stopped at' in stderr
    assert not (out / 'bag' / OPEN_METADATA_FILE).exists()


KILLABLE = """
import sys
from pjm_sim.cli import main
from pjm_sim.recording import OPEN_METADATA_FILE
from pjm_sim.recording import BagWriter

last = [None]

def traced(write, stamp_at):
    def wrapper(self, *args):
        write(self, *args)
        timestamp_ns = args[stamp_at]
        if timestamp_ns != last[0]:  # the newest bag time handed to the writer, once per step
            last[0] = timestamp_ns
            print(timestamp_ns, flush=True)
    return wrapper

BagWriter.write, BagWriter.write_raw, BagWriter.write_step = (
    traced(BagWriter.write, 1), traced(BagWriter.write_raw, 1), traced(BagWriter.write_step, 0))
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.usefixtures('report_json_only')
@pytest.mark.parametrize('engine, seed', [('core', 1), ('ros', 3)])
def test_sigkill_at_a_random_moment_then_report_recovers_all_but_the_last_second(tmp_path, capsys, engine, seed):
    out = tmp_path / 'run'
    duration = 2.0
    wait_steps = random.Random(seed).randint(2, int(0.9 * duration / 0.01))  # after the first state
    proc = subprocess.Popen([sys.executable, '-c', KILLABLE, 'run', 'circle', '--engine', engine, '--duration',
                             str(duration), '--out', str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        for _ in range(wait_steps):
            assert proc.stdout.readline(), proc.communicate(timeout=60)[1]
        proc.kill()
        written = [int(line) for line in proc.stdout.read().split() if line.isdigit()]
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    last_written_s = (written[-1] if written else 0) / 1e9
    storage = out / 'bag' / 'bag.mcap'
    digest = hashlib.sha256(storage.read_bytes()).hexdigest()
    assert not (out / 'bag' / 'metadata.yaml').exists() and (out / 'params.yaml').exists()
    assert main(['report', str(out)]) == 0
    assert 'bag/bag.mcap is untouched' in capsys.readouterr().err
    assert hashlib.sha256(storage.read_bytes()).hexdigest() == digest
    assert sorted(p.name for p in (out / 'bag').iterdir()) == ['bag.mcap', OPEN_METADATA_FILE]
    assert (out / 'bag-recovered' / 'metadata.yaml').exists()
    report = json.loads((out / 'report.json').read_text())
    assert report['recovered'] and report['interrupted'] and report['engine'] == engine
    assert report['scenario'] == 'circle'  # the parameters survived
    assert last_written_s - report['recovered_until_s'] <= 1.0, (last_written_s, report['recovered_until_s'])
    assert any('recovered from the unclosed bag bag/bag.mcap' in n for n in report['notes'])
    if engine == 'core':  # again (once is enough): the recovered bag is reused
        assert main(['report', str(out)]) == 0
        assert 'using the bag recovered from it earlier' in capsys.readouterr().err
        assert json.loads((out / 'report.json').read_text()) == report


def test_report_on_an_unclosed_bag_without_anything_complete_says_so(tmp_path, capsys):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag.mcap').write_bytes(b'\x89MCAP0\r\n')
    assert main(['report', str(bag)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'nothing is recoverable' in err[0]
    (bag / 'bag.mcap').unlink()
    assert main(['report', str(bag)]) == 2
    assert 'is not a rosbag2 bag (no metadata.yaml and no .mcap or .db3 file)' in capsys.readouterr().err


def test_help_on_every_subcommand():
    for args in (['--help'], ['run', '--help'], ['report', '--help']):
        res = subprocess.run([*PJM, *args], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and 'usage: pjm' in res.stdout


@pytest.mark.usefixtures('report_json_only')
def test_ros_and_core_engines_agree_and_report_reproduces(tmp_path):
    reports = {}
    early = tmp_path / 'early.yaml'  # the goal jumps at 1 s instead of 15 s: the same case in 2 s of sim time
    early.write_text('pjm_reference:\n  ros__parameters:\n    disturbance_time: 1.0\n')
    for engine in ('ros', 'core'):
        out = tmp_path / engine
        assert main(['run', 'disturbance', '--engine', engine, '--duration', '2.0', '--params', str(early),
                     '--out', str(out)]) == 0
        reports[engine] = json.loads((out / 'report.json').read_text())
    text = (tmp_path / 'ros' / 'report.json').read_text()
    assert main(['report', str(tmp_path / 'ros')]) == 0
    assert (tmp_path / 'ros' / 'report.json').read_text() == text
    ros, core = reports['ros'], reports['core']
    assert ros['engine'] == 'ros' and core['engine'] == 'core' and ros['steps'] == 201
    for key in ('engine', 'wall_time_s', 'real_time_factor'):
        ros.pop(key), core.pop(key)
    assert ros == core


@pytest.mark.usefixtures('no_figure_files')
def test_unsafe_tuning_override_runs_with_a_warning(tmp_path, capsys):
    code, out = run_with_params(tmp_path, 'pjm_controller:\n  ros__parameters:\n    eta: [3.0, 0.5, 0.1]\n'
                                          '    allow_unsafe_tuning: true\n', '--duration', '1.0')
    assert code == 0
    err = capsys.readouterr().err
    assert 'warning: allow_unsafe_tuning: eta[0]: value 3.0 violates' in err
    assert 'running anyway because allow_unsafe_tuning is true' in err and 'set allow_unsafe_tuning' not in err
    assert '(ii) holds: rank 3 of 3' in (out / 'report.md').read_text()


@pytest.mark.parametrize('text', [
    'pjm_controller:\n  ros__parameters:\n    mu: 1\n',
    'pjm_sim:\n  ros__parameters:\n    urdf_path: nope.urdf\n',
    'pjm_sim:\n  ros__parameters:\n    q0: [0.0, 0.0]\n',
    'pjm_controller:\n  ros__parameters:\n    eta: [1, 2\n',
])
def test_bad_input_is_one_line_on_stderr_and_writes_nothing(tmp_path, text):
    params = tmp_path / 'p.yaml'
    params.write_text(text)
    out = tmp_path / 'run'
    res = subprocess.run([*PJM, 'run', 'regulation', '--engine', 'core', '--params', str(params), '--out', str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('pjm: error: '), res.stderr
    assert res.stdout == '' and not out.exists()


@pytest.mark.usefixtures('report_json_only')
def test_report_out_must_be_new_or_empty(recorded, tmp_path, capsys):
    run_dir = _copy(recorded, tmp_path)
    busy = tmp_path / 'busy'
    busy.mkdir()
    (busy / 'keep.txt').write_text('mine')
    capsys.readouterr()
    assert main(['report', str(run_dir), '--out', str(busy)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('pjm: error: --out') and 'not empty' in err[0]
    assert sorted(p.name for p in busy.iterdir()) == ['keep.txt']
    assert main(['report', str(run_dir), '--out', str(run_dir)]) == 0  # its own default folder


@pytest.mark.parametrize('display', [None, ':987'])
def test_gui_without_a_display_is_one_error_line_and_leaves_nothing(tmp_path, display):
    env = {k: v for k, v in os.environ.items() if k != 'DISPLAY'}
    if display is not None:
        env['DISPLAY'] = display
    out = tmp_path / 'run'
    res = subprocess.run([*PJM, 'run', 'regulation', '--engine', 'core', '--gui', '--duration', '0.3',
                          '--out', str(out)], capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('pjm: error: --gui'), res.stderr
    assert res.stdout == '' and not out.exists()


@pytest.mark.usefixtures('report_json_only')
def test_help_names_the_default_folder_and_the_tolerance(tmp_path, monkeypatch):
    env = dict(os.environ, COLUMNS='400')
    run_help = subprocess.run([*PJM, 'run', '--help'], capture_output=True, text=True, timeout=60, env=env).stdout
    report_help = subprocess.run([*PJM, 'report', '--help'], capture_output=True, text=True, timeout=60,
                                 env=env).stdout
    assert 'runs/<scenario>-<date>-<time>-<engine>' in run_help
    tolerance = [line for line in report_help.splitlines() if '--tolerance' in line]
    assert tolerance and 'settling tolerance in metres' in tolerance[-1]
    monkeypatch.chdir(tmp_path)
    assert main(['run', 'regulation', '--engine', 'core', '--duration', '0.2']) == 0
    made = [p.name for p in (tmp_path / 'runs').iterdir()]
    assert len(made) == 1 and re.fullmatch(r'regulation-\d{8}-\d{6}-core', made[0]), made


def test_progress_stops_where_the_run_stopped():
    stop = threading.Event()
    stream = io.StringIO()
    progress = Progress(stream, 'circle (core)', stop=stop)
    progress(0.0)
    progress(0.5)
    stop.set()
    progress(1.0)  # what an engine reports after it ended
    progress(1.0)
    text = stream.getvalue()
    assert '100%' not in text and text.count('stopped at 50%') == 1, text
