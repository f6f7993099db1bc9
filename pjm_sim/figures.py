"""Figures of a run, analogues of the paper's Figs. 1, 3, 5-7, A1 and A2 (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np

from pjm_sim.analysis import RunData, estimation_series

__all__ = ['FIGURES', 'write_figures']

AXES = ('x', 'y', 'z')
FIGURES = {
    'fig1_estimation.png': 'Fig. 1: ||I - P_k|| and ||epsilon|| against time',
    'fig3_memberships.png': 'Fig. 3: membership functions per axis',
    'fig5a_position.png': 'Figs. 5-7 (a): end-effector position and reference per axis',
    'fig5b_errors.png': 'Figs. 5-7 (b): control errors',
    'fig5c_prismatic.png': 'Figs. 5-7 (c): prismatic velocities omega_1, omega_2',
    'fig5d_revolute.png': 'Figs. 5-7 (d): revolute velocities omega_3..omega_n',
    'path_xy.png': 'End-effector path in the x-y plane',
    'path_3d.png': 'End-effector path in 3-D (Fig. 7e)',
    'figA1_gains.png': 'Fig. A1: adaptive gains K_s',
    'figA2_fren_input.png': 'Fig. A2: FREN input s(k)',
}


def _save(fig: plt.Figure, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _per_axis(t: np.ndarray, series: np.ndarray, labels: str, title: str, ylabel: str, path: Path,
              ref: np.ndarray | None = None, ref_label: str = 'reference') -> None:
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, ax in enumerate(axs):
        ax.plot(t, series[:, i], label=f'{labels} {AXES[i]}')
        if ref is not None:
            ax.plot(t, ref[:, i], '--', label=f'{ref_label} {AXES[i]}')
        ax.set_ylabel(f'{AXES[i]} [{ylabel}]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    axs[-1].set_xlabel('time [s]')
    axs[0].set_title(title)
    _save(fig, path)


def _velocities(t: np.ndarray, omega: np.ndarray, names: Sequence[str], idx: Sequence[int], title: str,
                unit: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 4))
    for j in idx:
        ax.plot(t, omega[:, j], label=f'omega_{j + 1} ({names[j]})')
    ax.set_xlabel('time [s]')
    ax.set_ylabel(f'joint velocity [{unit}]')
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    _save(fig, path)


def write_figures(data: RunData, out_dir: Path) -> dict[str, str]:
    """Write every figure that the data allows into ``out_dir``.

    Returns:
        Figure file name -> '' when written, or the reason it is missing.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    status: dict[str, str] = {}
    t = data.t
    est = estimation_series(data)
    if est is None:
        status['fig1_estimation.png'] = 'needs /pjm/jacobian and /pjm/true_jacobian in the bag'
    else:
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(t, est[1], label='||I - P_k||_2')
        ax.plot(t, est[0], label='||epsilon(k)||_F = ||J* - J_hat||_F')
        ax.set_xlabel('time [s]')
        ax.set_ylabel('norm [-] / [m/rad]')
        ax.set_title('Estimation quality (Fig. 1)')
        ax.grid(True, alpha=0.3)
        ax.legend()
        _save(fig, out_dir / 'fig1_estimation.png')
        status['fig1_estimation.png'] = ''
    _memberships(data, out_dir / 'fig3_memberships.png')
    status['fig3_memberships.png'] = '' if data.has_params else 'drawn with default parameters'
    _per_axis(t, data.ee, 'chi', 'End-effector position', 'm', out_dir / 'fig5a_position.png',
              ref=data.reference, ref_label='chi_d')
    _per_axis(t, data.error, 'e', 'Control error e = chi - chi_d', 'm', out_dir / 'fig5b_errors.png')
    n = data.omega.shape[1]
    prismatic = [j for j, kind in enumerate(data.config.controller.init_joint_types[:n]) if kind == 'prismatic']
    revolute = [j for j in range(n) if j not in prismatic]
    if prismatic:
        _velocities(t, data.omega, data.joint_names, prismatic, 'Prismatic joint velocities', 'm/s',
                    out_dir / 'fig5c_prismatic.png')
        status['fig5c_prismatic.png'] = ''
    else:
        status['fig5c_prismatic.png'] = 'the robot has no prismatic joints'
    _velocities(t, data.omega, data.joint_names, revolute, 'Revolute joint velocities', 'rad/s',
                out_dir / 'fig5d_revolute.png')
    status.update({'fig5a_position.png': '', 'fig5b_errors.png': '', 'fig5d_revolute.png': ''})
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(data.ee[:, 0], data.ee[:, 1], label='end effector')
    ax.plot(data.reference[:, 0], data.reference[:, 1], '--', label='reference')
    ax.plot(data.ee[0, 0], data.ee[0, 1], 'o', label='start')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title('End-effector path, x-y plane')
    ax.axis('equal')
    ax.grid(True, alpha=0.3)
    ax.legend()
    _save(fig, out_dir / 'path_xy.png')
    fig = plt.figure(figsize=(7, 6))
    ax3 = fig.add_subplot(projection='3d')
    ax3.plot(data.ee[:, 0], data.ee[:, 1], data.ee[:, 2], label='end effector')
    ax3.plot(data.reference[:, 0], data.reference[:, 1], data.reference[:, 2], '--', label='reference')
    ax3.set_xlabel('x [m]')
    ax3.set_ylabel('y [m]')
    ax3.set_zlabel('z [m]')
    ax3.set_title('End-effector path, 3-D')
    ax3.legend()
    _save(fig, out_dir / 'path_3d.png')
    status.update({'path_xy.png': '', 'path_3d.png': ''})
    for name, values, title, unit in (('figA1_gains.png', data.gains, 'Adaptive gains K_s (Fig. A1)', '1/s'),
                                      ('figA2_fren_input.png', data.fren_input, 'FREN input s(k) (Fig. A2)', 'm')):
        if np.all(np.isnan(values)):
            status[name] = 'the bag has no ' + ('/pjm/gains' if 'gains' in name else '/pjm/fren_input')
            continue
        _per_axis(t, values, 'K_s' if 'gains' in name else 's', title, unit, out_dir / name)
        status[name] = ''
    return status


def _memberships(data: RunData, path: Path) -> None:
    frens = data.config.controller.frens()
    fig, axs = plt.subplots(3, 1, figsize=(8, 7))
    for i, (ax, fren) in enumerate(zip(axs, frens)):
        span = 1.5 * fren.mf.large
        s = np.linspace(-span, span, 601)
        phi = np.array([fren.mf.memberships(float(v)) for v in s])
        for j, label in enumerate(('NL', 'NS', 'ZE', 'PS', 'PL')):
            ax.plot(s, phi[:, j], label=f'{label} (beta={fren.beta[j]:g})')
        ax.set_ylabel(f'mu(s_{AXES[i]}) [-]')
        ax.set_xlabel(f's_{AXES[i]} [m]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='center right', fontsize=7)
    axs[0].set_title(f'Membership functions ({data.config.controller.fren_shape})')
    _save(fig, path)
