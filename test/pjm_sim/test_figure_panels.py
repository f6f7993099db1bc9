"""Zoom panels chosen from the data: where the joints act, and traces that stay apart where they overlap."""

from __future__ import annotations

import re

import matplotlib.pyplot as plt
import numpy as np
import pytest

from pjm_sim.figure_panels import action_windows, busy_window, scale_for, trace_styles, velocity_figure

T = np.arange(0.0, 30.0 + 1e-9, 0.01)


def _burst(start: float, length: float, peak: float = 0.6) -> np.ndarray:
    """A saturated plateau then an exponential decay, from ``start`` for about ``length`` s."""
    x = np.clip(T - start, 0.0, None)
    shape = np.where(x < 0.3 * length, peak, peak * np.exp(-(x - 0.3 * length) / (0.1 * length)))
    return np.where(T >= start, shape, 0.0)


def test_a_short_burst_is_zoomed_onto_where_it_acts():
    omega = np.stack([_burst(0.0, 2.0), -_burst(0.0, 2.0), 0.5 * _burst(0.0, 2.0)], axis=1)
    windows = action_windows(T, omega)
    assert len(windows) == 1
    lo, hi = windows[0]
    assert lo == 0.0 and 1.0 < hi < 3.0  # the 2 s of action, not the 30 s run


def test_two_bursts_get_two_windows_and_a_whole_run_motion_none():
    omega = (_burst(0.0, 2.0) + 0.5 * _burst(15.0, 1.5))[:, None]
    windows = action_windows(T, omega)
    assert len(windows) == 2 and windows[0][1] < 15.0 < windows[1][0] + 0.7 and windows[1][1] < 18.0
    assert action_windows(T, np.sin(2 * np.pi * T / 20.0)[:, None]) == []  # a circle's motion: all of it
    assert action_windows(T, np.zeros((T.size, 2))) == []  # nothing moves


def test_busy_traces_are_zoomed_on_their_peak_and_calm_ones_not():
    rng = np.random.default_rng(0)
    busy = np.sin(2 * np.pi * 3.0 * T[:, None] + rng.uniform(0, 6, 4)) * 0.3
    busy[1200, 2] = 0.5  # the peak at 12 s
    lo, hi = busy_window(T, busy) or (0.0, 0.0)
    assert lo < 12.0 < hi and hi - lo == pytest.approx(0.05 * 30.0)
    assert busy_window(T, np.sin(2 * np.pi * T / 20.0)[:, None]) is None


def test_velocity_figure_has_a_zoom_panel_and_tells_saturated_traces_apart():
    omega = np.stack([_burst(0.0, 2.0), _burst(0.0, 2.0), -_burst(0.0, 2.0)], axis=1)
    fig = velocity_figure(T, omega, ['omega_1 (a)', 'omega_2 (b)', 'omega_3 (c)'], title='t', unit='rad/s',
                          limit=0.6)
    full, zoom = fig.axes
    assert zoom.get_xlim()[1] < 3.0 and full.get_xlim()[1] >= 30.0
    traces = [line for line in zoom.get_lines() if line.get_label().startswith(('omega_1', 'omega_2', 'omega_3'))]
    assert len(traces) == 3
    styles = {(line.get_linestyle(), line.get_marker()) for line in traces}
    assert len(styles) == 3  # two traces on the same +0.6 plateau still look different
    assert traces[0].get_linewidth() > traces[1].get_linewidth()  # the one below is wider
    assert all(re.search(r', at \+-0.6 for 0.6\d? s$', line.get_label()) for line in traces), traces
    assert any('omega_sat = +-0.6 rad/s' == text.get_text() for text in full.get_legend().get_texts())
    plt.close(fig)


def test_a_calm_motion_keeps_one_panel_without_saturation_lines():
    omega = 0.1 * np.stack([np.sin(2 * np.pi * T / 20.0), np.cos(2 * np.pi * T / 20.0)], axis=1)
    fig = velocity_figure(T, omega, ['x', 'y'], title='t', unit='m/s', limit=0.6)
    assert len(fig.axes) == 1
    assert not any('omega_sat' in line.get_label() for line in fig.axes[0].get_lines())
    plt.close(fig)


def test_styles_and_units():
    styles = trace_styles(8)
    assert len({(s.linestyle, s.marker) for s in styles}) == 8
    assert [s.zorder for s in styles] == sorted(s.zorder for s in styles)
    assert scale_for(7.4e-4) == (1e3, 'mm') and scale_for(2e-5) == (1e6, 'µm') and scale_for(8e-8)[1] == 'nm'
