"""jaw_tasks.io.csv_tracking: the documented CSV layouts (quaternion, rotation vector), round trip, errors."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_tasks.io.csv_tracking import read_csv_tracking, write_csv_tracking
from jaw_tasks.io.recording import TrackingFileError, TrackingRecording
from tests.support.tracking_io_cases import MARKERS_MM, RNG, TIMES, N


def _pose_csv(tmp_path, header, rows, meta='# point: lower_incisor\n'):
    path = tmp_path / 'pose.csv'
    path.write_text(meta + header + '\n' + '\n'.join(rows) + '\n')
    return path


def test_csv_quaternion_and_rotation_vector_in_degrees(tmp_path):
    q = Rotation.from_rotvec([0.0, 0.0, 0.2]).as_quat()
    path = _pose_csv(tmp_path, 'time_ms,x_mm,y_mm,z_mm,qx,qy,qz,qw',
                     ['0,1,2,3,0,0,0,1', f'10,4,5,6,{q[0]},{q[1]},{q[2]},{q[3]}', '20,,,,,,,'],
                     meta='# frame: tracker\n# point: lower_incisor\n')
    rec = read_csv_tracking(path)
    assert rec.frame == 'tracker' and rec.point == 'lower_incisor'
    np.testing.assert_allclose(rec.times_s, [0.0, 0.01, 0.02])
    np.testing.assert_allclose(rec.p_m[1], [4e-3, 5e-3, 6e-3])
    np.testing.assert_allclose(rec.R[1], Rotation.from_rotvec([0, 0, 0.2]).as_matrix(), atol=1e-12)
    assert rec.pose_valid().tolist() == [True, True, False]
    deg = _pose_csv(tmp_path, 'time_s,x,y,z,rx_deg,ry_deg,rz_deg', ['0,0.1,0,0,0,90,0'], meta='# point: body_origin\n')
    with pytest.raises(TrackingFileError, match="column 'x' has no unit"):
        read_csv_tracking(deg)
    rec = read_csv_tracking(deg, length_unit='cm')
    np.testing.assert_allclose(rec.p_m[0], [1e-3, 0, 0])
    np.testing.assert_allclose(rec.R[0] @ [1.0, 0, 0], [0, 0, -1.0], atol=1e-12)


@pytest.mark.parametrize('time_column, scale_s', [('t_s', 1.0), ('stamp_ms', 1e-3), ('time_s', 1.0)])
def test_csv_time_column_is_the_one_with_a_time_unit(tmp_path, time_column, scale_s):
    """``t_s`` (issue 23) and any ``<name>_s`` / ``<name>_ms`` column is the time, in its unit."""
    path = _pose_csv(tmp_path, f'x_mm,y_mm,z_mm,qx,qy,qz,qw,{time_column}',
                     ['1,2,3,0,0,0,1,0', '4,5,6,0,0,0,1,15', '7,8,9,0,0,0,1,30'])
    rec = read_csv_tracking(path)
    np.testing.assert_allclose(rec.times_s, np.array([0.0, 15.0, 30.0]) * scale_s, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.p_m[2], [7e-3, 8e-3, 9e-3], rtol=0, atol=1e-15)


def test_csv_round_trip_pose_and_markers(tmp_path):
    R = Rotation.from_rotvec(RNG.normal(size=(N, 3)) * 0.1).as_matrix()
    p = RNG.normal(size=(N, 3)) * 0.05
    p[4] = np.nan
    R[4] = np.nan
    rec = TrackingRecording(TIMES, frame='tracker', marker_names=('s1', 's2', 's3'), markers_m=MARKERS_MM * 1e-3,
                            R=R, p_m=p, point='right_condyle')
    for orientation in ('quaternion', 'rotvec_deg'):
        write_csv_tracking(rec, tmp_path / 'rt.csv', orientation=orientation)
        back = read_csv_tracking(tmp_path / 'rt.csv')
        assert (back.frame, back.point, back.marker_names) == ('tracker', 'right_condyle', ('s1', 's2', 's3'))
        np.testing.assert_allclose(back.p_m, p, atol=1e-15)
        np.testing.assert_allclose(back.R, R, atol=1e-12)
        np.testing.assert_allclose(back.markers_m, rec.markers_m, rtol=1e-14)


@pytest.mark.parametrize('header, rows, meta, message', [
    ('t,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1'], '# point: body_origin\n', 'no time column'),
    ('time,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1'], '# point: body_origin\n',
     "no column name ends in a time unit .* first column is 'time'"),
    ('t_s,time_ms,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,0,1,2,3,0,0,0,1'], '# point: body_origin\n',
     r"2 time columns \['t_s', 'time_ms'\]"),
    ('time_s,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1'], '', 'which body point'),
    ('time_s,x_mm,y_mm,z_mm', ['0,1,2,3'], '# point: body_origin\n', 'no orientation'),
    ('time_s,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1', '0.01,1,2'], '# point: body_origin\n', 'truncated'),
    ('time_s,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,nan,3,0,0,0,1', '0.01,1,,3,0,0,0,1'], '# point: body_origin\n',
     r"\['y_mm'\] are empty or NaN"),
    ('time_s,x_ft,y_ft,z_ft,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1'], '# point: body_origin\n',
     "column 'x_ft': unknown unit 'ft'"),
    ('time_s,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1'], '# point: chin\n', "point 'chin' unknown"),
    ('time_s,x,y,z,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1'], '# point: body_origin\n# length_unit: inch\n', "'inch' unknown"),
    ('time_s,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1', '0,1,2,3,0,0,0,1'], '# point: body_origin\n',
     'increase strictly'),
    ('time_s,foo', ['0,1'], '', 'neither pose columns'),
])
def test_csv_malformed(tmp_path, header, rows, meta, message):
    with pytest.raises(TrackingFileError, match=message):
        read_csv_tracking(_pose_csv(tmp_path, header, rows, meta=meta))
