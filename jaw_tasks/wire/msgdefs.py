"""ROS 2 message definitions as rosbag2 stores them in MCAP schemas.

rosbag2 (``rosbag2_cpp::LocalMessageDefinitionSource``) writes one schema per
message type with encoding ``ros2msg``: the type's own ``.msg`` file verbatim,
then each type it depends on, once, depth first in sorted order. Every
dependency is preceded by a newline, a line of 80 ``=`` and a line
``MSG: pkg/Type``, where the name is the one written in the ``.msg`` file (a
type of the same package written bare, ``Pose``, is qualified with the package
of the file it appears in, ``geometry_msgs/Pose``). This module rebuilds that
text from the installed ``share/<pkg>/msg/<Type>.msg`` files, found through
``ament_index_python``, and reads the type hash (``RIHS01_...``) from
``share/<pkg>/msg/<Type>.json``.

Results are cached for the life of the process.

rosbags' ``Typestore.generate_msgdef`` (0.11.9) is not used: its text describes the same fields
but is not what rosbag2 writes (no comments, blank lines or default values, names qualified,
dependencies in another order; 19-47 % of the length), measured in tests/jaw_tasks/wire/test_msgdefs.py.
"""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path
from typing import NamedTuple

from jaw_tasks.core.errors import RecorderError

__all__ = ['SCHEMA_ENCODING', 'MessageDefinition', 'message_definition']

SCHEMA_ENCODING = 'ros2msg'
"""MCAP schema encoding of the text built here."""

_DELIMITER = '=' * 80
_MAX_DEPTH = 50

# The first word of a field line (type, with optional array suffix), as in rosbag2.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_FULL_NAME = re.compile(rf'^({_ROS_NAME})/msg/({_ROS_NAME})$')
_SHORT_NAME = re.compile(rf'^({_ROS_NAME})/({_ROS_NAME})$')
_PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})


class MessageDefinition(NamedTuple):
    """Everything a bag needs to describe one message type."""

    type_name: str
    """Full ROS type name, ``pkg/msg/Type``; also the MCAP schema name."""
    encoding: str
    """MCAP schema encoding, always ``ros2msg``."""
    text: str
    """Complete message definition in rosbag2's ``ros2msg`` layout."""
    type_hash: str
    """Type description hash, ``RIHS01_`` and 64 hex digits."""


@cache
def message_definition(type_name: str) -> MessageDefinition:
    """Return the rosbag2 schema text and type hash of a message type.

    Parameters
    ----------
    type_name
        Full ROS type name such as ``'sensor_msgs/msg/JointState'``.

    Returns
    -------
    MessageDefinition
        Schema text (the type's ``.msg`` text, then each dependency once) and
        the ``RIHS01_...`` hash from the type's ``.json`` description.

    Raises
    ------
    RecorderError
        If the name is not of the form ``pkg/msg/Type``, or the package, its
        ``.msg`` file or its type hash cannot be found (``AMENT_PREFIX_PATH``
        must name the prefix holding ``share/<pkg>``).
    """
    match = _FULL_NAME.match(type_name)
    if match is None:
        msg = f'message type {type_name!r} is not of the form pkg/msg/Type'
        raise RecorderError(msg)
    package, name = match.groups()
    text = _full_text(package, name)
    return MessageDefinition(type_name, SCHEMA_ENCODING, text, _type_hash(package, name))


def _full_text(package: str, name: str) -> str:
    """Concatenate a type's .msg text with all its dependencies, rosbag2 style."""
    seen: set[str] = set()

    def append(pkg: str, typ: str, depth: int) -> str:
        if depth <= 0:
            msg = f'message type {package}/msg/{name}: dependencies nest too deeply'
            raise RecorderError(msg)
        text = _msg_text(pkg, typ)
        parts = [text]
        for dependency in _dependencies(text, pkg):
            if dependency in seen:
                continue
            seen.add(dependency)
            dep_pkg, dep_type = _split_short(dependency, context=f'{pkg}/msg/{typ}')
            parts.append(f'\n{_DELIMITER}\nMSG: {dependency}\n')
            parts.append(append(dep_pkg, dep_type, depth - 1))
        return ''.join(parts)

    return append(package, name, _MAX_DEPTH)


def _dependencies(text: str, package: str) -> list[str]:
    """Return the non-primitive field types of a .msg text, qualified and sorted."""
    found: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


def _split_short(dependency: str, *, context: str) -> tuple[str, str]:
    """Split ``pkg/Type`` (or ``pkg/msg/Type``) into package and type."""
    match = _SHORT_NAME.match(dependency) or _FULL_NAME.match(dependency)
    if match is None:
        msg = f'message type {context}: cannot resolve field type {dependency!r}'
        raise RecorderError(msg)
    package, name = match.groups()
    return package, name


@cache
def _msg_dir(package: str) -> Path:
    """Return ``share/<package>/msg`` of an installed interface package."""
    from ament_index_python.packages import (  # noqa: PLC0415 - keep import cost out of startup
        get_package_share_directory,
    )
    try:
        share = get_package_share_directory(package)
    except (LookupError, OSError, ValueError) as err:
        msg = (f'unknown message package {package!r}: not found in the ament index '
               f'(is AMENT_PREFIX_PATH set?): {err}')
        raise RecorderError(msg) from err
    return Path(share) / 'msg'


@cache
def _msg_text(package: str, name: str) -> str:
    """Return the verbatim text of ``share/<package>/msg/<name>.msg``."""
    path = _msg_dir(package) / f'{name}.msg'
    try:
        return path.read_bytes().decode('utf-8')
    except (OSError, UnicodeDecodeError) as err:
        msg = f'unknown message type {package}/msg/{name}: cannot read {path}: {err}'
        raise RecorderError(msg) from err


def _type_hash(package: str, name: str) -> str:
    """Return the ``RIHS01_...`` hash of a type from its installed ``.json``."""
    path = _msg_dir(package) / f'{name}.json'
    full_name = f'{package}/msg/{name}'
    try:
        description = json.loads(path.read_text(encoding='utf-8'))
        hashes = {entry['type_name']: entry['hash_string']
                  for entry in description['type_hashes']}
        return str(hashes[full_name])
    except (OSError, ValueError, KeyError, TypeError) as err:
        msg = f'message type {full_name}: no type hash in {path}: {err!r}'
        raise RecorderError(msg) from err
