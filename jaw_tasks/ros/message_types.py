"""ROS message classes by type name, and bag messages decoded into rclpy message objects."""

from __future__ import annotations

import importlib
from functools import cache
from typing import Any

from rclpy.serialization import deserialize_message

from jaw_tasks.bag.reader import BagContents
from jaw_tasks.core.errors import BagError


@cache
def message_class(type_name: str) -> type[Any]:
    """Import the Python class of a ROS message type such as ``'nav_msgs/msg/Odometry'``.

    Raises
    ------
    BagError
        If the name is malformed or the message module cannot be imported.
    """
    parts = type_name.split('/')
    if len(parts) != 3 or parts[1] != 'msg':  # pkg/msg/Type
        msg = f'message type {type_name!r} is not of the form pkg/msg/Type'
        raise BagError(msg)
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError) as err:
        msg = f'message type {type_name!r} cannot be imported: {err}'
        raise BagError(msg) from err


def decode_topic(contents: BagContents, topic: str) -> list[Any]:
    """Deserialize all messages of ``topic`` into ROS message objects.

    Raises
    ------
    BagError
        If the topic is unknown, its type cannot be imported or a message
        does not deserialize.
    """
    info = contents.topic(topic)
    cls = message_class(info.type_name)

    out = []
    for index, record in enumerate(contents.records[info.name]):
        try:
            out.append(deserialize_message(record.data, cls))
        except Exception as err:  # rclpy raises bare RuntimeError and friends
            msg = f'{contents.path}: message {index} on {topic!r} does not decode: {err}'
            raise BagError(msg) from err
    return out
