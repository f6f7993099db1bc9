"""report.json, report.md and figures of a run, from its bag.

report.md sets each result beside what the paper reports for the same scenario: regulation
Fig. 5, disturbance Fig. 6, circle Fig. 7 (:data:`PAPER`); Fig. 1 and eq. (11) are the paper's one
estimation run and hold for every scenario. An axis that never settles is ``null`` in report.json
and ``never settled`` in every text (:data:`NEVER`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ControlError
from pjm_control.pose_controller import make_controller
from pjm_sim import pose_figures
from pjm_sim.analysis import NEVER, RunData, analyse, peak_joint_velocity, rms_window
from pjm_sim.estimation_metrics import estimator_text, markdown_rows
from pjm_sim.figures import FigureStatus, scenario_figure_number, write_figures
from pjm_sim.pose_metrics import ORIENTATION_TOLERANCE_RAD
from pjm_sim.recording import RecordingError, read_robot_description

__all__ = ['NEVER', 'PAPER', 'PAPER_ESTIMATION', 'PICTURE_CAPTION', 'fmt_seconds', 'fmt_settling', 'init_text',
           'markdown', 'picture_name', 'write_picture', 'write_report']

PICTURE_CAPTION = ('The robot at the first (left) and the last (right) state, the end-effector path, goal chi_d '
                   'as a red ring (PyBullet TinyRenderer)')
"""Caption of the rendered picture in report.md."""

PAPER: dict[str, dict[str, str]] = {
    'regulation': {
        'settling': 'z first at about 6 s, x at 10 s, y at 13 s (Fig. 5b)',
        'final': 'converged (Fig. 5b)',
        'rms': '-',
        'omega': '0.6 m/s and +-0.6 rad/s: saturation reached (Fig. 5c-d)',
    },
    'disturbance': {
        'settling': 'the errors converge again by 20 s (Fig. 6b)',
        'after': 'about 5 s: goal moved at 15 s, converged again by 20 s (Fig. 6b)',
        'final': 'converged again (Fig. 6b)',
        'rms': '-',
        'omega': '0.6 m/s prismatic and +-0.6 rad/s revolute during the disturbance (Fig. 6c-d)',
    },
    'circle': {
        'settling': 'no settling time given: x and y follow the circle, z stays constant (Fig. 7a)',
        'final': 'tracking error plotted, not quantified (Fig. 7b)',
        'rms': 'tracking error plotted, not quantified (Fig. 7b)',
        'omega': 'prismatic joints follow the periodic motion (Fig. 7c)',
        'revolute': 'revolute velocities remain close to zero to keep the arm posture (Fig. 7d)',
    },
}
"""What the paper reports per scenario, keyed by row."""

PAPER_ESTIMATION = {
    'epsilon': 'settles near 0.143-0.16 (Fig. 1, eq. 41)',
    'p_dev': 'within [0, 1.85] (eq. 11, Fig. 1)',
}
"""The paper's one estimation run (Fig. 1), quoted for every scenario."""


def _fmt(v: Any, unit: str = '') -> str:
    if v is None:
        return 'n/a'
    if isinstance(v, float):
        return f'{v:.4g}{unit}'
    return f'{v}{unit}'


def fmt_settling(v: float | None, *, start: float | None = None) -> str:
    """A settling time in s, or :data:`NEVER`; ``from the start`` if it is the run's first time ``start``."""
    if v is not None and start is not None and v <= start:
        return 'from the start'
    return NEVER if v is None else f'{v:.3g} s'


_DESCRIPTION = ('joint_names', 'init_joint_types', 'init_joint_axes', 'init_b0', 'init_c0', 'init_d0')
"""The fields of ControllerParams that describe the robot to the J_hat(0) methodology (eqs. 5-10)."""


def init_text(c: ControllerParams, init: str) -> str:
    """How report.md names J_hat(0): the paper's methodology on another robot's description says so."""
    defaults = ControllerParams()
    if init == 'paper' and any(getattr(c, f) != getattr(defaults, f) for f in _DESCRIPTION):
        return "the robot's own (the paper's methodology, eqs. 5-10, on this robot's description)"
    return init


def fmt_seconds(v: float | None) -> str:
    """A time such as a sample time in s, without float noise (0.009999999999999787 -> 0.01 s)."""
    return 'n/a' if v is None else f'{v:.6g} s'


def _paper(report: Mapping[str, Any]) -> dict[str, str]:
    return PAPER.get(report['scenario'], {'settling': '-', 'final': '-', 'rms': '-', 'omega': '-'})


def _rms_window_text(report: Mapping[str, Any], data: RunData) -> str:
    start, end = rms_window(data.t, report['reference_step_time_s'])
    after = report['reference_step_time_s'] > data.t[0]
    what = 'second half of the time after the goal moved' if after else 'second half of the run'
    return f'RMS error over t in [{start:.4g}, {end:.4g}] s, the {what}'


