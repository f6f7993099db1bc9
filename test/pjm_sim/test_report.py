"""report.md and the figures: each scenario beside its own paper figure, plots that show what they claim."""

from __future__ import annotations

import copy
import dataclasses
import json

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.patches import Rectangle

from pjm_sim.analysis import analyse, rms_window
from pjm_sim.cli import _summary
from pjm_sim.engines import metadata_for
from pjm_sim.engines.core import run_core
from pjm_sim.figures import (
    FigureStatus,
    errors_figure,
    estimation_figure,
    figure_names,
    path_3d_figure,
    path_xy_figure,
    relative_error,
    write_figures,
)
from pjm_sim.report import markdown
from pjm_sim.run_config import RunConfig

STEP_S = 0.3
"""The disturbance runs here move the goal at 0.3 s of a 0.6 s run."""


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """Short core runs of the three scenarios: scenario -> (data, report)."""
    root = tmp_path_factory.mktemp('runs')
    out = {}
    for scenario, changes in (('regulation', {'duration': 0.5}), ('circle', {'duration': 0.5}),
                              ('disturbance', {'duration': 2 * STEP_S, 'disturbance_time': STEP_S})):
        base = RunConfig.from_sections({}, scenario=scenario)
        config = RunConfig(base.sim, base.controller, base.scenario.replace(**changes), base.recorder)
        run_core(config, root / scenario, metadata=metadata_for(config, engine='core', init='paper'))
        out[scenario] = analyse(root / scenario)
    return out


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _markdown(data, report, tmp_path) -> str:
    """report.md with every figure listed as written (figures are drawn only where a test needs them)."""
    names = figure_names(report['scenario'], report['init'])
    return markdown(report, data, {name: FigureStatus(kind, True) for kind, name in names.items()})


@pytest.mark.parametrize('scenario, own, words', [
    ('regulation', 'Fig. 5', ['z first at about 6 s, x at 10 s, y at 13 s (Fig. 5b)']),
    ('disturbance', 'Fig. 6', ['converge again by 20 s (Fig. 6b)', 'during the disturbance (Fig. 6c-d)']),
    ('circle', 'Fig. 7', ['revolute velocities remain close to zero', '(Fig. 7d)', 'follow the circle']),
])
def test_each_scenario_is_set_beside_its_own_paper_figure(runs, tmp_path, scenario, own, words):
    data, report = runs[scenario]
    text = _markdown(data, report, tmp_path)
    assert f'## Results beside the paper ({own})' in text
    for word in words:
        assert word in text
    others = {'Fig. 5', 'Fig. 6', 'Fig. 7'} - {own} - ({'Fig. 7'} if scenario != 'circle' else set())
    results = text.split('## Results')[1].split('## Figures')[0]
    assert not any(other in results for other in others), results


def test_circle_reports_its_revolute_velocities(runs, tmp_path):
    data, report = runs['circle']
    text = _markdown(data, report, tmp_path)
    revolute = max(v for k, v in report['max_abs_joint_velocity'].items() if k not in ('base_x', 'base_y'))
    assert '| max abs revolute velocity (base_yaw, arm_joint_1' in text and f'{revolute:.4g} rad/s' in text


@pytest.mark.parametrize('scenario, number', [('regulation', '5'), ('disturbance', '6'), ('circle', '7')])
def test_figure_files_and_titles_name_scenario_and_init(runs, tmp_path, scenario, number):
    data, report = runs[scenario]
    names = figure_names(scenario, 'paper')
    assert names['errors'] == f'fig{number}b_errors_{scenario}_paper.png'
    if scenario == 'circle':  # drawing all ten takes seconds: once
        status = write_figures(data, report, tmp_path)
        assert all(s.written for s in status.values()) and set(status) == set(names.values())
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names.values())
        assert names['path_3d'] == 'fig7e_path_3d_circle_paper.png'
    fig = errors_figure(data, report)
    title = fig.axes[0].get_title()
    plt.close(fig)
    assert f'Fig. {number}b' in title and scenario in title and 'paper' in title
    other = dict(report, init='zero')
    assert 'J_hat(0) zero' in path_xy_figure(data, other).axes[0].get_title()
    plt.close('all')


