"""The report's 3D replay: its numbers against the recorded run, and the page in headless Chromium.

The numbers: the muscle rods' lengths are the recorded muscle lengths, the bite arrow is the recorded
bite force along the plane normal with its tail on the plane, the paths are the recorded incisor.
The page (``tests/support/replay3d/shoot.mjs``, npm ``playwright-core`` driving Debian's
``/usr/bin/chromium``, every request that would leave the file refused and listed): it loads with no
error and no request, the canvas is not blank, the frames at the start and the end of a movement
differ around the incisor (where the jaw moved) and not in the corners, the slider selects a frame
and play runs to the last one. Skipped only when npm or Chromium is not installed (.ci/run installs
Chromium).
"""
from __future__ import annotations

import json
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from jaw_sim.model import BITE_PLANES, ModelConfig, build_model
from jaw_tasks.analysis.replay3d import (
    MAX_FRAMES,
    frame_rows,
    model_for,
    replay_data,
    replay_section,
)
from jaw_tasks.core.errors import TaskError
from tests.support.npm_packages import NPM, installed_copy
from tests.support.paths import REPO_ROOT
from tests.support.report_cases import LibraryRun

CHROMIUM = shutil.which('chromium') or '/usr/bin/chromium'
DRIVER = REPO_ROOT / 'tests' / 'support' / 'replay3d'
#: The page's background, 0.97 grey (replay3d.js).
BACKGROUND = 0.97
#: Half-width (px) of the box around the incisor where the jaw's movement must show.
INCISOR_BOX_PX = 20


def test_frame_rows_keep_the_ends_and_the_budget() -> None:
    assert frame_rows(5).tolist() == [0, 1, 2, 3, 4]
    rows = frame_rows(1000, 150)
    assert len(rows) == 150 and rows[0] == 0 and rows[-1] == 999 and (np.diff(rows) > 0).all()
    with pytest.raises(ValueError, match='max_frames'):
        frame_rows(10, 1)


def test_muscle_rods_have_the_recorded_lengths(runs: dict[str, LibraryRun]) -> None:
    series = runs['open_to_close'].series
    data = replay_data(series)
    rows = frame_rows(series.n, MAX_FRAMES)
    lengths = np.linalg.norm(np.array(data['muscle_jaw_m']) - np.array(data['muscle_fixed_m'])[None], axis=2)
    np.testing.assert_allclose(lengths, series['muscle_length_m'][rows], atol=2e-6)  # coordinates rounded to 1 µm
    activation = np.array(data['muscle_activation'])
    assert activation.shape == (len(rows), len(series.line_names)) and activation.max() > 0.05
    np.testing.assert_allclose(data['incisor_m'], series['incisor_m'][rows], atol=1e-6)
    np.testing.assert_allclose(data['target_incisor_m'], series['target_incisor_m'][rows], atol=1e-6)
    np.testing.assert_allclose(data['t_s'], series['t_s'][rows], atol=1e-6)
    assert data['bite_plane'] is None


def test_bite_arrow_is_the_recorded_force_on_the_plane(runs: dict[str, LibraryRun]) -> None:
    series = runs['clench_dev15'].series
    data = replay_data(series)
    rows = frame_rows(series.n, MAX_FRAMES)
    k = series.constraint_names.index('RBITE')
    force = np.array(data['force_N'])[:, k]
    recorded = series['constraint_force_N'][rows, k]
    np.testing.assert_allclose(np.linalg.norm(force, axis=1), np.abs(recorded), atol=2e-3)
    assert recorded[-1] > 100.0  # the clench holds its target on the plane
    normal, point = np.array(data['bite_plane']['normal']), np.array(data['bite_plane']['point_m'])
    np.testing.assert_allclose(force[-1] / np.linalg.norm(force[-1]), normal, atol=1e-5)  # forces rounded to 1 mN
    points = np.array(data['force_point_m'])[:, k]
    assert np.abs((points - point) @ normal).max() < 1e-4  # the bite point stays on the plane (m)


def test_a_run_of_another_model_is_refused_by_name(runs: dict[str, LibraryRun]) -> None:
    series = runs['open_to_close'].series
    assert 'LBITE' in BITE_PLANES
    for other in (replace(series, constraint_names=('RTMJ', 'RPOST', 'LBITE')),  # a hemi model has no LBITE
                  replace(series, line_names=series.line_names[:-1])):
        with pytest.raises(TaskError, match=r'recorded muscles .* and constraints .* are not those of any model'
                           if other.constraint_names == series.constraint_names else 'fit no model'):
            model_for(other)


