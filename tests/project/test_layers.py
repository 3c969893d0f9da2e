"""The package layers of ``.importlinter`` hold: imports only go down, and only the ROS layer imports rclpy.

``lint-imports`` (import-linter) builds the import graph of the whole tree, imports inside functions
included, so a module that reaches an upper layer or rclpy in any way fails here.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.support.paths import REPO_ROOT as ROOT


def test_import_contracts_are_kept() -> None:
    lint_imports = Path(sys.executable).with_name('lint-imports')
    proc = subprocess.run([str(lint_imports), '--config', str(ROOT / '.importlinter'), '--no-cache'],
                          cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'Contracts: 3 kept, 0 broken.' in proc.stdout, proc.stdout


def test_analysis_of_bags_imports_without_rclpy() -> None:
    """Report, bag series and bag reading import in a process where rclpy cannot be imported at all."""
    code = ('import sys\n'
            'class Block:\n'
            '    def find_spec(self, name, path=None, target=None):\n'
            "        if name.split('.')[0] in {'rclpy', 'builtin_interfaces', 'sensor_msgs', 'nav_msgs'}:\n"
            "            raise ImportError('blocked: ' + name)\n"
            'sys.meta_path.insert(0, Block())\n'
            'import jaw_tasks.analysis.report, jaw_tasks.analysis.series, jaw_tasks.bag.reader\n'
            "print('ok')\n")
    proc = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == 'ok', proc.stderr
