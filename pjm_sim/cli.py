"""`pjm`: run the paper's scenarios end to end, and report on recorded bags.

Usage::

    pjm run {regulation,disturbance,circle,identify} [--params FILE] [--out DIR] [--engine ros|core]
            [--init paper|paper_literal|zero|random|true] [--seed N] [--duration S]
            [--excitation none|nullspace] [--gui]
    pjm report PATH [--out DIR] [--tolerance M] [--orientation-tolerance RAD]
    pjm sweep SPEC [--out DIR] [--max-runs N] [--workers N | --scheduler ADDRESS]
    pjm init-study [--out DIR] [--size full|small|smoke] [--workers N | --scheduler ADDRESS]
    pjm tune SPEC [--out DIR] [--trials N] [--workers N | --scheduler ADDRESS]

``pjm report`` on a bag that was never closed (the run was killed) first rewrites its complete
part beside it, as ``<bag>-recovered`` (doc/failures.md, "How a run can fail").
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

from pjm_control.errors import ControlError, ParameterError
from pjm_control.excitation import EXCITATIONS
from pjm_sim.analysis import NEVER, AnalysisError, peak_joint_velocity
from pjm_sim.engines import (
    ENGINES,
    INIT_CHOICES,
    RunError,
    apply_init,
    init_label,
    metadata_for,
    preflight,
    run,
)
from pjm_sim.extras import sweep_extra_hint
from pjm_sim.plant import SimulatorError
from pjm_sim.pose_metrics import ORIENTATION_TOLERANCE_RAD
from pjm_sim.recording import (
    OPEN_METADATA_FILE,
    Damage,
    RecordingError,
    check_storage,
    recover_bag,
    recovered_path,
    unclosed_storage,
)
from pjm_sim.run_config import META_INTERRUPTED, SCENARIOS, RunConfig

__all__ = ['main']

EXIT_USAGE = 2
EXIT_INTERRUPTED = 128 + signal.SIGINT  # 130
EXIT_TERMINATED = 128 + signal.SIGTERM  # 143
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
TOLERANCE_HELP = ('settling tolerance in metres: an axis has settled once |e_i| stays within it '
                  '(default 0.01)')
ORIENTATION_HELP = ('task pose: orientation settling tolerance in radians, per rotation axis '
                    f'(default {ORIENTATION_TOLERANCE_RAD:.6g}, 1 degree; doc/pose.md)')


class Progress:
    """A one-line progress bar on a terminal; a few plain lines otherwise.

    Once ``stop`` is set (Ctrl-C) it stops at the fraction last shown and says so once, so an
    engine's final ``progress(1.0)`` does not claim a stopped run reached 100%.
    """

    def __init__(self, stream: TextIO, label: str, *, stop: threading.Event | None = None) -> None:
        self.stream = stream
        self.label = label
        self.tty = stream.isatty()
        self.last = -1
        self.stop = stop
        self.stopped = False

    def __call__(self, fraction: float) -> None:
        if self.stop is not None and self.stop.is_set():
            self._stopped()
            return
        pct = int(100 * min(max(fraction, 0.0), 1.0))
        if self.tty:
            bar = '#' * (pct // 4) + '.' * (25 - pct // 4)
            self.stream.write(f'\r{self.label} [{bar}] {pct:3d}%')
            if pct == 100:
                self.stream.write('\n')
        elif pct // 25 > self.last // 25 or pct == 100 and self.last != 100:
            self.stream.write(f'{self.label}: {pct}%\n')
        self.last = pct
        self.stream.flush()

    def _stopped(self) -> None:
        if self.stopped:
            return
        self.stopped = True
        prefix = '\n' if self.tty and 0 <= self.last < 100 else ''
        self.stream.write(f'{prefix}{self.label}: stopped at {max(self.last, 0)}%\n')
        self.stream.flush()


@contextlib.contextmanager
def stop_on_signals(stop: threading.Event) -> Iterator[list[int]]:
    """Inside the block, the first SIGINT (Ctrl-C) or SIGTERM (``timeout``, ``docker stop``, systemd,
    CI cancellation) only sets ``stop``: the engines end between steps, so nothing lands mid-write,
    and the bag is closed and the report written. The signals received are appended to the yielded
    list. A second one acts as usual (SIGINT: KeyboardInterrupt; SIGTERM: the process ends)."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}

    def handler(signum: int, frame: object) -> None:
        received.append(signum)
        stop.set()
        for other, action in previous.items():
            signal.signal(other, action)

    for signum in STOP_SIGNALS:
        signal.signal(signum, handler)
    try:
        yield received
    finally:
        for signum, action in previous.items():
            signal.signal(signum, action)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='pjm', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    run = sub.add_parser('run', help='run a scenario on the simulated robot, record and report it',
                         description='Run a scenario end to end: simulate, control, record a bag, '
                                     'then write report.json, report.md and figures/.')
    run.add_argument('scenario', choices=SCENARIOS,
                     help='reference scenario (Section 4); must agree with the --params file\'s, if it has one')
    run.add_argument('--params', type=Path, metavar='FILE',
                     help='ROS 2 parameter YAML with pjm_sim / pjm_controller / pjm_reference / '
                          'pjm_recorder sections over the paper defaults (e.g. a run\'s params.yaml, '
                          'to reproduce it); the flags below override it only when given')
    run.add_argument('--out', type=Path, metavar='DIR',
                     help='output folder, must be new or empty (default: runs/<scenario>-<date>-<time>-<engine>)')
    run.add_argument('--engine', choices=ENGINES, default='ros',
                     help='ros: the real node graph in one process; core: same objects, no ROS')
    run.add_argument('--init', choices=INIT_CHOICES,
                     help='J_hat(0): the paper methodology, eq. (6) as printed, or a baseline '
                          '(true = the plant Jacobian at q0); default: init_method of --params, else paper')
    run.add_argument('--seed', type=int, metavar='N', help='seed of the random J_hat(0) (init_seed)')
    run.add_argument('--duration', type=float, metavar='S', help='run length in seconds of sim time')
    run.add_argument('--excitation', choices=EXCITATIONS,
                     help='joint motion for identification: none (the paper) or nullspace at the '
                          "excitation_* parameters' values; default: excitation of --params, else the scenario's")
    run.add_argument('--gui', action='store_true', help='watch in the PyBullet GUI')
    run.add_argument('--tolerance', type=float, default=0.01, metavar='M', help=TOLERANCE_HELP)
    run.add_argument('--orientation-tolerance', type=float, default=ORIENTATION_TOLERANCE_RAD, metavar='RAD',
                     help=ORIENTATION_HELP)
    report = sub.add_parser('report', help='recompute the report of a run folder or a bag',
                            description='Recompute report.json, report.md and figures/ from a bag alone. A bag that '
                                        'was never closed (a killed run) is first recovered '
                                        'into <bag>-recovered beside it; it is left untouched.')
    report.add_argument('path', type=Path, help='a run folder (with bag/) or a rosbag2 folder')
    report.add_argument('--out', type=Path, metavar='DIR', help='where to write, must be new or empty '
                        '(default: the run folder, or <bag>-report beside a bare bag)')
    report.add_argument('--tolerance', type=float, default=0.01, metavar='M', help=TOLERANCE_HELP)
    report.add_argument('--orientation-tolerance', type=float, default=ORIENTATION_TOLERANCE_RAD, metavar='RAD',
                        help=ORIENTATION_HELP)
    _add_sweep_parsers(sub)
    return parser


