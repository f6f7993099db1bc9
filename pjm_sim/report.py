"""report.json, report.md and figures of a run, from its bag."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pjm_control.controller import PJMController
from pjm_control.errors import ControlError
from pjm_sim.analysis import RunData, analyse, peak_joint_velocity
from pjm_sim.figures import FIGURES, write_figures

__all__ = ['PAPER', 'markdown', 'write_report']

PAPER = {
    'settling': 'z first at about 6 s, x at 10 s, y at 13 s (Fig. 5b)',
    'omega': '0.6 (saturation reached, Fig. 5c-d)',
    'epsilon': 'settles near 0.143-0.16 (Fig. 1, eq. 41)',
    'p_dev': 'within [0, 1.85] (eq. 11)',
    'disturbance': 're-converges within about 5 s (goal moved at 15 s, converged by 20 s)',
}


def _fmt(v: Any, unit: str = '') -> str:
    if v is None:
        return 'n/a'
    if isinstance(v, float):
        return f'{v:.4g}{unit}'
    return f'{v}{unit}'


def markdown(report: dict[str, Any], data: RunData, figures: dict[str, str]) -> str:
    """The human-readable report."""
    c = data.config.controller
    s = report['settling_time_s']
    after = report['settling_time_after_step_s']
    lines = [
        f"# pjm run: {report['scenario']} ({report['engine']} engine, init {report['init']})",
        '',
        '## Parameters',
        '',
        '| parameter | value |', '|---|---|',
        f"| Ts | {report['sample_time_s']} s |",
        f'| eta | {list(c.eta)} |', f'| mu | {c.mu} |', f'| xi | {c.xi} |',
        f'| C1, C2 | {c.c1}, {c.c2} |',
        f'| beta_x, beta_y, beta_z (NL..PL) | {list(c.beta_x)}, {list(c.beta_y)}, {list(c.beta_z)} |',
        f'| omega_sat, omega_0 | {c.omega_sat}, {c.omega_0} |',
        f'| J_hat(0) | {c.init_method} |',
        f"| duration | {_fmt(report['duration_s'], ' s')} |",
        '',
        '## J_hat(0) against Corollary 1',
        '',
        *_init_lines(data),
        '',
        '## Results beside the paper',
        '',
        '| quantity | this run | paper |', '|---|---|---|',
        f"| settling time to {report['settling_tolerance_m']} m (x, y, z) | "
        f"{_fmt(s['x'], ' s')}, {_fmt(s['y'], ' s')}, {_fmt(s['z'], ' s')} | {PAPER['settling']} |",
        '| final abs error (x, y, z) | ' + ', '.join(_fmt(report['final_abs_error_m'][a], ' m') for a in 'xyz')
        + ' | converged |',
        '| RMS error, second half (x, y, z) | ' + ', '.join(_fmt(report['rms_error_m'][a], ' m') for a in 'xyz')
        + ' | - |',
        f"| max abs joint velocity | {_fmt(peak_joint_velocity(report))} | {PAPER['omega']} |",
        f"| share of steps with a saturated joint | {_fmt(report['saturated_fraction'])} | - |",
        f"| ‖epsilon‖_F final / max | {_fmt(report['estimation_error_final'])} / "
        f"{_fmt(report['estimation_error_max'])} | {PAPER['epsilon']} |",
        f"| max ‖I - P_k‖_2 | {_fmt(report['p_deviation_max'])} | {PAPER['p_dev']} |",
    ]
    if report['scenario'] == 'disturbance':
        lines.append(f"| re-convergence after the goal moved at {report['reference_step_time_s']} s (x, y, z) | "
                     + ', '.join(_fmt(after[a], ' s') for a in 'xyz') + f" | {PAPER['disturbance']} |")
    lines += [
        f"| wall time, real-time factor | {_fmt(report['wall_time_s'], ' s')}, "
        f"{_fmt(report['real_time_factor'])} | - |",
        '',
        'Exact equality is not expected: the paper gives neither the sample time, nor the goals, the',
        'circle or the membership breakpoints, and its plant is not this PyBullet model. The choices',
        'made here are documented in the README ("Choices the paper leaves open").',
        '',
        '## Figures',
        '',
    ]
    for name, caption in FIGURES.items():
        why = figures.get(name)
        if why == '':
            lines.append(f'- [{caption}](figures/{name})')
        else:
            lines.append(f'- {caption}: MISSING ({why or "not produced"})')
    if report['notes']:
        lines += ['', '## Notes', ''] + [f'- {n}' for n in report['notes']]
    if report.get('interrupted'):
        lines += ['', '**The run was interrupted; the report covers what was run.**']
    return '\n'.join(lines) + '\n'


def _init_lines(data: RunData) -> list[str]:
    try:
        report = PJMController(data.config.controller).init_report
    except ControlError as exc:
        return [f'- not rebuilt: {exc}']
    return [f'- {line}' for line in report.summary().splitlines()]


def write_report(bag: Path, out_dir: Path, *, tolerance: float = 0.01) -> dict[str, Any]:
    """Compute and write report.json, report.md and figures/ for ``bag`` into ``out_dir``."""
    data, report = analyse(bag, tolerance=tolerance)
    figures = write_figures(data, out_dir / 'figures')
    (out_dir / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    (out_dir / 'report.md').write_text(markdown(report, data, figures))
    return report
