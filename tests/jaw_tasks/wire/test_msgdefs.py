"""jaw_tasks.wire.msgdefs against rosbags' generated definitions (why the module is kept).

rosbag2 writes each schema as the ``.msg`` files verbatim (comments, blank lines, names as
written, dependencies depth first in sorted order); msgdefs rebuilds exactly that, and
tests/jaw_tasks/bag/test_writer.py checks it against the installed files and the type hashes. rosbags'
``Typestore.generate_msgdef`` (0.11.9) describes the same fields but writes other text: no comments
or blank lines, no default values (``float64 w 1`` of Quaternion becomes ``float64 w``), every type
name qualified, dependencies in field order (PoseStamped: Header first, rosbag2: Pose first);
19-47 % of rosbag2's length. These tests pin down that difference; if rosbags ever writes
rosbag2's text, the first one fails and msgdefs can go.
"""
from __future__ import annotations

import re

import pytest
from rosbags.typesys import Stores, get_typestore

from jaw_tasks.wire.messages import GRAPH_TOPICS
from jaw_tasks.wire.msgdefs import message_definition

DELIMITER = '\n' + '=' * 80 + '\n'


PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
              'uint32', 'int64', 'uint64', 'string', 'wstring'}


BAG_TYPES = sorted(set(GRAPH_TOPICS.values()))


def _sections(text: str, type_name: str) -> dict[str, list[str]]:
    """Schema text -> {type name: field lines without comments, names qualified}."""
    main_package = type_name.split('/', maxsplit=1)[0]
    result = {}
    for k, section in enumerate(text.split(DELIMITER)):
        if k == 0:
            name, body = f'{main_package}/{type_name.rsplit("/", maxsplit=1)[-1]}', section
        else:
            header, _, body = section.partition('\n')
            name = header.removeprefix('MSG: ')
        package = name.split('/')[0]
        lines = []
        for raw in body.splitlines():
            line = raw.split('#')[0].strip()
            if not line:
                continue
            field_type, rest = line.split(None, 1)
            base = re.sub(r'\[.*', '', field_type)
            if base not in PRIMITIVES and '/' not in base:
                field_type = f'{package}/{field_type}'
            if '=' in rest:  # a constant: NAME=VALUE
                rest = re.sub(r'\s*=\s*', '=', rest.strip())
            else:  # a field: drop a default value (rosbags does not write them)
                rest = rest.split()[0]
            lines.append(f'{field_type} {rest}')
        result[name] = lines
    return result


@pytest.fixture(scope='module')
def jazzy():
    return get_typestore(Stores.ROS2_JAZZY)


@pytest.mark.parametrize('type_name', BAG_TYPES)
def test_rosbags_text_is_not_what_rosbag2_writes(type_name: str, jazzy) -> None:
    ours = message_definition(type_name).text
    generated, _ = jazzy.generate_msgdef(type_name, ros_version=2)
    assert generated != ours
    assert '#' in ours and '#' not in generated  # rosbag2 keeps the files' comments, rosbags drops them
    assert len(generated) < 0.7 * len(ours)  # measured 19-47 % of rosbag2's length


@pytest.mark.parametrize('type_name', BAG_TYPES)
def test_rosbags_describes_the_same_fields(type_name: str, jazzy) -> None:
    """Without comments and default values, names qualified, both texts define the same types field by field."""
    ours = _sections(message_definition(type_name).text, type_name)
    generated, _ = jazzy.generate_msgdef(type_name, ros_version=2)
    theirs = _sections(generated, type_name)
    assert ours == theirs


def test_rosbags_drops_default_values(jazzy) -> None:
    """geometry_msgs/Quaternion: rosbag2 keeps ``float64 w 1`` (the identity), rosbags writes ``float64 w``."""
    ours = message_definition('geometry_msgs/msg/PoseStamped').text
    generated, _ = jazzy.generate_msgdef('geometry_msgs/msg/PoseStamped', ros_version=2)
    assert re.search(r'^float64 w 1$', ours, re.M) and not re.search(r'^float64 w 1$', generated, re.M)
    assert re.search(r'^float64 w$', generated, re.M)
