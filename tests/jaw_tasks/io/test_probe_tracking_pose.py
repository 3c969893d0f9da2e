"""ArtiSynth pose probes (16 values per knot, ``jawPose.raw``) as body poses: the reference run, units, bad files."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_sim.model import build_model
from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.io.formats import read_tracking
from jaw_tasks.io.recording import TrackingFileError
from tests.support.paths import REFERENCE


def write_pose_probe(path: Path, times_s: np.ndarray, R: np.ndarray, p: np.ndarray, decimals: int = 6) -> Path:
    """A headerless ArtiSynth output probe of 4x4 poses, row by row, as ``%.<decimals>f``."""
    frames = np.zeros((len(times_s), 4, 4))
    frames[:, :3, :3], frames[:, :3, 3], frames[:, 3, 3] = R, p, 1.0
    rows = np.column_stack([times_s, frames.reshape(len(times_s), 16)])
    path.write_text(''.join(' '.join(f'{v:.{decimals}f}' for v in row) + '\n' for row in rows))
    return path


def test_the_recorded_pose_agrees_with_the_incisor_probe_of_the_same_run() -> None:
    """hingeopenchew: jawPose.raw and incisorDisp.raw, both written by ArtiSynth with 2 decimals (mm)."""
    folder = REFERENCE / 'hingeopenchew'
    recording = read_tracking(folder / 'jawPose.raw')
    assert recording.n == 802 and recording.point == 'body_origin' and recording.frame == 'skull'
    np.testing.assert_allclose(recording.times_s[[0, -1]], [0.001, 0.802], rtol=0, atol=1e-12)
    np.testing.assert_allclose(recording.R @ recording.R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), (802, 3, 3)),
                               atol=1e-12)
    assert (np.linalg.det(recording.R) > 0).all()
    model = build_model()
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    from_pose = np.einsum('kij,j->ki', recording.R, incisor_b) + recording.p_m - incisor_b
    recorded = read_probe_data(folder / 'incisorDisp.raw').at(recording.times_s) * 1e-3
    assert np.linalg.norm(recorded, axis=1).max() > 0.015  # the incisor moves 16 mm: the check is not trivial
    error = np.linalg.norm(from_pose - recorded, axis=1)
    # 2-decimal rotation entries: up to 0.005 rad about each axis at a 64 mm lever, 0.3 mm an axis
    assert error.mean() < 0.3e-3 and error.max() < 0.8e-3, (error.mean(), error.max())


def test_a_written_pose_probe_reads_back_its_rotations_and_translations(tmp_path: Path) -> None:
    times = np.arange(5) * 0.01
    R = Rotation.from_rotvec(np.outer(np.linspace(0.0, 0.3, 5), [0.2, -0.9, 0.4])).as_matrix()
    p_mm = np.outer(np.linspace(0.0, 1.0, 5), [1.5, -20.0, 7.25])
    recording = read_tracking(write_pose_probe(tmp_path / 'pose.raw', times, R, p_mm), probe_rate_hz=None)
    np.testing.assert_allclose(recording.times_s, times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(recording.R, R, atol=2e-6)  # 6 decimals
    np.testing.assert_allclose(recording.p_m, p_mm * 1e-3, rtol=0, atol=1e-9)
    in_m = read_tracking(tmp_path / 'pose.raw', length_unit='m')
    np.testing.assert_allclose(in_m.p_m, p_mm, rtol=0, atol=1e-6)
    resampled = read_tracking(tmp_path / 'pose.raw', probe_rate_hz=200.0)
    assert resampled.n == 9
    np.testing.assert_allclose(resampled.p_m[1], (p_mm[0] + p_mm[1]) / 2 * 1e-3, rtol=0, atol=1e-9)


@pytest.mark.parametrize(('case', 'message'), [
    ('last_row', r'sample 2: the last row of a 4x4 pose is 0 0 0 1'),
    ('stretched', r'sample 3: the 3x3 block is 0\.1 \(largest element\) from the nearest rotation'),
    ('reflected', r'sample 0: the 3x3 block is 2 \(largest element\) from the nearest rotation'),
    ('orientation_probe', 'a pose probe .* holds its orientation'),
    ('point', "point 'lower_incisor' cannot apply"),
])
def test_malformed_pose_probes_are_refused_naming_the_sample(tmp_path: Path, case: str, message: str) -> None:
    times, R, p = np.arange(4) * 0.01, np.broadcast_to(np.eye(3), (4, 3, 3)).copy(), np.zeros((4, 3))
    options: dict[str, object] = {}
    if case == 'stretched':
        R[3] *= 1.1
    elif case == 'reflected':
        R[:] = np.diag([1.0, 1.0, -1.0])
    elif case == 'orientation_probe':
        options['orientation_probe'] = tmp_path / 'rot.txt'
    elif case == 'point':
        options['point'] = 'lower_incisor'
    path = write_pose_probe(tmp_path / 'pose.raw', times, R, p)
    if case == 'last_row':
        lines = path.read_text().splitlines()
        lines[2] = lines[2].rsplit(' ', 1)[0] + ' 0.5'
        path.write_text('\n'.join(lines) + '\n')
    with pytest.raises(TrackingFileError, match=message):
        read_tracking(path, **options)