def test_error_plot_shows_tolerance_band_and_settling_instants(runs):
    data, report = runs['regulation']
    report = copy.deepcopy(report)
    report['settling_time_s'].update(x=None, z=0.25)
    fig = errors_figure(data, report)
    ax_x, _, ax_z = fig.axes[:3]  # the full run; fig.axes[3:] zoom on the steady state
    for ax in (ax_x, ax_z):
        band = [p for p in ax.patches if isinstance(p, Rectangle) and 'tolerance' in p.get_label()]
        assert len(band) == 1
        assert band[0].get_y() == pytest.approx(-0.01) and band[0].get_height() == pytest.approx(0.02)
    assert 'settled at 0.25 s' in _legend(ax_z)
    assert not any('settled at' in label for label in _legend(ax_x))
    assert 'never settled' in [t.get_text() for t in ax_x.texts]
    plt.close(fig)


def test_disturbance_error_plot_marks_the_goal_change(runs):
    data, report = runs['disturbance']
    fig = errors_figure(data, report)
    assert f'goal moved at {STEP_S:g} s' in _legend(fig.axes[0])
    plt.close(fig)


def test_paths_mark_start_and_goals_and_draw_no_ramp(runs):
    data, report = runs['regulation']
    fig = path_xy_figure(data, report)
    ax = fig.axes[0]
    end = f'end ({data.t[-1]:g} s)'
    assert _legend(ax) == ['end effector', 'start (0 s)', end, 'goal']
    labelled = {line.get_label(): line for line in ax.get_lines()}
    np.testing.assert_allclose(labelled['start (0 s)'].get_xydata()[0], data.ee[0, :2])
    np.testing.assert_allclose(labelled['goal'].get_xydata()[0], data.reference[-1, :2])
    goal, end_marker = labelled['goal'], labelled[end]
    # a path ending on its goal shows both: a hollow ring, drawn below a smaller end marker
    assert goal.get_fillstyle() == 'none' and goal.get_markersize() > 2 * end_marker.get_markersize()
    assert goal.get_zorder() < end_marker.get_zorder() and goal.get_zorder() < labelled['start (0 s)'].get_zorder()
    plt.close(fig)
    data, report = runs['disturbance']
    fig = path_xy_figure(data, report)
    labels = _legend(fig.axes[0])
    assert labels == ['end effector', 'start (0 s)', f'end ({data.t[-1]:g} s)', 'goal 1 (from 0 s)',
                      f'goal 2 (from {STEP_S:g} s)']
    for line in fig.axes[0].get_lines():
        if line.get_label().startswith('goal'):
            assert len(line.get_xydata()) == 1  # a marker, no line between the two goals
    plt.close(fig)
    data, report = runs['circle']
    fig = path_xy_figure(data, report)
    reference = [line for line in fig.axes[0].get_lines() if line.get_label() == 'reference']
    assert len(reference) == 1 and len(reference[0].get_xydata()) == len(data.t)
    plt.close(fig)


@pytest.mark.parametrize('scenario', ['regulation', 'circle'])
def test_3d_path_has_equal_aspect(runs, scenario):
    data, report = runs[scenario]
    fig = path_3d_figure(data, report)
    ax = fig.axes[0]
    spans = [np.ptp(lim) for lim in (ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d())]
    assert spans == pytest.approx([spans[0]] * 3)
    box = ax.get_box_aspect()
    assert box == pytest.approx([box[0]] * 3)
    plt.close(fig)


def test_sample_time_and_existing_figures_are_rendered_plainly(runs, tmp_path):
    data, report = runs['regulation']
    foreign = dataclasses.replace(data, has_params=False)
    report = dict(report, sample_time_s=0.009999999999999787)
    text = markdown(report, foreign, write_figures(foreign, report, tmp_path / 'figures'))
    assert '| Ts | 0.01 s |' in text
    assert 'MISSING' not in text
    assert (tmp_path / 'figures' / 'fig3_memberships_regulation_paper.png').is_file()
    assert '(figures/fig3_memberships_regulation_paper.png) (drawn with default parameters)' in text


def test_an_unsettled_axis_reads_the_same_everywhere(runs, tmp_path):
    data, report = runs['disturbance']
    report = copy.deepcopy(report)
    report['settling_time_s']['x'] = None
    report['settling_time_after_step_s']['x'] = None
    text = _markdown(data, report, tmp_path)
    rows = [line for line in text.splitlines() if 'settling time' in line or 're-convergence' in line]
    assert len(rows) == 2 and all('| never settled, ' in row for row in rows), rows
    assert '| x | never settled |' in _summary(report, tmp_path)
    assert json.loads(json.dumps(report))['settling_time_s']['x'] is None
    for bad in ('n/a', 'never s ', '| never |'):
        assert not any(bad in row for row in rows)