def _result_rows(report: Mapping[str, Any], data: RunData) -> list[str]:
    s, after, paper = report['settling_time_s'], report['settling_time_after_step_s'], _paper(report)
    omega = report['max_abs_joint_velocity']
    step = report['reference_step_time_s']
    since = f', sim time, after the reference step at {step:g} s' if step > data.t[0] else ''
    rows = [
        f"| settling time to {report['settling_tolerance_m']:g} m (x, y, z{since}) | "
        + ', '.join(fmt_settling(s[a], start=data.t[0] if len(data.t) else None) for a in 'xyz')
        + f" | {paper['settling']} |",
    ]
    if report['scenario'] == 'disturbance':
        rows.append(f"| re-convergence after the goal moved at {report['reference_step_time_s']:g} s (x, y, z) | "
                    + ', '.join(fmt_settling(after[a]) for a in 'xyz') + f" | {paper['after']} |")
    rows += [
        '| final abs error (x, y, z) | ' + ', '.join(_fmt(report['final_abs_error_m'][a], ' m') for a in 'xyz')
        + f" | {paper['final']} |",
        f'| {_rms_window_text(report, data)} (x, y, z) | '
        + ', '.join(_fmt(report['rms_error_m'][a], ' m') for a in 'xyz') + f" | {paper['rms']} |",
        f'| max abs joint velocity | {_fmt(peak_joint_velocity(report))} | {paper["omega"]} |',
    ]
    if 'revolute' in paper:
        revolute = [name for name, kind in zip(data.joint_names, data.config.controller.init_joint_types)
                    if kind == 'revolute' and omega.get(name) is not None]
        if revolute:
            rows.append(f"| max abs revolute velocity ({', '.join(revolute)}) | "
                        f"{_fmt(max(omega[n] for n in revolute), ' rad/s')} | {paper['revolute']} |")
    rows += [
        f"| share of steps with a saturated joint | {_fmt(report['saturated_fraction'])} | - |",
        f"| ‖epsilon‖_F final / max | {_fmt(report['estimation_error_final'])} / "
        f"{_fmt(report['estimation_error_max'])} | {PAPER_ESTIMATION['epsilon']} |",
        f"| max ‖I - P_k‖_2 | {_fmt(report['p_deviation_max'])} | {PAPER_ESTIMATION['p_dev']} |",
        *_model_rows(report),
        f"| wall time, real-time factor | {_fmt(report['wall_time_s'], ' s')}, "
        f"{_fmt(report['real_time_factor'])} | - |",
    ]
    return rows


def _model_rows(report: Mapping[str, Any]) -> list[str]:
    """How good J_hat became (issue 11): min ||epsilon||, when it fell below 0.16, the columns, the
    prediction residual, and what the excitation (if any) cost the task."""
    below = report.get('estimation_error_first_below_0_16_s')
    cols = report.get('estimation_error_columns_final')
    window = report.get('excitation_window_s')
    rows = [
        f"| ‖epsilon‖_F min; first below 0.16 at | {_fmt(report.get('estimation_error_min'))}; "
        f"{'never' if below is None else fmt_seconds(below)} | {PAPER_ESTIMATION['epsilon']} |",
        '| ‖J*[:, j] - J_hat[:, j]‖ at the end, per joint | '
        + (', '.join(f'{n} {v:.3g}' for n, v in cols.items()) if cols else 'n/a') + ' | - |',
        f"| prediction residual RMS ‖nu - J_hat(k-1) omega‖ | {_fmt(report.get('prediction_residual_rms_m_s'), ' m/s')}"
        ' | - |',
    ]
    rows += markdown_rows(report)
    if window is not None:
        rms = report['rms_error_while_exciting_m']
        rows.append(f'| excitation active over t in [{window[0]:.4g}, {window[1]:.4g}] s: RMS error (x, y, z) | '
                    + ', '.join(_fmt(rms[a], ' m') for a in 'xyz') + ' | - (not in the paper) |')
    cost = report.get('excitation_deviation')
    if cost:
        rows.append('| deviation from the unexcited twin while exciting: RMS; peak (x, y, z) | '
                    + ', '.join(_fmt(cost['rms_m'][a], ' m') for a in 'xyz') + '; '
                    + ', '.join(_fmt(cost['peak_m'][a], ' m') for a in 'xyz') + ' | - (not in the paper) |')
    return rows


