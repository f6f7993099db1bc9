"""Sweeps, the initialization study and automatic tuning on a Dask cluster (ROS-free).

``spec`` parses and validates a sweep spec and expands it into runs (``keys``: what a swept key
sets; ``sampling``: the seeded sample points); ``runner`` checks every run and turns one into a
results row (core engine, then the analysis of ``pjm report``); ``executor`` runs them on Dask;
``results`` writes them incrementally and resumably; ``driver`` ties these together; ``summary``
writes ``summary.md`` and figures; ``study`` is ``pjm init-study`` and ``tune`` is ``pjm tune``.
Which fault gives which outcome: doc/sweep_faults.md.
Needs the ``sweep`` extra (dask[distributed], optuna, pandas, pyarrow). See README, "Sweeps".
"""

from __future__ import annotations

from pjm_sim.sweep.spec import RunTask, SpecError, SweepSpec, expand, load_spec, parse_spec

__all__ = ['RunTask', 'SpecError', 'SweepSpec', 'expand', 'load_spec', 'parse_spec']
