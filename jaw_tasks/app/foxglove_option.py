"""``--foxglove [PORT]`` of ``jaw-lab run`` and ``jaw-lab stream``: the graph live in Foxglove.

The option adds the ``foxglove_view`` node (:mod:`jaw_tasks.ros.nodes.foxglove_view`) to the graph, its
WebSocket server on ``127.0.0.1:PORT`` (8765 without a value). A port outside 0-65535, or one that is
already taken on 127.0.0.1, is refused while the command line is read (exit 2), before anything runs.
"""
from __future__ import annotations

import argparse
import socket

#: The port of ``--foxglove`` without a value (Foxglove's default for a WebSocket connection).
DEFAULT_PORT = 8765
HOST = '127.0.0.1'
PORT_RANGE = (0, 65535)


def foxglove_port(text: str) -> int:
    """The value of ``--foxglove``: a TCP port in 0-65535 (0: any free one) that is free on 127.0.0.1.

    Raises
    ------
    argparse.ArgumentTypeError
        Not a whole number in range, or the port is in use.
    """
    low, high = PORT_RANGE
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not low <= port <= high:
        raise argparse.ArgumentTypeError(f'port {text!r} is not a whole number in {low}-{high}')
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((HOST, port))
        except OSError as err:
            raise argparse.ArgumentTypeError(f'port {port} on {HOST} is in use ({err.strerror}); choose '
                                             'another or 0 for any free port') from err
    return port


def add_foxglove_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--foxglove [PORT]`` (``args.foxglove``: the port, or None without the option)."""
    parser.add_argument('--foxglove', nargs='?', const=DEFAULT_PORT, type=foxglove_port, metavar='PORT',
                        help=f'serve the running graph to Foxglove over WebSocket on {HOST}:PORT (default '
                        f'{DEFAULT_PORT}; 0: any free port, logged); open it with the layout `jaw-lab report` '
                        'writes beside the bag')
