"""Panels that make a run's time series readable at a glance: zoom windows chosen from the data.

A 30 s run whose joints move for 2 s, or whose steady-state error is a thousandth of its initial
error, shows neither on one full-run axis. :func:`action_windows` finds where a signal is large
(the joint velocities' bursts), :func:`scale_for` picks mm, µm or nm for a small error, and
:func:`velocity_figure` and :func:`steady_panel` draw the full run and the zoom.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import NDArray

__all__ = ['ACTIVE_SHARE', 'TraceStyle', 'action_windows', 'busy_window', 'scale_for', 'steady_panel', 'trace_styles',
           'velocity_figure']

FloatArray = NDArray[np.float64]

ACTIVE_SHARE = 0.05
"""A step belongs to a burst where max_j abs(omega_j) exceeds this share of the run's peak."""
_MAX_COVER = 0.5  # bursts covering more of the run than this: the full run is the zoom
_MAX_WINDOWS = 3
_STYLES = (('-', 'o'), ('--', 's'), ('-.', '^'), (':', 'v'), ('-', 'D'), ('--', 'X'), ('-.', 'P'), (':', '*'))


@dataclass(frozen=True)
class TraceStyle:
    """How one of several overlapping traces stays visible: line style, hollow marker, width, drawing order."""

    linestyle: str
    marker: str
    linewidth: float
    zorder: float
    markevery: tuple[float, float]


def trace_styles(n: int) -> list[TraceStyle]:
    """``n`` distinguishable styles: earlier traces wider and below, markers staggered along the line."""
    return [TraceStyle(linestyle=_STYLES[i % len(_STYLES)][0], marker=_STYLES[i % len(_STYLES)][1],
                       linewidth=max(1.0, 3.0 - 0.35 * i), zorder=2.0 + 0.1 * i,
                       markevery=(0.01 + 0.08 * i / max(n, 1), 0.08)) for i in range(n)]


def action_windows(t: FloatArray, values: FloatArray, *, share: float = ACTIVE_SHARE) -> list[tuple[float, float]]:
    """The intervals where ``values`` (K, m) act: max_j abs(values_j) above ``share`` of its peak.

    Bursts closer than 5 % of the run are merged and each is padded by a quarter of its length
    (at least 2 % of the run). Returns [] when there is nothing to zoom on: no motion, more
    than three bursts, or bursts covering more than half of the run.
    """
    if t.size < 2 or values.size == 0:
        return []
    magnitude = np.nanmax(np.abs(values), axis=1) if values.ndim > 1 else np.abs(values)
    peak = float(np.nanmax(magnitude)) if np.any(np.isfinite(magnitude)) else 0.0
    if not peak > 0.0:
        return []
    idx = np.flatnonzero(magnitude > share * peak)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    span = float(t[-1] - t[0])
    windows: list[tuple[float, float]] = []
    for a, b in zip(idx[np.r_[0, breaks + 1]], idx[np.r_[breaks, idx.size - 1]]):
        lo, hi = float(t[a]), float(t[b])
        pad = max(0.25 * (hi - lo), 0.02 * span)
        lo, hi = max(float(t[0]), lo - pad), min(float(t[-1]), hi + pad)
        if windows and lo <= windows[-1][1] + 0.05 * span:
            windows[-1] = (windows[-1][0], hi)
        else:
            windows.append((lo, hi))
    if len(windows) > _MAX_WINDOWS or sum(hi - lo for lo, hi in windows) > _MAX_COVER * span:
        return []
    return windows


def busy_window(t: FloatArray, values: FloatArray, *, crossings: int = 20,
                share: float = 0.05) -> tuple[float, float] | None:
    """For traces that oscillate over the whole run (more than ``crossings`` sign changes per trace
    on average, e.g. an excitation), a window of ``share`` of the run centred on the peak
    max_j abs(values_j), where single traces can be told apart; None for calmer traces."""
    if t.size < 2 or values.ndim != 2 or values.size == 0 or not np.all(np.isfinite(values)):
        return None
    changes = np.count_nonzero(np.diff(np.signbit(values), axis=0), axis=0)
    if float(np.mean(changes)) <= crossings:
        return None
    span = float(t[-1] - t[0])
    centre = float(t[int(np.argmax(np.abs(values).max(axis=1)))])
    lo = min(max(float(t[0]), centre - 0.5 * share * span), float(t[-1]) - share * span)
    return lo, lo + share * span


def scale_for(magnitude: float) -> tuple[float, str]:
    """(factor, unit) that shows a length of ``magnitude`` m with a few digits: mm, µm or nm."""
    if magnitude >= 1e-4:
        return 1e3, 'mm'
    if magnitude >= 1e-7:
        return 1e6, 'µm'
    return 1e9, 'nm'


