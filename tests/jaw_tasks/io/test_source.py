"""jaw_tasks.io.source: gaps bridged in lock-step and refused past max_gap_s; the displacement reading of a point."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_sim.model import build_model
from jaw_tasks.core.postures import posture
from jaw_tasks.io.recording import TrackingFileError
from jaw_tasks.io.source import RecordedSource
from tests.support.mocap_file_cases import write_dropout_csv
from tests.support.paths import REPO_ROOT

SYDNEY = REPO_ROOT / 'jaw_sim' / 'data' / 'reference' / 'sydney'


def test_ten_dropouts_in_a_row_are_one_gap_bridged_in_lock_step(tmp_path) -> None:
    """The sample after the gap goes out with the gap's first dropout (lock-step), never before in real time."""
    path, times_s, missing = write_dropout_csv(tmp_path / 'gap.csv', first_missing=6, n_missing=10)
    source = RecordedSource(path, build_model())
    assert source.gaps == 1 and source.longest_gap_s == pytest.approx(times_s[16] - times_s[5], abs=1e-9)
    first_dropout_ns = round((times_s[6] - times_s[0]) * 1e9)
    lock_step = list(source.due(first_dropout_ns, through_gaps=True))
    assert [r[1] is None for r in lock_step] == [False] * 6 + [True] * 10 + [False]
    assert lock_step[-1][0] == round((times_s[16] - times_s[0]) * 1e9) and source.dropouts == 10 and source.sent == 7
    real_time = RecordedSource(path, build_model())
    assert len(list(real_time.due(first_dropout_ns))) == 7  # up to the first dropout, nothing from after the gap
    with pytest.raises(TrackingFileError, match=r'gap\.csv: 10 dropouts in a row: no pose from t = 0\.075 s to '
                                                r't = 0\.240 s, a gap of 0\.165 s, longer than max_gap_s = 0\.1 s'):
        RecordedSource(path, build_model(), max_gap_s=0.1)
    with pytest.raises(TrackingFileError, match='max_gap_s = 0: must be > 0 s'):
        RecordedSource(path, build_model(), max_gap_s=0.0)
    assert len(missing) == 10


def test_nan_quaternions_are_dropouts_in_the_same_gap(tmp_path) -> None:
    """Positions present, quaternion NaN in 10 rows: the same gap as 10 empty rows."""
    path, times_s, _ = write_dropout_csv(tmp_path / 'full.csv', first_missing=0, n_missing=0)
    lines = path.read_text().splitlines()
    header = lines.index(next(line for line in lines if line.startswith('time_s')))
    q = [lines[header].split(',').index(c) for c in ('qx', 'qy', 'qz', 'qw')]
    for row in range(header + 1 + 6, header + 1 + 16):
        fields = lines[row].split(',')
        for j in q:
            fields[j] = 'nan'
        lines[row] = ','.join(fields)
    (tmp_path / 'nan_q.csv').write_text('\n'.join(lines) + '\n')
    source = RecordedSource(tmp_path / 'nan_q.csv', build_model())
    assert source.gaps == 1 and source.longest_gap_s == pytest.approx(times_s[16] - times_s[5], abs=1e-9)
    assert source.poses.dropout.nonzero()[0].tolist() == list(range(6, 16))


def test_dropouts_at_the_end_come_with_the_last_pose(tmp_path) -> None:
    path, times_s, _ = write_dropout_csv(tmp_path / 'tail.csv', first_missing=20, n_missing=5, n=25)
    source = RecordedSource(path, build_model())
    assert source.last_stamp_ns == round((times_s[19] - times_s[0]) * 1e9)  # the last sample with a pose
    assert len(list(source.due(source.last_stamp_ns))) == len(times_s) and source.done and source.dropouts == 5


def test_sydney_probes_read_as_displacements_of_the_right_condyle() -> None:
    """From IP: the first sample is the IP pose exactly; every sample puts the condyle at IP plus the probe's
    displacement and turns the jaw about it by the probe's axis-angle (independent formula, raw files)."""
    model = build_model()
    source = RecordedSource(SYDNEY / 'poseProbe.art', model, displacement_of='right_condyle')
    positions = np.loadtxt(SYDNEY / 'jawPosition.txt', skiprows=2)
    axis_angles = np.loadtxt(SYDNEY / 'jawAxisangle.txt', skiprows=2)
    n = source.recording.n
    np.testing.assert_allclose(source.poses.times_s, positions[:n, 0], rtol=0, atol=1e-12)  # shared knots
    ip = posture('IP')
    np.testing.assert_array_equal(source.poses.R[0], ip.R)
    np.testing.assert_array_equal(source.poses.p_m[0], ip.p_m)
    b_condyle = model.body_points_m[model.point_index('right_condyle')]
    b_incisor = model.body_points_m[model.point_index('lower_incisor')]
    axes = axis_angles[:n, 1:4] / np.linalg.norm(axis_angles[:n, 1:4], axis=1, keepdims=True)
    Q = Rotation.from_rotvec(axes * axis_angles[:n, 4:5]).as_matrix()
    d_m = positions[:n, 1:4] * 1e-3
    condyle = np.einsum('nij,j->ni', source.poses.R, b_condyle) + source.poses.p_m
    incisor = np.einsum('nij,j->ni', source.poses.R, b_incisor) + source.poses.p_m
    np.testing.assert_allclose(condyle, ip.point_m(b_condyle) + d_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(incisor, ip.point_m(b_condyle) + d_m + np.einsum('nij,j->ni', Q, b_incisor - b_condyle),
                               rtol=0, atol=1e-9)
    peak = int(np.argmax(axis_angles[:n, 4]))
    shift_mm = 1e3 * np.linalg.norm(condyle[peak] - ip.point_m(b_condyle))
    assert shift_mm == pytest.approx(np.linalg.norm(positions[peak, 1:4]), rel=1e-9)
    as_origin = RecordedSource(SYDNEY / 'poseProbe.art', model)  # the same values read as the body origin's
    origin_condyle = np.einsum('nij,j->ni', as_origin.poses.R, b_condyle) + as_origin.poses.p_m
    origin_shift_mm = 1e3 * np.linalg.norm(origin_condyle[peak] - ip.point_m(b_condyle))
    print(f'right condyle from IP at the {np.degrees(axis_angles[peak, 4]):.1f} deg peak: {shift_mm:.2f} mm read as '
          f'its displacement, {origin_shift_mm:.2f} mm read as the body origin\'s')
    assert origin_shift_mm > 3 * shift_mm  # the rotation about the far origin swings the condyle


def test_displacement_reading_refusals(tmp_path) -> None:
    model = build_model()
    with pytest.raises(TrackingFileError, match="point 'lower_incisor' and displacement_of 'right_condyle': give one"):
        RecordedSource(SYDNEY / 'poseProbe.art', model, point='lower_incisor', displacement_of='right_condyle')
    path, _, _ = write_dropout_csv(tmp_path / 'x.csv', first_missing=3, n_missing=1, markers_only=True)
    with pytest.raises(TrackingFileError, match='displacement reading applies to pose files'):
        RecordedSource(path, model, displacement_of='right_condyle')