def test_the_masseter_option_is_the_recorded_one(runs: dict[str, LibraryRun]) -> None:
    series = runs['open_to_close'].series
    separate = build_model(ModelConfig(rmy='separate_parts'))
    assert separate.activation_names != series.activation_names
    other = replace(series, activation_names=separate.activation_names)
    assert model_for(other).config.rmy == 'separate_parts'
    assert model_for(series).config.rmy == 'both_parts'


def test_report_embeds_one_replay_per_run(report, runs: dict[str, LibraryRun]) -> None:
    page = report.html.read_text(encoding='utf-8')
    assert page.count('class="jaw-replay"') == len(runs)
    assert page.count('id="jaw-three-js"') == 1


@pytest.fixture(scope='module')
def driver(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of tests/support/replay3d with playwright-core installed; the driver script."""
    if NPM is None or not Path(CHROMIUM).exists():
        pytest.skip('the browser check needs npm and Chromium (apt-get install nodejs npm chromium)')
    return installed_copy(DRIVER, 'shoot.mjs', tmp_path_factory.mktemp('replay3d'))


@pytest.fixture(scope='module')
def browsed(driver: Path, runs: dict[str, LibraryRun], tmp_path_factory: pytest.TempPathFactory) -> dict:
    """What the driver saw on a page with both runs' replays."""
    folder = tmp_path_factory.mktemp('replay3d_page')
    page = folder / 'page.html'
    page.write_text('<!DOCTYPE html><html><head><meta charset="utf-8"></head><body>'
                    + replay_section({name: r.series for name, r in runs.items()}) + '</body></html>', encoding='utf-8')
    done = subprocess.run([shutil.which('node') or 'node', str(driver), str(page), str(folder), CHROMIUM],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_page_loads_offline_without_errors(browsed: dict, runs: dict[str, LibraryRun]) -> None:
    assert browsed['requests'] == [] and browsed['errors'] == []
    assert set(browsed['runs']) == set(runs)


def test_canvas_is_not_blank(browsed: dict) -> None:
    for info in browsed['runs'].values():
        for shot in info['shots'].values():
            rgb = imread(shot['png'])[..., :3]
            drawn = np.abs(rgb - BACKGROUND).max(axis=2) > 0.02
            assert drawn.mean() > 0.2, shot['png']
            assert len(np.unique((rgb * 255).round().reshape(-1, 3), axis=0)) > 100


def test_frames_differ_where_the_jaw_moved(browsed: dict, runs: dict[str, LibraryRun]) -> None:
    info = browsed['runs']['open_to_close']
    first, last = (info['shots'][str(k)] for k in (0, info['nFrames'] - 1))
    incisor_m = runs['open_to_close'].series['incisor_m']
    moved_m = np.linalg.norm(incisor_m[-1] - incisor_m[0])
    assert moved_m > 5e-3
    a, b = imread(first['png'])[..., :3], imread(last['png'])[..., :3]
    changed = np.abs(a - b).max(axis=2) > 0.05
    for shot in (first, last):
        x, y = round(shot['incisor_px']['x']), round(shot['incisor_px']['y'])
        box = changed[y - INCISOR_BOX_PX:y + INCISOR_BOX_PX, x - INCISOR_BOX_PX:x + INCISOR_BOX_PX]
        assert box.mean() > 0.2, shot['png']
    moved_px = np.hypot(first['incisor_px']['x'] - last['incisor_px']['x'],
                        first['incisor_px']['y'] - last['incisor_px']['y'])
    assert moved_px > 10
    corner = INCISOR_BOX_PX
    for rows, cols in ((slice(None, corner), slice(-corner, None)), (slice(-corner, None), slice(-corner, None))):
        assert not changed[rows, cols].any()  # background far from the model does not change


def test_slider_selects_a_frame_and_play_runs_to_the_end(browsed: dict, runs: dict[str, LibraryRun]) -> None:
    for name, info in browsed['runs'].items():
        last = info['nFrames'] - 1
        t_s = runs[name].series['t_s'][frame_rows(runs[name].series.n)]
        assert info['shots'][str(last)]['frame'] == last
        assert info['shots'][str(last)]['label'] == f't = {t_s[-1]:.3f} s'
        assert info['played_to'] == last


def test_a_non_finite_value_is_refused_naming_the_run(runs: dict[str, LibraryRun]) -> None:
    series = runs['open_to_close'].series
    forces = series['constraint_force_N'].copy()
    forces[0, 0] = np.nan
    broken = replace(series, columns={**series.columns, 'constraint_force_N': forces})
    with pytest.raises(TaskError, match='3D replay of broken: Out of range float values'):
        replay_section({'broken': broken})
