"""Parameter descriptions have one source: the numpydoc ``Parameters`` entries of the dataclasses.

jaw_sim.config.field_descriptions (the parser), jaw_tasks.ros.parameters (declaring), and every
parameter the four nodes declare.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import pytest

from jaw_inverse.settings import ControllerConfig
from jaw_sim.config import field_descriptions
from jaw_sim.errors import ConfigError
from jaw_sim.model import ModelConfig
from jaw_tasks.ros.node_settings import (
    ControllerSettings,
    RecorderSettings,
    SimulatorSettings,
    StreamerSettings,
    StreamSettings,
    TaskOptions,
)

#: Parameters every rclpy node declares itself.
ROS_BUILTIN_PARAMETERS = ('use_sim_time', 'start_type_description_service')


#: Node -> the (prefix, dataclass) pairs it declares.
NODE_SETTINGS = {
    'simulator': (('', SimulatorSettings), ('model', ModelConfig)),
    'inverse_controller': (('', ControllerSettings), ('model', ModelConfig), ('controller', ControllerConfig),
                           ('stream', StreamSettings)),
    'task_streamer': (('', StreamerSettings), ('task_options', TaskOptions), ('model', ModelConfig)),
    'recorder': (('', RecorderSettings),),
}


@dataclass
class _Documented:
    """A dataclass with a numpydoc docstring.

    Parameters
    ----------
    a_m, b_m : float
        Two lengths, m, sharing
        one entry.
    c : {'x', 'y'}
        A choice.

    Returns
    -------
    d : str
        Not a parameter.
    """

    a_m: float = 0.0
    b_m: float = 0.0
    c: str = 'x'


@dataclass
class _Undocumented:
    """A field without an entry.

    Parameters
    ----------
    a : int
        Documented.
    """

    a: int = 0
    b: int = 0


def test_field_descriptions_reads_the_parameters_section() -> None:
    assert field_descriptions(_Documented) == {'a_m': 'Two lengths, m, sharing one entry.',
                                               'b_m': 'Two lengths, m, sharing one entry.', 'c': 'A choice.'}


def test_field_without_an_entry_is_an_error() -> None:
    with pytest.raises(ConfigError, match=r'_Undocumented\.b: no description'):
        field_descriptions(_Undocumented)


@pytest.mark.parametrize('cls', [ModelConfig, ControllerConfig, SimulatorSettings, ControllerSettings,
                                 StreamerSettings, TaskOptions, RecorderSettings])
def test_every_configuration_field_is_documented(cls: type) -> None:
    texts = field_descriptions(cls)
    assert list(texts) == [f.name for f in dataclasses.fields(cls)]
    assert all(len(text) > 10 for text in texts.values()), texts  # a sentence, not a stray word


def test_library_ranges_are_the_librarys_checks() -> None:
    """LIBRARY_RANGES (shown as descriptor ranges) refuse just below the lower bound and accept it
    (closed) or just above it (open), as the dataclasses do."""
    from jaw_tasks.ros.parameters import LIBRARY_RANGES

    for cls, ranges in LIBRARY_RANGES.items():
        for name, (lo, hi) in ranges.items():
            assert hi == math.inf
            with pytest.raises(ConfigError, match=name):
                cls(**{name: lo - 1e-9})
            cls(**{name: lo + 1e-9})
            cls(**{name: 1e12})


@pytest.mark.ros
def test_every_declared_parameter_is_described_by_its_dataclass_docstring(tmp_path: Path) -> None:
    """Each node declares exactly its dataclasses' fields, each described by the docstring's text."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from jaw_tasks.ros.nodes.controller import InverseControllerNode
    from jaw_tasks.ros.nodes.recorder import RecorderNode
    from jaw_tasks.ros.nodes.simulator import SimulatorNode
    from jaw_tasks.ros.nodes.streamer import TaskStreamerNode

    classes = {'simulator': SimulatorNode, 'inverse_controller': InverseControllerNode,
               'task_streamer': TaskStreamerNode, 'recorder': RecorderNode}
    context = Context()
    rclpy.init(context=context)
    try:
        for name, cls in classes.items():
            extra = [Parameter('bag_path', value=str(tmp_path / 'bag'))] if name == 'recorder' else []
            node = cls(context=context, parameter_overrides=extra)
            expected = {f'{prefix}.{field}' if prefix else field: text for prefix, settings in NODE_SETTINGS[name]
                        for field, text in field_descriptions(settings).items()}
            declared = [p for p in node.get_parameters_by_prefix('') if p not in ROS_BUILTIN_PARAMETERS]
            assert sorted(declared) == sorted(expected), name
            for p in declared:
                assert node.describe_parameter(p).description == expected[p], p
            live = {p for p in declared if not node.describe_parameter(p).read_only}
            assert live == ({'activation_timeout_s'} if name == 'simulator' else
                            {p for p in declared if p.startswith('controller.')} if name == 'inverse_controller'
                            else set()), name
            if name == 'recorder':
                node.finish()  # closes the bag and stops its writer process
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
@pytest.mark.parametrize(('node', 'name', 'value'), [('inverse_controller', 'stream.monitor', 'maybe'),
                                                     ('inverse_controller', 'stream.point', 'chin'),
                                                     ('task_streamer', 'pace', 'fast')])
def test_a_setting_outside_its_choices_is_refused_naming_it(node: str, name: str, value: str) -> None:
    """A ``setting(choices=...)`` string is checked where every node's settings are read."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from jaw_tasks.ros.nodes.controller import InverseControllerNode
    from jaw_tasks.ros.nodes.streamer import TaskStreamerNode

    cls = {'inverse_controller': InverseControllerNode, 'task_streamer': TaskStreamerNode}[node]
    context = Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigError, match=rf"^{name}: '{value}' is not allowed; choose one of"):
            cls(context=context, parameter_overrides=[Parameter(name, value=value)])
    finally:
        rclpy.try_shutdown(context=context)
