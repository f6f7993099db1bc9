"""Benchmark: peak memory of a run per engine, and `pjm report` on a long bag (time, memory).

Rows 7 and 8 of issue 13. Every measured thing runs in its own child process, whose peak RSS
(``ru_maxrss`` from ``os.wait4``) and wall time are taken:

* row 7, per engine: a regulation run of ``--short`` and of ``--long`` s of sim time (the
  engine only, bag written; no report). The growth of peak RSS per step between the two is set
  against the bag bytes per step, i.e. what is recorded: memory may grow only with that
  (budget <= 1x); it should not grow at all, since the bag is streamed to disk;
* row 8: ``pjm report`` (analysis, report, figures) on the core engine's two bags. The analysis
  must not be quadratic: its time on the long bag is set against ``long / short`` times its
  time on the short bag, a linear extrapolation (budget <= 1; the fixed cost of imports and
  figures keeps a linear analysis well below 1).

Defaults are the quick sizes of ``make bench`` (10 s and 100 s); ``--short 30 --long 300`` are the
sizes of the issue. Not a test.

    .venv/bin/python benchmarks/bench_memory.py [--short 10] [--long 100] [--engines core,ros] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _rows import Row, emit
from _scripts import executable

__all__ = ['main', 'rows']

_CHILD = '''
import json, sys
from pathlib import Path
from pjm_sim.engines import local_dds_environment, metadata_for, run
from pjm_sim.run_config import RunConfig
engine, duration, out = sys.argv[1], float(sys.argv[2]), Path(sys.argv[3])
local_dds_environment()
base = RunConfig()
config = RunConfig(base.sim, base.controller, base.scenario.replace(duration=duration), base.recorder)
result = run(engine, config, out / 'bag', metadata=metadata_for(config, engine=engine, init='paper'))
print(json.dumps({'steps': result.steps, 'wall_s': result.wall_time_s}))
'''


def _child(cmd: list[str]) -> tuple[float, int, str]:
    """Run ``cmd``; its wall time [s], peak RSS [bytes] and stdout."""
    with tempfile.TemporaryFile() as out:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read().decode()
    if proc.returncode:
        raise RuntimeError(f'{cmd[:3]} exited {proc.returncode}')
    return wall, usage.ru_maxrss * 1024, text


def _bag_bytes(bag: Path) -> int:
    return sum(f.stat().st_size for f in bag.iterdir())


def rows(*, short: float = 10.0, long: float = 100.0, engines: tuple[str, ...] = ('core', 'ros')) -> list[Row]:
    """Rows 7 (per engine) and 8."""
    out: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for engine in engines:
            runs = {}
            for duration in (short, long):
                folder = tmp / f'{engine}-{duration:g}'
                _, rss, text = _child([sys.executable, '-c', _CHILD, engine, str(duration), str(folder)])
                runs[duration] = (rss, json.loads(text.strip().splitlines()[-1])['steps'], _bag_bytes(folder / 'bag'))
            (rss_s, n_s, bag_s), (rss_l, n_l, bag_l) = runs[short], runs[long]
            # A long run peaking a few pages below the short one (allocator noise) is no growth;
            # the note keeps both peaks.
            growth = max(rss_l - rss_s, 0) / (n_l - n_s)
            recorded = (bag_l - bag_s) / (n_l - n_s)
            out.append(Row(f'{engine} engine, peak RSS growth per step', growth, 'B', 'bag bytes per step', recorded,
                           1.0, note=f'peak RSS {rss_s / 2**20:.0f} MiB ({short:g} s, {n_s} steps) -> '
                                     f'{rss_l / 2**20:.0f} MiB ({long:g} s, {n_l} steps)'))
        if 'core' in engines:
            out.append(_report_row(tmp, short, long))
    return out


def _report_row(tmp: Path, short: float, long: float) -> Row:
    pjm = str(executable('pjm'))
    figures = {}
    for duration in (short, long):
        figures[duration] = _child([pjm, 'report', str(tmp / f'core-{duration:g}'), '--out',
                                    str(tmp / f'report-{duration:g}')])[:2]
    (t_s, rss_s), (t_l, rss_l) = figures[short], figures[long]
    return Row(f'pjm report on a {long:g} s bag, wall time', t_l, 's',
               f'{long / short:g} x its time on a {short:g} s bag', t_s * long / short, 1.0,
               note=f'{short:g} s bag: {t_s:.2f} s, {rss_s / 2**20:.0f} MiB peak; {long:g} s bag: {t_l:.2f} s, '
                    f'{rss_l / 2**20:.0f} MiB peak (time ratio {t_l / t_s:.2f} for {long / short:g}x the steps)')


def main() -> None:
    """Print the rows."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--short', type=float, default=10.0, help='sim time of the short run [s]')
    parser.add_argument('--long', type=float, default=100.0, help='sim time of the long run [s]')
    parser.add_argument('--engines', default='core,ros', help='engines, comma-separated')
    parser.add_argument('--json', action='store_true', help='print the rows as JSON')
    args = parser.parse_args()
    emit(rows(short=args.short, long=args.long, engines=tuple(args.engines.split(','))), as_json=args.json)


if __name__ == '__main__':
    main()