def test_summary_without_wall_time(runs, tmp_path):
    _, report = runs['regulation']
    text = _summary(dict(report, wall_time_s=None), tmp_path)
    assert 'never s wall' not in text and '(wall time not recorded)' in text.splitlines()[0]


def test_rms_window_is_the_second_half_after_the_goal_moved(runs, tmp_path):
    data, report = runs['disturbance']
    window = data.t >= 0.5 * (STEP_S + data.t[-1])
    expected = np.sqrt(np.mean(data.error[window] ** 2, axis=0))
    assert [report['rms_error_m'][a] for a in 'xyz'] == pytest.approx(expected.tolist(), rel=0, abs=0)
    end = data.t[-1]
    assert (f'RMS error over t in [{0.5 * (STEP_S + end):.4g}, {end:.4g}] s, the second half of the time '
            f'after the goal moved') in _markdown(data, report, tmp_path)
    data, report = runs['regulation']  # no step: the second half of the run, as before
    half = data.t >= 0.5 * (data.t[0] + data.t[-1])
    assert [report['rms_error_m'][a] for a in 'xyz'] == np.sqrt(np.mean(data.error[half] ** 2, axis=0)).tolist()


def test_error_plot_zooms_each_axis_onto_the_steady_state(runs):
    """The right column spans the report's RMS window and is scaled to the error there, not to the tolerance."""
    data, report = runs['circle']
    fig = errors_figure(data, report)
    assert len(fig.axes) == 6
    window = rms_window(data.t, report['reference_step_time_s'])
    inside = (data.t >= window[0]) & (data.t <= window[1])
    for i, ax in enumerate(fig.axes[3:]):
        assert ax.get_xlim() == pytest.approx(window)
        peak = float(np.max(np.abs(data.error[inside, i])))
        unit = ax.get_ylabel().split('[')[1].rstrip(']')
        factor = {'mm': 1e3, 'µm': 1e6, 'nm': 1e9}[unit]
        assert ax.get_ylim()[1] == pytest.approx(1.15 * peak * factor)
        assert 0.1 <= ax.get_ylim()[1] < 1150.0  # a few digits in the chosen unit
        rms = np.sqrt(np.mean(data.error[inside, i] ** 2)) * factor
        assert f'RMS {rms:.3g} {unit}' in ax.get_title()
    plt.close(fig)


def test_fig1_draws_the_relative_estimation_error(runs):
    data, report = runs['regulation']
    assert data.J_true is not None and data.J_hat is not None
    fig = estimation_figure(data, report)
    assert len(fig.axes) == 2
    rel_line = fig.axes[1].get_lines()[0]
    expected = np.linalg.norm(data.J_true - data.J_hat, axis=(1, 2)) / np.linalg.norm(data.J_true, axis=(1, 2))
    np.testing.assert_allclose(rel_line.get_ydata(), 100.0 * expected)
    assert f'final {100.0 * expected[-1]:.3g} %' in rel_line.get_label()
    plt.close(fig)
    assert np.isnan(relative_error(np.zeros((1, 3, 2)), np.array([1.0]))[0])  # J* = 0: no ratio
    with pytest.raises(ValueError, match='true_jacobian'):
        estimation_figure(dataclasses.replace(data, J_true=None), report)


def test_identify_has_figure_names_of_its_own_and_regulation_keeps_fig5():
    identify = figure_names('identify', 'paper')
    assert not any(name.startswith('fig5') for name in identify.values())
    assert identify['errors'] == 'errors_identify_paper.png' and identify['revolute'] == 'revolute_identify_paper.png'
    assert identify['estimation'] == 'fig1_estimation_identify_paper.png'  # Fig. 1 is every scenario's
    regulation = figure_names('regulation', 'paper')
    assert regulation['errors'] == 'fig5b_errors_regulation_paper.png'
    assert regulation['prismatic'] == 'fig5c_prismatic_regulation_paper.png'
    assert len(set(identify.values())) == len(identify)