# --- sweep, init-study, tune (pjm_sim.sweep; needs the `sweep` extra) -------------------------
SWEEP_COMMANDS = ('sweep', 'init-study', 'tune', 'compare')


def _add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--workers', type=int, metavar='N',
                       help='local Dask cluster of N single-threaded worker processes (default: one per core)')
    group.add_argument('--scheduler', metavar='ADDRESS',
                       help='run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786')


def _add_sweep_parsers(sub: Any) -> None:
    sweep = sub.add_parser('sweep', help='run a parameter sweep on a Dask cluster',
                           description='Run every point of a sweep spec with the core engine and the '
                                       'analysis of `pjm report`; resumable (rerun with the same --out).')
    sweep.add_argument('spec', type=Path, help='sweep spec YAML (see config/sweeps/)')
    sweep.add_argument('--out', type=Path, metavar='DIR', help='results folder (default: runs/sweep-<spec name>)')
    sweep.add_argument('--max-runs', type=int, metavar='N', help='refuse a spec of more than N runs (default 100000)')
    _add_cluster_arguments(sweep)
    study = sub.add_parser('init-study', help="the paper's initialization question as a ready sweep",
                           description='J_hat(0) methods over goals and scenarios, a d0 domain map and the '
                                       'tuning bounds tested; resumable (rerun with the same --out).')
    study.add_argument('--out', type=Path, metavar='DIR', help='results folder (default: runs/init-study-<size>)')
    study.add_argument('--size', choices=('full', 'small', 'quick', 'smoke'), default='full',
                       help='full: 441-point d0 map of 30 s runs; small: 400 points of 15 s, fewer goals; '
                            'quick: 81 points of 15 s; smoke: seconds, proves nothing')
    study.add_argument('--part', action='append', choices=('methods', 'd0_map', 'bounds'), dest='parts',
                       help='run and report only this part (repeatable; default: all three)')
    study.add_argument('--d-i', type=float, nargs=2, metavar=('LOW', 'HIGH'), default=(-0.1, 0.1),
                       help="the D_i box of Corollary 1 (iii) the d0 map is judged with; the paper gives no "
                            "number, the default is the package's choice (default: -0.1 0.1)")
    _add_cluster_arguments(study)
    tune = sub.add_parser('tune', help='tune eta, mu, beta, C1, C2 with Optuna on a Dask cluster',
                          description='Seeded TPE search over the spec\'s parameters within the tuning '
                                      'bounds; writes trials.parquet, figures/, and best_params.yaml only when '
                                      'the best trial beats the defaults on the held-out goals '
                                      '(else best_trial_not_better.yaml).')
    tune.add_argument('spec', type=Path, help='tuning spec YAML (see config/sweeps/tune_youbot.yaml)')
    tune.add_argument('--out', type=Path, metavar='DIR', help='results folder, new or empty (default: '
                                                               'runs/tune-<spec name>-<time>)')
    tune.add_argument('--trials', type=int, metavar='N',
                      help='number of trials (default: the spec\'s, else 10 per searched value)')
    _add_cluster_arguments(tune)
    compare = sub.add_parser('compare', help='estimators side by side over robots, scenarios and excitation',
                             description='A sweep spec with robots: every run, then comparison.md/.parquet '
                                         'and figures/estimation_error.png; resumable (rerun with the same --out).')
    compare.add_argument('spec', type=Path, help='compare spec YAML (see config/sweeps/estimators.yaml)')
    compare.add_argument('--out', type=Path, metavar='DIR', help='results folder (default: runs/compare-<name>)')
    compare.add_argument('--keep-bags', action='store_true', help='keep DIR/bags/<id>/ (about 6 MB per 20 s run)')
    _add_cluster_arguments(compare)


