"""``--foxglove [PORT]``: the default port, the range and a taken port refused while the command line is read."""
from __future__ import annotations

import argparse
import socket
from pathlib import Path

import pytest

from jaw_tasks.app.cli import main
from jaw_tasks.app.foxglove_option import DEFAULT_PORT, HOST, add_foxglove_option, foxglove_port


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    add_foxglove_option(parser)
    return parser


def test_default_and_explicit_ports() -> None:
    parser = _parser()
    assert parser.parse_args([]).foxglove is None
    assert parser.parse_args(['--foxglove']).foxglove == DEFAULT_PORT == 8765
    assert parser.parse_args(['--foxglove', '0']).foxglove == 0


@pytest.mark.parametrize('text', ['-1', '65536', 'x', '1.5'])
def test_out_of_range_is_refused_with_the_range(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=rf'port {text!r} is not a whole number in 0-65535'):
        foxglove_port(text)


def test_a_taken_port_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind((HOST, 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(argparse.ArgumentTypeError, match=f'port {port} on 127.0.0.1 is in use'):
            foxglove_port(str(port))
        with pytest.raises(SystemExit) as stopped:  # argparse: exit 2, before anything runs
            main(['run', 'rest_to_open', '--foxglove', str(port), '--out', str(tmp_path / 'o')])
    assert stopped.value.code == 2
    assert f'argument --foxglove: port {port} on 127.0.0.1 is in use' in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()


def test_the_live_view_needs_the_graph(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(['run', 'rest_to_open', '--no-ros', '--foxglove', '0', '--out', str(tmp_path / 'o')]) == 2
    assert '--foxglove needs the ROS graph (drop --no-ros)' in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()
