"""Swept keys: which parameter a key of a sweep spec sets, and the values it accepts.

A key is ``name`` (every node that declares it, like a ``/**`` section), ``pjm_node.name`` (that
node only), either with ``[i]`` for one entry of a list parameter, or ``init`` (the J_hat(0)
choice of ``pjm run --init``). :func:`targets_of` gives the parameters a key writes, so that a
spec setting one parameter in two places is refused (:mod:`pjm_sim.sweep.spec`).
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from typing import Any

from pjm_control.controller_params import ControllerParams
from pjm_control.errors import ParameterError
from pjm_control.param_spec import ParamSpec, specs_of
from pjm_sim.engines.common import INIT_CHOICES
from pjm_sim.run_config import RecorderParams, RunConfig, ScenarioParams, SimParams

__all__ = ['INIT_KEY', 'LABEL_KEY', 'SECTIONS', 'SpecError', 'Target', 'check_value', 'key_kind', 'overlaps',
           'resolve_key', 'targets_of']

SECTIONS: dict[str, tuple[str, type]] = {
    SimParams.node_name: ('sim', SimParams),
    ControllerParams.node_name: ('controller', ControllerParams),
    ScenarioParams.node_name: ('scenario', ScenarioParams),
    RecorderParams.node_name: ('recorder', RecorderParams),
}
"""Node section -> (RunConfig attribute, parameter set)."""
_SET_OF = {attr: cls for attr, cls in SECTIONS.values()}
INIT_KEY = 'init'
"""The J_hat(0) choice of ``pjm run --init`` (``true`` = the plant Jacobian at q0)."""
LABEL_KEY = 'label'
"""A case's name in the results (column ``case``)."""
_KEY = re.compile(r'^(?:(?P<node>pjm_[a-z]+)\.)?(?P<name>[a-z_][a-z0-9_]*)(?:\[(?P<index>\d+)\])?$')


class SpecError(ParameterError):
    """A sweep spec is malformed; the message names the offending key."""


@dataclass(frozen=True)
class Target:
    """Where a swept key lands: one parameter (or one entry of a list parameter) of one node.

    Attributes:
        attr: RunConfig attribute (``sim``, ``controller``, ``scenario``, ``recorder``).
        name: Parameter name.
        index: Entry of a list parameter, or ``None`` for the whole value.
    """

    attr: str
    name: str
    index: int | None = None


def resolve_key(key: str, base: RunConfig | None = None) -> tuple[Target, ...]:
    """The parameters a swept key sets.

    ``name`` sets every node that declares it (like a ``/**`` section), ``pjm_node.name`` that node
    only; ``name[i]`` sets entry ``i`` of a list parameter (checked against ``base``'s length).

    Raises:
        SpecError: unknown key, an index on a scalar or out of range.
    """
    match = _KEY.match(key)
    if match is None:
        raise SpecError(key[:100], 'not a parameter key; write name, name[i] or pjm_node.name[i]')
    node, name, index = match['node'], match['name'], match['index']
    if node is not None and node not in SECTIONS:
        raise SpecError(key, f'unknown node {node!r}; use {", ".join(SECTIONS)}')
    if name == 'scenario':
        raise SpecError(key, 'the scenario is not an axis: list it under scenarios')
    sections = [node] if node else list(SECTIONS)
    targets = []
    for section in sections:
        attr, cls = SECTIONS[section]
        spec = specs_of(cls).get(name)
        if spec is None:
            continue
        idx = None if index is None else int(index)
        if idx is not None:
            if not spec.kind.endswith('_array'):
                raise SpecError(key, f'{name} of {section} is a single value, not a list: drop [{idx}]')
            size = len(getattr(getattr(base, attr), name)) if base is not None else spec.length
            if size is not None and idx >= size:
                raise SpecError(key, f'index {idx} is out of range: {name} has {size} entries')
        targets.append(Target(attr, name, idx))
    if not targets:
        where = node or 'any pjm node'
        raise SpecError(key, f'unknown parameter: {where} declares no {name!r} (see README, "Parameters")')
    return tuple(targets)


def targets_of(key: str) -> tuple[Target, ...]:
    """The parameters ``key`` writes; ``init`` writes the controller's J_hat(0) method and matrix."""
    if key == INIT_KEY:
        return (Target('controller', 'init_method'), Target('controller', 'init_matrix'))
    return resolve_key(key)


def overlaps(a: Target, b: Target) -> bool:
    """Whether two targets write the same value (a whole list and any of its entries do)."""
    return (a.attr, a.name) == (b.attr, b.name) and (a.index is None or b.index is None or a.index == b.index)


def _element_spec(key: str) -> ParamSpec:
    """The spec one value of ``key`` must satisfy (an entry's for ``name[i]``)."""
    target = resolve_key(key)[0]
    spec = specs_of(_SET_OF[target.attr])[target.name]
    if target.index is not None:
        return dataclasses.replace(spec, kind=spec.kind[:-6], length=None)
    return spec


def check_value(key: str, value: Any) -> Any:
    """``value`` checked for ``key`` (its type and hard bound), normalised.

    Raises:
        SpecError: wrong type or outside the parameter's bound.
    """
    if key == INIT_KEY:
        if value not in INIT_CHOICES:
            raise SpecError(key, f'{value!r} is not one of {", ".join(INIT_CHOICES)}')
        return value
    try:
        return _element_spec(key).check(key, value)
    except SpecError:
        raise
    except ParameterError as exc:
        raise SpecError(key, exc.reason) from exc


def key_kind(key: str) -> str:
    """The ROS type of one value of ``key`` (``double``, ``integer``, ``string``...)."""
    return 'string' if key == INIT_KEY else _element_spec(key).kind
