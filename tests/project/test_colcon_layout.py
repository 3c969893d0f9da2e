"""The ``ros2 run`` layout: colcon (from PyPI) builds the package; its executables exist and start.

``ros2 run jaw_lab simulator`` does exactly: look up the package prefix in the ament index, then exec
``<prefix>/lib/jaw_lab/simulator``. The test does the same after ``source install/setup.bash``
(wrapped in ``set +u``: colcon's setup script fails under ``set -u``).
"""
from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from jaw_tasks.ros.graph import node_environment
from tests.support.paths import REPO_ROOT as ROOT

#: Builds a colcon workspace and starts nodes with ros2 run.
pytestmark = [pytest.mark.ros, pytest.mark.slow]


COLCON = Path(sys.prefix) / 'bin' / 'colcon'


EXECUTABLES = ('simulator', 'inverse_controller', 'task_streamer', 'recorder')


#: ``ros2 run jaw_lab "$@"``, as ros2run implements it.
ROS2_RUN = """
set -eo pipefail
set +u; source "$1/install/setup.bash"; set -u
prefix="$(python -c 'from ament_index_python.packages import get_package_prefix; print(get_package_prefix("jaw_lab"))')"
shift
exe="$1"; shift
exec "$prefix/lib/jaw_lab/$exe" "$@"
"""


@pytest.fixture(scope='module')
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``colcon build`` of the checkout into a temporary workspace."""
    if not COLCON.exists():
        pytest.skip(f'colcon not installed in {sys.prefix}')
    ws = tmp_path_factory.mktemp('ws')
    result = subprocess.run([str(COLCON), 'build', '--base-paths', str(ROOT), '--build-base', str(ws / 'build'),
                             '--install-base', str(ws / 'install')], cwd=ws, capture_output=True, text=True,
                            timeout=300, env=node_environment())
    assert result.returncode == 0, result.stdout + result.stderr
    return ws


def _environment(ws: Path) -> dict[str, str]:
    env = node_environment()
    env.pop('PYTHONPATH', None)  # the installed package, not the checkout
    env['PATH'] = os.pathsep.join([str(Path(sys.executable).parent), env.get('PATH', '')])
    return env


def test_executables_are_installed(workspace: Path) -> None:
    lib = workspace / 'install' / 'jaw_lab' / 'lib' / 'jaw_lab'
    for name in EXECUTABLES:
        assert os.access(lib / name, os.X_OK), name
    share = workspace / 'install' / 'jaw_lab' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'jaw_lab').exists()
    for name in EXECUTABLES:
        assert (share / 'jaw_lab' / 'config' / f'{name}.yaml').exists()


def test_ros2_run_simulator_starts_and_stops_on_sigint(workspace: Path) -> None:
    """``ros2 run jaw_lab simulator --ros-args --params-file ...``: waits for a controller, SIGINT -> exit 0."""
    params = workspace / 'install' / 'jaw_lab' / 'share' / 'jaw_lab' / 'config' / 'simulator.yaml'
    proc = subprocess.Popen([shutil.which('bash') or '/bin/bash', '-c', ROS2_RUN, 'ros2run', str(workspace),
                             'simulator', '--ros-args', '--params-file', str(params), '-p', 'marker_rate_hz:=0.0'],
                            cwd=workspace, env=_environment(workspace), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        seen = b''
        # A fresh install compiles the numba kernels once (reference and fused: ~60 s on a quiet machine);
        # the deadline allows a machine several times slower.
        deadline = time.monotonic() + 400
        while b'waiting for a controller' not in seen and time.monotonic() < deadline:
            ready, _, _ = select.select([proc.stderr], [], [], 1.0)
            if ready:
                line = proc.stderr.readline()
                assert line, f'simulator exited early: {seen.decode()}'
                seen += line
        assert b'waiting for a controller' in seen, seen.decode()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err.decode()


def test_ros2_run_refuses_a_bad_parameter(workspace: Path) -> None:
    result = subprocess.run([shutil.which('bash') or '/bin/bash', '-c', ROS2_RUN, 'ros2run', str(workspace),
                             'inverse_controller', '--ros-args', '-p', 'controller.solver:=cplex'],
                            cwd=workspace, env=_environment(workspace), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'controller.solver' in result.stderr