def _sweep_main(args: argparse.Namespace) -> int:
    missing = sweep_extra_hint(f'pjm {args.command}')
    if missing is not None:
        print(f'pjm: error: {missing}', file=sys.stderr)
        return EXIT_USAGE
    from pjm_sim.sweep.commands import COMMAND_ERRORS, init_study, sweep, tune
    from pjm_sim.sweep.compare import compare

    command = {'sweep': sweep, 'init-study': init_study, 'tune': tune, 'compare': compare}[args.command]
    try:
        return command(args)
    except COMMAND_ERRORS as exc:
        print(f'pjm: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('pjm: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED


def _config(args: argparse.Namespace) -> RunConfig:
    """Defaults < the ``--params`` file < the flags the user gave (argparse defaults are None)."""
    config = RunConfig.load(args.params, scenario=args.scenario) if args.params else \
        RunConfig.from_sections({}, scenario=args.scenario)
    if args.duration is not None:
        config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=float(args.duration)),
                           config.recorder)
    if args.excitation is not None:
        config = RunConfig(config.sim, config.controller.replace(excitation=args.excitation), config.scenario,
                           config.recorder)
    if args.gui:
        _check_display()
        config = RunConfig(config.sim.replace(gui=True), config.controller, config.scenario, config.recorder)
    if args.init is not None or args.seed is not None:
        config = apply_init(config, args.init, seed=args.seed)
    for violation in config.controller.tuning_violations():  # only with allow_unsafe_tuning
        print(f'pjm: warning: allow_unsafe_tuning: {violation.warning}', file=sys.stderr)
    return config


