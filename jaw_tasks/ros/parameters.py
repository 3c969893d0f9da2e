"""ROS parameters of the nodes, declared from the libraries' configuration dataclasses.

Every field of a configuration dataclass (``ModelConfig``, ``ControllerConfig``) becomes a
parameter ``<prefix>.<field>`` with a :class:`ParameterDescriptor` (description, range where the
library has one, ``read_only`` where it cannot change live). Values are validated by the library's
own :func:`jaw_sim.config.dataclass_from_mapping`, so a node refuses the same values with the same
message (naming ``<prefix>.<field>``) as the library would.

The description of every parameter is the numpydoc ``Parameters`` entry of its dataclass field
(:func:`jaw_sim.config.field_descriptions`): one source, no copy here. The nodes' own parameters
are dataclasses too (:mod:`jaw_tasks.ros.node_settings`, fields made by :func:`setting`).

ROS parameters can hold neither empty lists nor ``None``, so fields of those types are strings on
the ROS side, chosen by the field's type hint (:func:`_ros_form`; the descriptor's
``additional_constraints`` says how they are written, :data:`ROS_ENCODINGS`):

* tuples of names (``model.bite_planes``, ``model.lateral_walls``): comma-separated, e.g. ``'RBITE'``;
* tuples of numbers (``model.scar_jaw_point_m``): comma-separated, e.g. ``'0.015,-0.036,0.025'``;
* ``controller.bounds``: comma-separated ``NAME:LOWER:UPPER`` items, e.g. ``'RSM:0:0.3,LSM:0:0'``;
* optional numbers (``model.scar_stiffness_N_per_m``, ``model.frame_damping_Ns_per_m``, ...): ``''``
  for ``None`` (the default) or the number, e.g. ``'400.0'``.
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
from jaw_sim.config import check_choice, dataclass_from_mapping, field_descriptions
from jaw_sim.errors import ConfigError
from jaw_sim.model import ModelConfig

T = TypeVar('T')

#: Ranges of the library dataclasses' numeric fields, as their ``__post_init__`` checks them
#: (``tests/jaw_tasks/ros/test_parameters.py`` checks that the library refuses just outside and accepts the bounds).
LIBRARY_RANGES: dict[type, dict[str, tuple[float, float]]] = {
    ModelConfig: {'muscle_damping_Ns_per_m': (0.0, math.inf)},
    ControllerConfig: {name: (0.0, math.inf) for name in (
        'w_motion', 'w_force', 'w_l2', 'w_l1', 'w_damping', 'chase_time_s', 'max_target_displacement_m',
        'max_target_force_N')},
}
#: How the fields that ROS parameters cannot hold as they are (lists, dicts, ``None``) are written
#: as strings (the descriptor's ``additional_constraints``), by form (:func:`_ros_form`).
ROS_ENCODINGS = {
    'names': "comma-separated names, e.g. 'RBITE' ('' = none)",
    'numbers': "comma-separated numbers in the field's unit, e.g. '0.01,-0.03,0.02' ('' = the default)",
    'bounds': "comma-separated NAME:LOWER:UPPER items within [0, 1], e.g. 'RSM:0:0.3,LSM:0:0' ('' = all [0, 1])",
    'optional_number': "a number in the field's unit, or '' for the default",
}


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


def _ros_form(hint: Any) -> str:
    """How a field of type ``hint`` is written as a ROS parameter.

    ``''``: as it is; otherwise a key of :data:`ROS_ENCODINGS` (ROS parameters can hold neither
    ``None`` nor an empty list).
    """
    args = typing.get_args(hint)
    if typing.get_origin(hint) is tuple:
        return 'names' if args and args[0] is str else 'numbers'
    if typing.get_origin(hint) is dict:
        return 'bounds'
    if type(None) in args and float in args:
        return 'optional_number'
    return ''


def _to_ros(form: str, value: Any) -> Any:
    """Library value -> parameter value (see :func:`_ros_form`)."""
    if form == 'names':
        return ','.join(value)
    if form == 'numbers':
        return ','.join(repr(float(x)) for x in value)
    if form == 'bounds':
        return ','.join(f'{k}:{lo!r}:{hi!r}' for k, (lo, hi) in value.items())
    if form == 'optional_number':
        return '' if value is None else repr(float(value))
    return value


def _from_ros(prefix: str, name: str, form: str, value: Any) -> Any:
    """Parameter value -> mapping value for :func:`dataclass_from_mapping`."""
    if not form:
        return value
    items = [i.strip() for i in str(value).split(',') if i.strip()]
    try:
        if form == 'names':
            return tuple(items)
        if form == 'numbers':
            return tuple(float(x) for x in items)
        if form == 'optional_number':
            return float(value) if str(value).strip() else None
        bounds = {}
        for item in items:
            parts = item.split(':')
            if len(parts) != 3:
                raise ValueError(item)
            bounds[parts[0]] = (float(parts[1]), float(parts[2]))
        return bounds
    except ValueError:
        raise ConfigError(f'{_name(prefix, name)}: {value!r} is not {ROS_ENCODINGS[form]}') from None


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
        form = _ros_form(hint) if prefix else ''
        node.declare_parameter(_name(prefix, f.name), _to_ros(form, getattr(default, f.name)), descriptor(
            texts[f.name], read_only=read_only and not meta.get('live', False),
            float_range=meta.get('float_range') or ranges.get(f.name), int_range=meta.get('int_range'),
            choices=choices, encoding=ROS_ENCODINGS.get(form, '')))
    return config_from_parameters(node, prefix, cls)


def _name(prefix: str, field: str) -> str:
    """The parameter name of ``field`` under ``prefix`` (none for a node's own settings)."""
    return f'{prefix}.{field}' if prefix else field


def config_from_parameters(node: Node, prefix: str, cls: type[T],
                           changed: Mapping[str, Any] | None = None) -> T:
    """Build ``cls`` from the node's ``<prefix>.*`` parameters, with ``changed`` values overriding.

    Raises
    ------
    ConfigError or ControllerConfigError
        A value is refused, a :func:`setting` with ``choices`` included; the message names the parameter.
    """
    changed = changed or {}
    mapping = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        name = _name(prefix, f.name)
        value = changed[name] if name in changed else node.get_parameter(name).value
        mapping[f.name] = _from_ros(prefix, f.name, _ros_form(hints[f.name]) if prefix else '', value)
        if f.metadata.get('choices'):  # a setting(choices=...) string: the library has no check of its own
            check_choice(name, mapping[f.name], f.metadata['choices'])
    try:
        return dataclass_from_mapping(cls, mapping, prefix)
    except ControllerConfigError as err:
        message = str(err)
        raise ControllerConfigError(message if message.startswith(prefix) else f'{prefix}.{message}') from None


def parameter_overrides(prefix: str, config: Any) -> dict[str, Any]:
    """The ``<prefix>.<field>`` parameter values of a configuration dataclass instance."""
    hints = typing.get_type_hints(type(config))
    return {f'{prefix}.{f.name}': _to_ros(_ros_form(hints[f.name]), getattr(config, f.name))
            for f in dataclasses.fields(config)}
