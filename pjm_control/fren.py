"""Fuzzy-rules-emulated network (FREN) that tunes the proportional gains, eqs. (26)-(29).

Vocabulary (Morales-Diaz et al., 2023):

* ``s_i`` -- FREN input of axis i, eq. (27): ``s_i(k+1) = C1 e_i(k+1) + C2 e_i(k)``.
* ``phi_ij = mu_ij(s_i)`` -- membership of s_i in linguistic set j, eq. (28).
* ``beta_ij`` -- constant output weight of set j on axis i, Table 1.
* ``K_si = sum_j beta_ij phi_ij`` -- the adaptive gain of axis i, eq. (29).

The five linguistic sets are stored in ascending order of s: NL, NS, ZE, PS, PL. Table 1 prints
its rows as PL, "NL", ZE, NS, NL; the second row can only be PS (each set appears once), so
Table 1 read in ascending order is beta_x = beta_y = (1, 0.75, 0.5, 0.75, 1) and
beta_z = (1, 2.5, 5, 7.5, 8.16).

Discrete-time realization of eq. (27): e(k+1) is not measurable at step k, so the controller
evaluates the same expression one sample late, ``s_i(k) = C1 e_i(k) + C2 e_i(k-1)``, with
``e(-1) = e(0)``. This is causal, uses only measured errors, and is exactly what Fig. A2 plots
as s(k); see :class:`pjm_control.controller.PJMController`.

Membership shapes (the paper shows them only as a figure): ``triangular`` is a Ruspini
partition -- shoulders for NL and PL, triangles for NS, ZE, PS, memberships summing to one -- so
K_si is the piecewise-linear interpolation of beta_i over the centres and always lies in
[min beta_i, max beta_i]. ``gaussian`` uses Gaussian bells (shoulders outside NL/PL), normalised
to sum to one for the same guarantee.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ['SHAPES', 'Fren', 'MembershipFunctions', 'centres_problem', 'fren_gains']

SHAPES = ('triangular', 'gaussian')


@dataclass(frozen=True)
class MembershipFunctions:
    """Five membership functions mu_ij of one axis, eq. (28).

    Attributes:
        small: Centre of PS (and minus the centre of NS), s units (m), > 0.
        large: Centre of PL (and minus the centre of NL), > small.
        shape: ``'triangular'`` or ``'gaussian'``.
    """

    small: float
    large: float
    shape: str = 'triangular'

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f'shape must be one of {SHAPES}, got {self.shape!r}')
        problem = centres_problem(self.small, self.large)
        if problem:
            raise ValueError(f'membership centres: {problem}')

    @property
    def centres(self) -> tuple[float, float, float, float, float]:
        """Centres of NL, NS, ZE, PS, PL."""
        return (-self.large, -self.small, 0.0, self.small, self.large)

    def memberships(self, s: float) -> tuple[float, float, float, float, float]:
        """phi_ij for j = NL..PL at input s, eq. (28); they sum to one."""
        if self.shape == 'triangular':
            return _triangular(s, self.small, self.large)
        return _gaussian(s, self.centres)


def centres_problem(small: float, large: float) -> str | None:
    """Why ``small`` and ``large`` cannot be the PS and PL centres (need 0 < small < large), or None."""
    if not 0.0 < small < large:
        return f'small = {small!r} must be above 0 and below large = {large!r} (need 0 < small < large)'
    return None


def _triangular(s: float, a: float, b: float) -> tuple[float, float, float, float, float]:
    if s <= -b:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    if s >= b:
        return (0.0, 0.0, 0.0, 0.0, 1.0)
    if s < -a:
        w = (s + b) / (b - a)
        return (1.0 - w, w, 0.0, 0.0, 0.0)
    if s < 0.0:
        w = (s + a) / a
        return (0.0, 1.0 - w, w, 0.0, 0.0)
    if s < a:
        w = s / a
        return (0.0, 0.0, 1.0 - w, w, 0.0)
    w = (s - a) / (b - a)
    return (0.0, 0.0, 0.0, 1.0 - w, w)


def _gaussian(s: float, c: tuple[float, ...]) -> tuple[float, float, float, float, float]:
    # Width: half the distance to the neighbouring centre, so neighbours cross near 0.6.
    raw = []
    for j, cj in enumerate(c):
        if (j == 0 and s <= cj) or (j == 4 and s >= cj):
            raw.append(1.0)
            continue
        neighbour = c[j + 1] if s > cj else c[j - 1]
        sigma = 0.5 * abs(neighbour - cj)
        raw.append(math.exp(-0.5 * ((s - cj) / sigma) ** 2))
    total = sum(raw)
    nl, ns, ze, ps, pl = (v / total for v in raw)
    return (nl, ns, ze, ps, pl)


@dataclass(frozen=True)
class Fren:
    """The FREN of one axis: memberships and output weights, eq. (29).

    Attributes:
        beta: Output weights beta_ij in ascending set order NL, NS, ZE, PS, PL (1/s).
        mf: The axis' membership functions.
    """

    beta: tuple[float, float, float, float, float]
    mf: MembershipFunctions

    def gain(self, s: float) -> float:
        """K_si = sum_j beta_ij phi_ij(s), eq. (29)."""
        phi = self.mf.memberships(s)
        b = self.beta
        return b[0] * phi[0] + b[1] * phi[1] + b[2] * phi[2] + b[3] * phi[3] + b[4] * phi[4]


def fren_gains(frens: tuple[Fren, ...], s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Diagonal of K_s for all axes, eq. (29) applied per axis."""
    return np.array([f.gain(float(si)) for f, si in zip(frens, s)])