def _saturated_time(t: FloatArray, trace: FloatArray, limit: float | None) -> float:
    if limit is None or t.size < 2:
        return 0.0
    return float(np.count_nonzero(np.abs(trace) >= limit * (1 - 1e-9)) * np.median(np.diff(t)))


def velocity_figure(t: FloatArray, omega: FloatArray, labels: Sequence[str], *, title: str, unit: str,
                    limit: float | None) -> plt.Figure:
    """Joint velocities over the whole run and, below, one zoom panel per burst (:func:`action_windows`),
    or one on the peak for traces busy all run (:func:`busy_window`).

    Args:
        t: Step times, s.
        omega: (K, m) the velocities to draw.
        labels: One legend label per column.
        title: Figure title.
        unit: Velocity unit for the y label.
        limit: The saturation omega_sat (drawn, and each trace's time at it in its label), or None.
    """
    windows = action_windows(t, omega)
    busy = None if windows else busy_window(t, omega)
    windows = windows or ([busy] if busy else [])
    fig = plt.figure(figsize=(9, 6.8) if windows else (9, 4.2))
    grid = fig.add_gridspec(2 if windows else 1, max(len(windows), 1), height_ratios=[1, 1.25] if windows else [1])
    full = fig.add_subplot(grid[0, :])
    zooms = [fig.add_subplot(grid[1, i]) for i in range(len(windows))]
    styles = trace_styles(omega.shape[1])
    saturated = limit is not None and bool(np.any(np.abs(omega) >= limit * (1 - 1e-9)))
    spans = [(float(t[0]), float(t[-1])), *windows]
    for ax, (lo, hi) in zip([full, *zooms], spans):
        marked = ax is not full or not zooms  # markers where the traces are told apart, not on a flat tail
        inside = (t >= lo) & (t <= hi)
        reached = saturated and limit is not None and bool(np.any(np.abs(omega[inside]) >= limit * (1 - 1e-9)))
        for j, (label, style) in enumerate(zip(labels, styles)):
            at_limit = _saturated_time(t, omega[:, j], limit) if saturated else 0.0
            text = label + (f', at +-{limit:g} for {at_limit:.2g} s' if at_limit > 0 else '')
            ax.plot(t, omega[:, j], label=text, linestyle=style.linestyle, linewidth=style.linewidth,
                    marker=style.marker if marked else None, markevery=style.markevery, markersize=5, fillstyle='none',
                    zorder=style.zorder)
        if reached and limit is not None:  # a zoom where nothing saturates keeps its own scale
            for sign in (1, -1):
                ax.axhline(sign * limit, color='k', linestyle=(0, (1, 3)), linewidth=0.8,
                           label=f'omega_sat = +-{limit:g} {unit}' if sign > 0 else None)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel('time [s]')
        ax.set_ylabel(f'joint velocity [{unit}]')
    for k, (ax, (lo, hi)) in enumerate(zip(zooms, windows)):
        ax.set_xlim(lo, hi)
        number = f' {k + 1}' if len(windows) > 1 else ''
        what = ' on the peak |omega| (the traces move all run)' if busy else ''
        ax.set_title(f'zoom{number}{what}: t in [{lo:.3g}, {hi:.3g}] s', fontsize=9)
        full.axvspan(lo, hi, color='tab:gray', alpha=0.12, label='zoomed below' if k == 0 else None)
    full.set_title(title)
    full.legend(loc='upper right', fontsize=7, ncols=2 if omega.shape[1] > 3 else 1)
    return fig


def steady_panel(ax: Axes, t: FloatArray, error: FloatArray, window: tuple[float, float], *,
                 axis_name: str, heading: str = '') -> None:
    """One axis of the error over the steady-state ``window``, in a unit that fits its size, with its
    RMS and max in the panel's title (under ``heading``, if given)."""
    inside = (t >= window[0]) & (t <= window[1])
    part = error[inside]
    peak = float(np.max(np.abs(part))) if part.size else 0.0
    factor, unit = scale_for(peak)
    rms = float(np.sqrt(np.mean(part ** 2))) if part.size else float('nan')
    ax.plot(t[inside], part * factor, color='tab:blue')
    ax.axhline(0.0, color='k', linewidth=0.6)
    for sign in (1, -1):
        ax.axhline(sign * rms * factor, color='tab:purple', linestyle='--', linewidth=0.9)
    half = max(peak, 1e-12) * factor * 1.15
    ax.set_ylim(-half, half)
    ax.set_xlim(*window)
    ax.set_ylabel(f'e {axis_name} [{unit}]')
    ax.grid(True, alpha=0.3)
    summary = f'e {axis_name}: RMS {rms * factor:.3g} {unit} (dashed +-RMS), max |e| {peak * factor:.3g} {unit}'
    ax.set_title(f'{heading}\n{summary}' if heading else summary, fontsize=8)
