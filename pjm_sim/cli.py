"""`pjm`: run the paper's scenarios end to end, and report on recorded bags.

    pjm run {regulation,disturbance,circle} [--params FILE] [--out DIR] [--engine ros|core]
            [--init paper|paper_literal|zero|random|true] [--seed N] [--duration S] [--gui]
    pjm report PATH [--out DIR]
    pjm sweep SPEC [--out DIR] [--workers N | --scheduler ADDRESS]
    pjm init-study [--out DIR] [--size full|small|smoke] [--workers N | --scheduler ADDRESS]
    pjm tune SPEC [--out DIR] [--trials N] [--workers N | --scheduler ADDRESS]
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

from pjm_control.errors import ControlError, ParameterError
from pjm_sim.analysis import AnalysisError
from pjm_sim.engines import ENGINES, INIT_CHOICES, RunError, apply_init, metadata_for, preflight, run
from pjm_sim.plant import SimulatorError
from pjm_sim.recording import RecordingError
from pjm_sim.run_config import SCENARIOS, RunConfig

__all__ = ['main']

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class Progress:
    """A one-line progress bar on a terminal; a few plain lines otherwise."""

    def __init__(self, stream: TextIO, label: str) -> None:
        self.stream = stream
        self.label = label
        self.tty = stream.isatty()
        self.last = -1

    def __call__(self, fraction: float) -> None:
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


@contextlib.contextmanager
def sigint_sets(stop: threading.Event) -> Iterator[threading.Event]:
    """Inside the block, the first Ctrl-C only sets ``stop`` (the engines end between steps, so no
    KeyboardInterrupt lands mid-write); a second one interrupts as usual."""
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: object) -> None:
        stop.set()
        signal.signal(signal.SIGINT, previous)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='pjm', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    run = sub.add_parser('run', help='run a scenario on the simulated robot, record and report it',
                         description='Run a scenario end to end: simulate, control, record a bag, '
                                     'then write report.json, report.md and figures/.')
    run.add_argument('scenario', choices=SCENARIOS, help='reference scenario (Section 4)')
    run.add_argument('--params', type=Path, metavar='FILE',
                     help='ROS 2 parameter YAML with pjm_sim / pjm_controller / pjm_reference / '
                          'pjm_recorder sections (defaults: the paper)')
    run.add_argument('--out', type=Path, metavar='DIR',
                     help='output folder, must be new or empty (default: runs/<scenario>-<time>)')
    run.add_argument('--engine', choices=ENGINES, default='ros',
                     help='ros: the real node graph in one process; core: same objects, no ROS')
    run.add_argument('--init', choices=INIT_CHOICES, default='paper',
                     help='J_hat(0): the paper methodology, eq. (6) as printed, or a baseline '
                          '(true = the plant Jacobian at q0)')
    run.add_argument('--seed', type=int, metavar='N', help='seed of the random J_hat(0)')
    run.add_argument('--duration', type=float, metavar='S', help='run length in seconds of sim time')
    run.add_argument('--gui', action='store_true', help='watch in the PyBullet GUI')
    run.add_argument('--tolerance', type=float, default=0.01, metavar='M',
                     help='settling tolerance in metres (default 0.01)')
    report = sub.add_parser('report', help='recompute the report of a run folder or a bag',
                            description='Recompute report.json, report.md and figures/ from a bag alone.')
    report.add_argument('path', type=Path, help='a run folder (with bag/) or a rosbag2 folder')
    report.add_argument('--out', type=Path, metavar='DIR', help='where to write (default: the run folder, '
                        'or <bag>-report beside a bare bag)')
    report.add_argument('--tolerance', type=float, default=0.01, metavar='M')
    _add_sweep_parsers(sub)
    return parser


# --- sweep, init-study, tune (pjm_sim.sweep; needs the `sweep` extra) -------------------------
SWEEP_COMMANDS = ('sweep', 'init-study', 'tune')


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
    _add_cluster_arguments(sweep)
    study = sub.add_parser('init-study', help="the paper's initialization question as a ready sweep",
                           description='J_hat(0) methods over goals and scenarios, a d0 domain map and the '
                                       'tuning bounds tested; resumable (rerun with the same --out).')
    study.add_argument('--out', type=Path, metavar='DIR', help='results folder (default: runs/init-study-<size>)')
    study.add_argument('--size', choices=('full', 'small', 'smoke'), default='full',
                       help='full: the study as documented; small: fewer goals, shorter runs; smoke: seconds')
    _add_cluster_arguments(study)
    tune = sub.add_parser('tune', help='tune eta, mu, beta, C1, C2 with Optuna on a Dask cluster',
                          description='Seeded TPE search over the spec\'s parameters within the tuning '
                                      'bounds; writes best_params.yaml, trials.parquet and figures/.')
    tune.add_argument('spec', type=Path, help='tuning spec YAML (see config/sweeps/tune_youbot.yaml)')
    tune.add_argument('--out', type=Path, metavar='DIR', help='results folder, new or empty (default: '
                                                               'runs/tune-<spec name>-<time>)')
    tune.add_argument('--trials', type=int, metavar='N', help='number of trials (default: the spec\'s)')
    _add_cluster_arguments(tune)


def _sweep_main(args: argparse.Namespace) -> int:
    from pjm_sim.sweep.commands import COMMAND_ERRORS, init_study, sweep, tune

    command = {'sweep': sweep, 'init-study': init_study, 'tune': tune}[args.command]
    try:
        return command(args)
    except COMMAND_ERRORS as exc:
        print(f'pjm: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('pjm: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED


def _config(args: argparse.Namespace) -> RunConfig:
    config = RunConfig.load(args.params, scenario=args.scenario) if args.params else \
        RunConfig.from_sections({}, scenario=args.scenario)
    if args.duration is not None:
        config = RunConfig(config.sim, config.controller, config.scenario.replace(duration=float(args.duration)),
                           config.recorder)
    if args.gui:
        config = RunConfig(config.sim.replace(gui=True), config.controller, config.scenario, config.recorder)
    config = apply_init(config, args.init, seed=args.seed)
    for violation in config.controller.tuning_violations():  # only with allow_unsafe_tuning
        print(f'pjm: warning: allow_unsafe_tuning: {violation}', file=sys.stderr)
    return config


def _out_dir(args: argparse.Namespace) -> Path:
    out = args.out or Path('runs') / f'{args.scenario}-{time.strftime("%Y%m%d-%H%M%S")}-{args.engine}'
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RunError(f'--out {out}: exists and is not empty; choose a new folder')
    return out


def _summary(report: dict[str, Any], out: Path) -> str:
    s, f = report['settling_time_s'], report['final_abs_error_m']

    def fmt(v: float | None) -> str:
        return 'never' if v is None else f'{v:.3g}'

    rows = [
        f"{report['scenario']} ({report['engine']} engine, init {report['init']}): "
        f"{report['duration_s']:.1f} s of sim time in {fmt(report['wall_time_s'])} s wall",
        '| axis | settling time [s] | final abs error [m] | RMS 2nd half [m] |',
        '|---|---|---|---|',
    ]
    rows += [f"| {a} | {fmt(s[a])} | {f[a]:.3g} | {report['rms_error_m'][a]:.3g} |" for a in 'xyz']
    rows += [f"max |omega| {max(report['max_abs_joint_velocity'].values()):.3g}, "
             f"||epsilon|| final {fmt(report['estimation_error_final'])}, "
             f"max ||I - P_k|| {fmt(report['p_deviation_max'])}",
             f'report: {out / "report.md"}   figures: {out / "figures"}/']
    return '\n'.join(rows)


def _check_tolerance(tolerance: float) -> None:
    if not (tolerance > 0.0 and math.isfinite(tolerance)):
        raise RunError(f'--tolerance {tolerance!r}: give a settling tolerance > 0 in metres')


def _run(args: argparse.Namespace) -> int:
    _check_tolerance(args.tolerance)
    config = _config(args)
    out = _out_dir(args)
    preflight(config)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'params.yaml').write_text(config.dump())
    bag = out / 'bag'
    metadata = metadata_for(config, engine=args.engine, init=args.init)
    progress = Progress(sys.stderr, f'{args.scenario} ({args.engine})')
    with sigint_sets(threading.Event()) as stop:
        result = run(args.engine, config, bag, metadata=metadata, progress=progress, stop=stop)
    from pjm_sim.report import write_report
    report = write_report(bag, out, tolerance=args.tolerance)
    print(_summary(report, out))
    if result.interrupted:
        print('interrupted: the bag is closed and the report covers what was run', file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def _report(args: argparse.Namespace) -> int:
    _check_tolerance(args.tolerance)
    path: Path = args.path
    if (path / 'bag').is_dir():
        bag, out = path / 'bag', args.out or path
    elif path.exists():
        bag, out = path, args.out or path.with_name(path.name + '-report')
    else:
        raise RunError(f'{path}: no such run folder or bag')
    from pjm_sim.report import write_report
    report = write_report(bag, out, tolerance=args.tolerance)
    print(_summary(report, out))
    return 0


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
