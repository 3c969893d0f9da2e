"""ROS parameters of the nodes, declared from the libraries' configuration dataclasses.

Every field of a configuration dataclass (``ModelConfig``, ``ControllerConfig``) becomes a
parameter ``<prefix>.<field>`` with a :class:`ParameterDescriptor` (description, range where the
library has one, ``read_only`` where it cannot change live). Values are validated by the library's
own :func:`jaw_sim.config.dataclass_from_mapping`, so a node refuses the same values with the same
message (naming ``<prefix>.<field>``) as the library would.

Two fields are strings on the ROS side because ROS parameter files cannot hold empty lists:

* ``model.bite_planes``: comma-separated plane names, e.g. ``'RBITE'`` ('' = none);
* ``controller.bounds``: comma-separated ``NAME:LOWER:UPPER`` items, e.g. ``'RSM:0:0.3,LSM:0:0'``;
* ``model.scar_jaw_point_m``: ``'x,y,z'`` in m ('' = the scar set's point).

ROS parameters cannot be unset either, so the optional scar numbers are strings too: ``''`` (``None`` in
the library: the scar set's value) or the number, e.g. ``'400.0'``.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from jaw_inverse.errors import ControllerConfigError
from jaw_inverse.settings import ControllerConfig
from jaw_sim.config import dataclass_from_mapping
from jaw_sim.errors import ConfigError
from jaw_sim.model import FRAGMENT_MASS_VARIANTS, SCAR_VARIANTS, ModelConfig

T = TypeVar('T')

#: Optional float fields: ``None`` (use the named set's value) is ``''`` on the ROS side.
OPTIONAL_FLOATS = ('scar_stiffness_N_per_m', 'scar_damping_Ns_per_m', 'scar_pre_stretch_m')

#: Per field: (description, (lower, upper) range or None). Ranges mirror the dataclasses' checks.
FIELD_DOCS: dict[type, dict[str, tuple[str, tuple[float, float] | None]]] = {
    ModelConfig: {
        'variant': ("'hemi' (resected fragment, paper) or 'intact'", None),
        'fragment_mass': (f'fragment mass variant, one of {list(FRAGMENT_MASS_VARIANTS)}', None),
        'scar': (f'scar model, one of {list(SCAR_VARIANTS)}', None),
        'joint': ("TMJ constraints 'bilateral' (paper) or 'unilateral'", None),
        'bite_planes': ("comma-separated bite planes, e.g. 'RBITE' ('' = none)", None),
        'rmy': ("RMY drives 'both_parts' or 'anterior_only' of the mylohyoid", None),
        'gravity': ('gravity (0, 0, -9.8) m/s^2 on', None),
        'muscle_damping_Ns_per_m': ('linear damping of every muscle line, N s/m', (0.0, math.inf)),
        'scar_stiffness_N_per_m': ('scar stiffness per spring and axis, N/m ('' = the scar set\'s)', None),
        'scar_damping_Ns_per_m': ('scar damping per spring, N s/m ('' = the scar set\'s)', None),
        'scar_pre_stretch_m': ('scar anchor distance from its jaw point, m ('' = the scar set\'s)', None),
        'scar_jaw_point_m': ("scar jaw point 'x,y,z' in m ('' = the scar set's)", None),
        'bite_plane_offset_m': ('bite plane moved down along its normal (bolus thickness), m', (0.0, 0.03)),
    },
    ControllerConfig: {
        'preset': ("units of the QP terms: 'paper' or 'normalized'", None),
        'w_motion': ('weight of the movement term (paper w_m)', (0.0, math.inf)),
        'w_force': ('weight of the constraint-force term (paper w_c)', (0.0, math.inf)),
        'w_l2': ('weight of the L2 regulariser (paper w_a), > 0', (0.0, math.inf)),
        'l2_weights': ("'inverse_csa' (paper) or 'uniform'", None),
        'w_l1': ('weight of the L1 term sum(a)', (0.0, math.inf)),
        'w_damping': ('weight of 1/2 ||a - a_prev||^2', (0.0, math.inf)),
        'chase_time_s': ('position-correction time constant, s (0 = one step)', (0.0, math.inf)),
        'solver': ("QP backend: 'daqp', 'osqp' or 'osqp_refined'", None),
        'failure_policy': ("on a failed solve: 'raise' (error) or 'hold_previous' (WARN, counted)", None),
        'bounds': ("per-muscle activation bounds 'NAME:LOWER:UPPER,...' within [0, 1] ('' = all [0, 1])", None),
        'max_target_displacement_m': ('targets moving the incisor further from IP are refused, m', (0.0, math.inf)),
        'max_target_force_N': ('largest constraint-force target magnitude, N', (0.0, math.inf)),
    },
}


def descriptor(description: str, *, read_only: bool = True, float_range: tuple[float, float] | None = None,
               int_range: tuple[int, int] | None = None, choices: typing.Sequence[str] = ()) -> ParameterDescriptor:
    """Return a ParameterDescriptor with a description, an optional range and the read-only flag."""
    d = ParameterDescriptor(description=description, read_only=read_only)
    if float_range is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(float_range[0]), to_value=float(float_range[1]))]
    if int_range is not None:
        d.integer_range = [IntegerRange(from_value=int(int_range[0]), to_value=int(int_range[1]), step=1)]
    if choices:
        d.additional_constraints = f'one of {list(choices)}'
    return d


def _to_ros(name: str, value: Any) -> Any:
    """Library default -> parameter value (tuples and bounds become strings)."""
    if name == 'bite_planes':
        return ','.join(value)
    if name == 'bounds':
        return ','.join(f'{k}:{lo!r}:{hi!r}' for k, (lo, hi) in value.items())
    if name in OPTIONAL_FLOATS:
        return '' if value is None else repr(value)
    if name == 'scar_jaw_point_m':
        return ','.join(repr(x) for x in value)
    return value


def _from_ros(prefix: str, name: str, value: Any) -> Any:
    """Parameter value -> mapping value for :func:`dataclass_from_mapping`."""
    if name == 'bite_planes':
        return tuple(p.strip() for p in value.split(',') if p.strip())
    if name == 'bounds':
        bounds = {}
        for item in (i.strip() for i in value.split(',') if i.strip()):
            parts = item.split(':')
            try:
                if len(parts) != 3:  # noqa: PLR2004 - NAME:LOWER:UPPER
                    raise ValueError(item)
                bounds[parts[0]] = (float(parts[1]), float(parts[2]))
            except ValueError:
                raise ConfigError(f'{prefix}.bounds: {item!r} is not NAME:LOWER:UPPER') from None
        return bounds
    if name in OPTIONAL_FLOATS:
        try:
            return float(value) if value.strip() else None
        except ValueError:
            raise ConfigError(f'{prefix}.{name}: {value!r} is not a number') from None
    if name == 'scar_jaw_point_m':
        try:
            return tuple(float(x) for x in value.split(',') if x.strip())
        except ValueError:
            raise ConfigError(f'{prefix}.scar_jaw_point_m: {value!r} is not x,y,z in m') from None
    return value


def declare_config(node: Node, prefix: str, cls: type[T], *, read_only: bool = True) -> T:
    """Declare ``<prefix>.<field>`` for every field of ``cls`` and build the validated config.

    Parameters
    ----------
    node : Node
        The node declaring the parameters.
    prefix : str
        Parameter prefix, e.g. ``'model'`` or ``'controller'``.
    cls : type
        ``ModelConfig`` or ``ControllerConfig``; defaults are its defaults.
    read_only : bool
        Whether the parameters may change while the node runs.

    Raises
    ------
    ConfigError or ControllerConfigError
        A value is refused; the message names ``<prefix>.<field>``.
    """
    default = cls()
    docs = FIELD_DOCS[cls]
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        text, rng = docs[f.name]
        hint = typing.get_type_hints(cls)[f.name]
        choices = typing.get_args(hint) if typing.get_origin(hint) is typing.Literal else ()
        node.declare_parameter(f'{prefix}.{f.name}', _to_ros(f.name, getattr(default, f.name)),
                               descriptor(text, read_only=read_only, float_range=rng, choices=choices))
    return config_from_parameters(node, prefix, cls)


def config_from_parameters(node: Node, prefix: str, cls: type[T],
                           changed: Mapping[str, Any] | None = None) -> T:
    """Build ``cls`` from the node's ``<prefix>.*`` parameters, with ``changed`` values overriding."""
    changed = changed or {}
    mapping = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        name = f'{prefix}.{f.name}'
        value = changed[name] if name in changed else node.get_parameter(name).value
        mapping[f.name] = _from_ros(prefix, f.name, value)
    try:
        return dataclass_from_mapping(cls, mapping, prefix)
    except ControllerConfigError as err:
        message = str(err)
        raise ControllerConfigError(message if message.startswith(prefix) else f'{prefix}.{message}') from None


def parameter_overrides(prefix: str, config: Any) -> dict[str, Any]:
    """The ``<prefix>.<field>`` parameter values of a configuration dataclass instance."""
    return {f'{prefix}.{f.name}': _to_ros(f.name, getattr(config, f.name)) for f in dataclasses.fields(config)}
