"""jaw_sim.numba_cache: the kernels' cache folder changes with any kernel's source, and only then."""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numba

from jaw_sim.numba_cache import KERNEL_PACKAGES, cache_folder, kernel_source_digest
from tests.support.paths import REPO_ROOT


def _copy_of_the_packages(tmp_path: Path) -> Path:
    for package in KERNEL_PACKAGES:
        shutil.copytree(REPO_ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns('__pycache__', 'data'))
    return tmp_path


def test_an_edit_to_a_kernel_module_changes_the_folder_and_other_edits_do_not(tmp_path: Path) -> None:
    root = _copy_of_the_packages(tmp_path)
    before = kernel_source_digest(root)
    assert before == kernel_source_digest(REPO_ROOT)  # the path below the root and the text, nothing else
    not_a_kernel = root / 'jaw_tasks' / 'core' / 'tasks.py'
    not_a_kernel.write_text(not_a_kernel.read_text() + '\n# a comment\n')
    assert kernel_source_digest(root) == before
    kernels = root / 'jaw_sim' / 'kernels.py'
    kernels.write_text(kernels.read_text().replace('1e-16', '1e-15', 1) + '\n')
    assert kernel_source_digest(root) != before


def test_the_folder_honours_numba_cache_dir_and_xdg(tmp_path: Path) -> None:
    digest = kernel_source_digest(REPO_ROOT)
    assert cache_folder(REPO_ROOT, {'NUMBA_CACHE_DIR': str(tmp_path)}) == tmp_path / f'jaw_lab-{digest}'
    assert cache_folder(REPO_ROOT, {'XDG_CACHE_HOME': str(tmp_path)}) == tmp_path / 'numba' / f'jaw_lab-{digest}'
    (tmp_path / 'a_file').write_text('')  # a cache home that cannot hold a folder: the temporary folder
    fallback = Path(tempfile.gettempdir()) / 'numba' / f'jaw_lab-{digest}'
    assert cache_folder(REPO_ROOT, {'XDG_CACHE_HOME': str(tmp_path / 'a_file')}) == fallback


def test_importing_the_kernels_points_numba_at_the_folder() -> None:
    import jaw_sim.kernels  # noqa: F401 (sets the folder before its first kernel)

    assert Path(numba.config.CACHE_DIR).name == f'jaw_lab-{kernel_source_digest(REPO_ROOT)}'