def _check_display() -> None:
    """On Linux the PyBullet GUI needs an X display, and without one it ends the process: refuse first."""
    if not sys.platform.startswith('linux'):
        return
    display = os.environ.get('DISPLAY', '')
    fix = 'run without --gui, or under a display (e.g. xvfb-run pjm run ...)'
    if not display:
        raise RunError(f'--gui: no display (DISPLAY is not set); {fix}')
    host, _, number = display.rpartition(':')
    number = number.split('.')[0]
    if host in ('', 'unix') and number.isdigit() and not Path(f'/tmp/.X11-unix/X{number}').exists():
        raise RunError(f'--gui: no X server on DISPLAY={display} (no /tmp/.X11-unix/X{number}); {fix}')


def _out_dir(args: argparse.Namespace) -> Path:
    out = args.out or Path('runs') / f'{args.scenario}-{time.strftime("%Y%m%d-%H%M%S")}-{args.engine}'
    _check_new_or_empty(out)
    return out


def _check_new_or_empty(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RunError(f'--out {out}: exists and is not empty; choose a new folder')


def _summary(report: dict[str, Any], out: Path) -> str:
    s, f = report['settling_time_s'], report['final_abs_error_m']

    def fmt(v: float | None) -> str:
        return 'n/a' if v is None else f'{v:.3g}'

    def settled(v: float | None) -> str:  # a run that starts within the tolerance settles at t = 0
        return NEVER if v is None else 'from the start' if v == 0.0 else fmt(v)

    wall = report['wall_time_s']
    rows = [
        f"{report['scenario']} ({report['engine']} engine, init {report['init']}): "
        f"{report['duration_s']:.1f} s of sim time "
        + ('(wall time not recorded)' if wall is None else f'in {wall:.3g} s wall'),
        '| axis | settling time [s] | final abs error [m] | RMS error [m] |',
        '|---|---|---|---|',
    ]
    rows += [f"| {a} | {settled(s[a])} | {fmt(f[a])} | "
             f"{fmt(report['rms_error_m'][a])} |" for a in 'xyz']
    rows += ['RMS over the second half of the time after the last reference step (report.md gives the window)',
             f"max |omega| {fmt(peak_joint_velocity(report))}, "
             f"||epsilon|| final {fmt(report['estimation_error_final'])}, "
             f"max ||I - P_k|| {fmt(report['p_deviation_max'])}",
             f'report: {out / "report.md"}   figures: {out / "figures"}/']
    return '\n'.join(rows)


def _check_tolerance(tolerance: float, orientation: float = ORIENTATION_TOLERANCE_RAD) -> None:
    if not (tolerance > 0.0 and math.isfinite(tolerance)):
        raise RunError(f'--tolerance {tolerance!r}: give a settling tolerance > 0 in metres')
    if not (orientation > 0.0 and math.isfinite(orientation)):
        raise RunError(f'--orientation-tolerance {orientation!r}: give an orientation settling tolerance > 0 '
                       f'in radians')


def _run(args: argparse.Namespace) -> int:
    _check_tolerance(args.tolerance, args.orientation_tolerance)
    config = _config(args)
    out = _out_dir(args)
    preflight(config)
    out.mkdir(parents=True, exist_ok=True)
    _write_synced(out / 'params.yaml', config.dump())
    bag = out / 'bag'
    metadata = metadata_for(config, engine=args.engine, init=args.init or init_label(config))
    stop = threading.Event()
    progress = Progress(sys.stderr, f'{args.scenario} ({args.engine})', stop=stop)
    with stop_on_signals(stop) as received:
        result = run(args.engine, config, bag, metadata=metadata, progress=progress, stop=stop)
        from pjm_sim.report import write_report
        report = write_report(bag, out, tolerance=args.tolerance, orientation_tolerance=args.orientation_tolerance)
        print(_summary(report, out))
        _print_notes(report)
    if result.interrupted:
        name = signal.Signals(received[0]).name if received else 'stopped'
        print(f'interrupted ({name}): the bag is closed and the report covers what was run', file=sys.stderr)
    if received:
        return 128 + received[0]
    return EXIT_INTERRUPTED if result.interrupted else 0


def _write_synced(path: Path, text: str) -> None:
    """Write ``text`` and fsync it: params.yaml must survive a power loss during the run."""
    with path.open('w', encoding='utf-8') as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def _report(args: argparse.Namespace) -> int:
    _check_tolerance(args.tolerance, args.orientation_tolerance)
    path: Path = args.path
    if (path / 'bag').is_dir():
        bag, default = path / 'bag', path
    elif path.exists():
        bag, default = path, path.with_name(path.name + '-report')
    else:
        raise RunError(f'{path}: no such run folder or bag')
    out = args.out or default
    if args.out is not None and out.resolve() != default.resolve():  # the default rewrites its own report
        _check_new_or_empty(out)
    check = check_storage(bag)
    if unclosed_storage(bag) is not None or check.damage is not None:
        bag = _recovered(bag, check.damage)
    from pjm_sim.report import write_report
    report = write_report(bag, out, tolerance=args.tolerance, orientation_tolerance=args.orientation_tolerance)
    for note in check.notes:  # once the bag has been read: a refusal stays one line
        print(f'pjm: note: {note}', file=sys.stderr)
    print(_summary(report, out))
    _print_notes(report)
    return 0


def _recovered(bag: Path, damage: Damage | None) -> Path:
    """The closed bag rewritten from the unclosed or damaged ``bag`` (:func:`~pjm_sim.recording.recover_bag`),
    made now or found from an earlier ``pjm report``."""
    target = recovered_path(bag)
    why = 'was never closed' if damage is None else f'is damaged ({damage.describe()})'
    if (target / 'metadata.yaml').is_file():
        print(f'pjm: {bag} {why}; using the bag recovered from it earlier, {target}', file=sys.stderr)
        return target
    recovery = recover_bag(bag, out=target, metadata={META_INTERRUPTED: 'true'})
    steps = max(recovery.message_count.values())  # the per-step topics (the viewer's static ones have 1)
    until = 'nothing' if recovery.end_ns is None else f'up to {recovery.end_ns / 1e9:g} s'
    cause = '(the run was killed or crashed)' if damage is None else '(the whole chunks before the damage)'
    print(f'pjm: {"" if damage is None else "note: "}{bag} {why} {cause}: recovered {steps} message(s) on each '
          f'per-step topic, {until}, into {target}; {recovery.source} is untouched', file=sys.stderr)
    if not recovery.has_open_metadata:
        print(f'pjm: warning: {bag} has no {OPEN_METADATA_FILE}: its parameters are unknown', file=sys.stderr)
    return target


def _print_notes(report: dict[str, Any]) -> None:
    """The report's notes (what the bag lacks, which metrics are null) on stderr."""
    for note in report['notes']:
        print(f'pjm: note: {note}', file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pjm`` console script."""
    args = _parser().parse_args(argv)
    if args.command in SWEEP_COMMANDS:
        return _sweep_main(args)
    try:
        return _run(args) if args.command == 'run' else _report(args)
    except (ParameterError, ControlError, RunError, RecordingError, AnalysisError, SimulatorError) as exc:
        print(f'pjm: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('pjm: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == '__main__':
    sys.exit(main())
