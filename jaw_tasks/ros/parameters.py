"""ROS parameters of the nodes, declared from the libraries' configuration dataclasses.

Every field of a configuration dataclass (``ModelConfig``, ``ControllerConfig``) becomes a
parameter ``<prefix>.<field>`` with a :class:`ParameterDescriptor` (description, range where the
library has one, ``read_only`` where it cannot change live). Values are validated by the library's
own :func:`jaw_sim.config.dataclass_from_mapping`, so a node refuses the same values with the same
message (naming ``<prefix>.<field>``) as the library would.

The description of every parameter is the numpydoc ``Parameters`` entry of its dataclass field
(:func:`jaw_sim.config.field_descriptions`): one source, no copy here. The nodes' own parameters
are dataclasses too (:mod:`jaw_tasks.ros.node_settings`, fields made by :func:`setting`).

Two fields are strings on the ROS side because ROS parameter files cannot hold empty lists (the
descriptor's ``additional_constraints`` says how they are written, :data:`ROS_ENCODINGS`):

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
from jaw_sim.config import dataclass_from_mapping, field_descriptions
from jaw_sim.errors import ConfigError
from jaw_sim.model import MAX_BITE_PLANE_OFFSET_M, ModelConfig

T = TypeVar('T')

#: Ranges of the library dataclasses' numeric fields, as their ``__post_init__`` checks them
#: (``tests/test_parameters.py`` checks that the library refuses just outside and accepts the bounds).
LIBRARY_RANGES: dict[type, dict[str, tuple[float, float]]] = {
    ModelConfig: {'muscle_damping_Ns_per_m': (0.0, math.inf), 'bite_plane_offset_m': (0.0, MAX_BITE_PLANE_OFFSET_M)},
    ControllerConfig: {name: (0.0, math.inf) for name in (
        'w_motion', 'w_force', 'w_l2', 'w_l1', 'w_damping', 'chase_time_s', 'max_target_displacement_m',
        'max_target_force_N')},
}
#: How the two fields that are strings on the ROS side are written (the descriptor's ``additional_constraints``).
ROS_ENCODINGS = {
    'bite_planes': "comma-separated plane names, e.g. 'RBITE' ('' = none)",
    'bounds': "comma-separated NAME:LOWER:UPPER items within [0, 1], e.g. 'RSM:0:0.3,LSM:0:0' ('' = all [0, 1])",
    'scar_jaw_point_m': "'x,y,z' in m ('' = the scar set's point)",
    **{name: "a number, or '' for the scar set's value" for name in ('scar_stiffness_N_per_m', 'scar_damping_Ns_per_m',
                                                                       'scar_pre_stretch_m')},
}
#: Optional float fields: ``None`` (use the named set's value) is ``''`` on the ROS side.
OPTIONAL_FLOATS = ('scar_stiffness_N_per_m', 'scar_damping_Ns_per_m', 'scar_pre_stretch_m')


def setting(default: Any, *, float_range: tuple[float, float] | None = None,
            int_range: tuple[int, int] | None = None, choices: typing.Sequence[str] = (), live: bool = False) -> Any:
    """A field of a node's settings dataclass: default, range or choices, and whether it may change live.

    Its description is the dataclass docstring's (:func:`jaw_sim.config.field_descriptions`).
    """
    return dataclasses.field(default=default, metadata={
        'float_range': float_range, 'int_range': int_range, 'choices': tuple(choices), 'live': live})


def descriptor(description: str, *, read_only: bool = True, float_range: tuple[float, float] | None = None,
               int_range: tuple[int, int] | None = None, choices: typing.Sequence[str] = (),
               encoding: str = '') -> ParameterDescriptor:
    """Return a ParameterDescriptor with a description, an optional range and the read-only flag.

    ``choices`` and ``encoding`` (how a string parameter is written) go to ``additional_constraints``.
    """
    d = ParameterDescriptor(description=description, read_only=read_only)
    if float_range is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(float_range[0]), to_value=float(float_range[1]))]
    if int_range is not None:
        d.integer_range = [IntegerRange(from_value=int(int_range[0]), to_value=int(int_range[1]), step=1)]
    constraints = [f'one of {list(choices)}'] if choices else []
    d.additional_constraints = '; '.join([*constraints, encoding] if encoding else constraints)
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
                if len(parts) != 3:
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

    Descriptions are the docstring's (:func:`jaw_sim.config.field_descriptions`); ranges, choices
    and whether a field may change live come from the field's :func:`setting` metadata, the
    ``Literal`` choices of its type hint, or :data:`LIBRARY_RANGES`.

    Parameters
    ----------
    node : Node
        The node declaring the parameters.
    prefix : str
        Parameter prefix, e.g. ``'model'`` or ``'controller'``; ``''`` for a node's own settings.
    cls : type
        A configuration dataclass (``ModelConfig``, ``ControllerConfig``, a node's settings); defaults
        are its defaults.
    read_only : bool
        Whether the parameters may not change while the node runs (a ``setting(live=True)`` may).

    Raises
    ------
    ConfigError or ControllerConfigError
        A value is refused; the message names ``<prefix>.<field>``.
    """
    default = cls()
    texts = field_descriptions(cls)
    hints = typing.get_type_hints(cls)
    ranges = LIBRARY_RANGES.get(cls, {})
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        meta = f.metadata
        hint = hints[f.name]
        choices = meta.get('choices') or (typing.get_args(hint) if typing.get_origin(hint) is typing.Literal else ())
        node.declare_parameter(_name(prefix, f.name), _to_ros(f.name, getattr(default, f.name)), descriptor(
            texts[f.name], read_only=read_only and not meta.get('live', False),
            float_range=meta.get('float_range') or ranges.get(f.name), int_range=meta.get('int_range'),
            choices=choices, encoding=ROS_ENCODINGS.get(f.name, '') if prefix else ''))
    return config_from_parameters(node, prefix, cls)


def _name(prefix: str, field: str) -> str:
    """The parameter name of ``field`` under ``prefix`` (none for a node's own settings)."""
    return f'{prefix}.{field}' if prefix else field


def config_from_parameters(node: Node, prefix: str, cls: type[T],
                           changed: Mapping[str, Any] | None = None) -> T:
    """Build ``cls`` from the node's ``<prefix>.*`` parameters, with ``changed`` values overriding."""
    changed = changed or {}
    mapping = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        name = _name(prefix, f.name)
        value = changed[name] if name in changed else node.get_parameter(name).value
        mapping[f.name] = _from_ros(prefix, f.name, value) if prefix else value
    try:
        return dataclass_from_mapping(cls, mapping, prefix)
    except ControllerConfigError as err:
        message = str(err)
        raise ControllerConfigError(message if message.startswith(prefix) else f'{prefix}.{message}') from None


def parameter_overrides(prefix: str, config: Any) -> dict[str, Any]:
    """The ``<prefix>.<field>`` parameter values of a configuration dataclass instance."""
    return {f'{prefix}.{f.name}': _to_ros(f.name, getattr(config, f.name)) for f in dataclasses.fields(config)}