def markdown(report: dict[str, Any], data: RunData, figures: Mapping[str, FigureStatus],
             picture: FigureStatus | None = None, picture_file: str = '') -> str:
    """The human-readable report (with the rendered ``picture``, a file beside report.md, if given)."""
    c = data.config.controller
    n = scenario_figure_number(report['scenario'])
    lines = [
        f"# pjm run: {report['scenario']} ({report['engine']} engine, J_hat(0) {init_text(c, report['init'])})",
        '',
        '## Parameters',
        '',
        '| parameter | value |', '|---|---|',
        f"| Ts | {fmt_seconds(report['sample_time_s'])} |",
        f'| eta | {list(c.eta)} |', f'| mu | {c.mu} |', f'| xi | {c.xi} |',
        f'| C1, C2 | {c.c1}, {c.c2} |',
        f'| beta_x, beta_y, beta_z (NL..PL) | {list(c.beta_x)}, {list(c.beta_y)}, {list(c.beta_z)} |',
        f'| omega_sat, omega_0 | {c.omega_sat}, {c.omega_0} |',
        f'| excitation | {_excitation_text(c)} |',
        f'| estimator | {estimator_text(c)} |',
        f"| J_hat(0) | {init_text(c, c.init_method)} |",
        f"| duration | {_fmt(report['duration_s'], ' s')} |",
        '',
        '## J_hat(0) against Corollary 1',
        '',
        *_init_lines(data),
        '',
        f'## Results beside the paper (Fig. {n})',
        '',
        '| quantity | this run | paper |', '|---|---|---|',
        *_result_rows(report, data),
        '',
        'Exact equality is not expected: the paper gives neither the sample time, nor the goals, the',
        'circle or the membership breakpoints, and its plant is not this PyBullet model. The choices',
        'made here are documented in doc/choices.md ("Choices the paper leaves open").',
        '',
        *pose_figures.markdown_lines(report),
        '## Figures',
        '',
    ]
    if picture is not None:
        lines[-2:-2] = (['## The robot', '', f'![{picture.caption}]({picture_file})', ''] if picture.written
                        else ['## The robot', '', f'- {picture.caption}: not drawn ({picture.note})', ''])
    for name, fig in figures.items():
        if fig.written:
            lines.append(f'- [{fig.caption}](figures/{name})' + (f' ({fig.note})' if fig.note else ''))
        else:
            lines.append(f'- {fig.caption}: not drawn ({fig.note})')
    if report['notes']:
        lines += ['', '## Notes', ''] + [f'- {n}' for n in report['notes']]
    if report.get('recovered'):
        lines += ['', f"**The run was killed or crashed; its bag was recovered up to "
                      f"{_fmt(report['recovered_until_s'], ' s')} of sim time and the report covers that.**"]
    elif report.get('interrupted'):
        lines += ['', '**The run was interrupted; the report covers what was run.**']
    return '\n'.join(lines) + '\n'


def _excitation_text(c: ControllerParams) -> str:
    if c.excitation == 'none':
        return 'none'
    return (f'{c.excitation}: amplitude {list(c.excitation_amplitude)}, band {list(c.excitation_band)} Hz, '
            f'{c.excitation_components} sines per joint, seed {c.excitation_seed}, task share '
            f'{c.excitation_task_share}, fades out over {c.excitation_fade} s until {c.excitation_duration} s'
            + (f', or once the residual ratio < {c.excitation_stop_residual}' if c.excitation_stop_residual else ''))


def _init_lines(data: RunData) -> list[str]:
    try:
        report = make_controller(data.config.controller).init_report
    except ControlError as exc:
        return [f'- not rebuilt: {exc}']
    return [f'- {line}' for line in report.summary().splitlines()]


def picture_name(report: Mapping[str, Any]) -> str:
    """File name of the rendered picture, beside report.md: ``robot_<scenario>_<init>.png``."""
    return f"robot_{report['scenario']}_{report['init']}.png"


def write_picture(bag: Path, data: RunData, out: Path) -> FigureStatus:
    """Render the robot at the first and last state from the bag's /robot_description and /joint_states."""
    from pjm_sim.render import RenderError, render_run

    try:
        description = read_robot_description(bag)
    except RecordingError as exc:
        return FigureStatus(PICTURE_CAPTION, False, str(exc))
    if description is None:
        return FigureStatus(PICTURE_CAPTION, False, 'the bag has no /robot_description')
    if len(data.t) == 0:
        return FigureStatus(PICTURE_CAPTION, False, 'the bag has no state')
    try:
        render_run(description, frame_id=data.config.sim.frame_id, joint_names=data.joint_names,
                   q_start=data.q[0], q_end=data.q[-1], goal_start=data.reference[0], goal_end=data.reference[-1],
                   out=out, path=data.ee, times=(float(data.t[0]), float(data.t[-1])))
    except (RenderError, ValueError) as exc:
        return FigureStatus(PICTURE_CAPTION, False, str(exc))
    return FigureStatus(PICTURE_CAPTION, True)


def write_report(bag: Path, out_dir: Path, *, tolerance: float = 0.01,
                 orientation_tolerance: float = ORIENTATION_TOLERANCE_RAD) -> dict[str, Any]:
    """Compute and write report.json, report.md, the rendered picture and figures/ for ``bag`` into ``out_dir``
    (``orientation_tolerance``, rad: the orientation settling band of a task-pose run)."""
    data, report = analyse(bag, tolerance=tolerance, orientation_tolerance=orientation_tolerance)
    figures = write_figures(data, report, out_dir / 'figures')
    figures.update(pose_figures.write_pose_figures(data, report, out_dir / 'figures'))
    name = picture_name(report)
    picture = write_picture(bag, data, out_dir / name)
    (out_dir / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    (out_dir / 'report.md').write_text(markdown(report, data, figures, picture, name))
    return report
