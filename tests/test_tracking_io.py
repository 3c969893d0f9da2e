"""Tracking-file readers and writers: C3D (a file written by ezc3d itself), TRC and CSV written here
by hand; units and frames checked numerically; malformed files refused with the missing thing named."""
from __future__ import annotations

import ezc3d
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_tasks.io.c3d import read_c3d, write_c3d
from jaw_tasks.io.csv_tracking import read_csv_tracking, write_csv_tracking
from jaw_tasks.io.recording import TrackingFileError, TrackingRecording
from jaw_tasks.io.trc import read_trc, write_trc

RNG = np.random.default_rng(13)
N, K = 7, 3
TIMES = np.arange(N) / 100.0
MARKERS_MM = RNG.uniform(-90.0, 90.0, (N, K, 3))


def _ezc3d_file(path, units='mm', residual_invalid=(2, 1)):
    c3d = ezc3d.c3d()
    c3d['parameters']['POINT']['RATE']['value'] = [100.0]
    c3d['parameters']['POINT']['LABELS']['value'] = ('M1', 'M2', 'M3')
    c3d['parameters']['POINT']['UNITS']['value'] = [units] if units else []
    points = np.ones((4, K, N))
    points[:3] = MARKERS_MM.transpose(2, 1, 0)
    c3d['data']['points'] = points
    if residual_invalid:
        frame, marker = residual_invalid
        c3d['data']['meta_points'] = {'residuals': np.zeros((1, K, N)), 'camera_masks': np.zeros((7, K, N), bool)}
        c3d['data']['meta_points']['residuals'][0, marker, frame] = -1.0
    c3d.write(str(path))


def test_c3d_from_ezc3d_units_and_invisible_markers(tmp_path):
    path = tmp_path / 'ezc3d.c3d'
    _ezc3d_file(path)
    rec = read_c3d(path)
    assert rec.marker_names == ('M1', 'M2', 'M3') and rec.frame == 'skull'
    np.testing.assert_allclose(rec.times_s, TIMES, atol=1e-12)
    expected = MARKERS_MM * 1e-3
    expected[2, 1] = np.nan  # negative residual: not seen
    np.testing.assert_allclose(rec.markers_m, expected, rtol=1e-6)  # C3D stores float32
    assert np.isnan(rec.markers_m[2, 1]).all() and np.isfinite(rec.markers_m[2, 0]).all()
    _ezc3d_file(tmp_path / 'metres.c3d', units='m', residual_invalid=())
    np.testing.assert_allclose(read_c3d(tmp_path / 'metres.c3d').markers_m, MARKERS_MM, rtol=1e-6)


def test_c3d_refuses_unknown_or_missing_units(tmp_path):
    _ezc3d_file(tmp_path / 'none.c3d', units='', residual_invalid=())
    with pytest.raises(TrackingFileError, match='POINT:UNITS is empty'):
        read_c3d(tmp_path / 'none.c3d')
    in_cm = read_c3d(tmp_path / 'none.c3d', length_unit='cm')
    np.testing.assert_allclose(in_cm.markers_m, MARKERS_MM * 1e-2, rtol=1e-6)
    _ezc3d_file(tmp_path / 'inch.c3d', units='in', residual_invalid=())
    with pytest.raises(TrackingFileError, match="unknown length unit 'in'"):
        read_c3d(tmp_path / 'inch.c3d')
    (tmp_path / 'junk.c3d').write_bytes(b'\x02\x50' + b'\x00' * 100)
    with pytest.raises(TrackingFileError, match=r'junk\.c3d'):
        read_c3d(tmp_path / 'junk.c3d')


def test_c3d_writer_read_back_by_ezc3d(tmp_path):
    markers = MARKERS_MM * 1e-3
    markers[3, 2] = np.nan
    body = RNG.normal(size=(K, 3)) * 0.01
    rec = TrackingRecording(TIMES + 0.5, frame='skull', marker_names=('a', 'b', 'c'), markers_m=markers,
                            marker_body_m=body)
    write_c3d(rec, tmp_path / 'w.c3d')
    raw = ezc3d.c3d(str(tmp_path / 'w.c3d'))
    assert raw['parameters']['POINT']['UNITS']['value'] == ['mm']
    assert raw['header']['points']['first_frame'] == 50
    np.testing.assert_allclose(raw['data']['points'][:3, 0, :].T, MARKERS_MM[:, 0], rtol=1e-6)
    back = read_c3d(tmp_path / 'w.c3d')
    np.testing.assert_allclose(back.times_s, rec.times_s, atol=1e-12)
    np.testing.assert_allclose(back.markers_m, markers, rtol=1e-6)
    np.testing.assert_allclose(back.marker_body_m, body, rtol=1e-6)  # C3D parameters are float32
    with pytest.raises(TrackingFileError, match='uniform'):
        write_c3d(TrackingRecording(np.array([0, 0.01, 0.03]), marker_names=('a',), markers_m=np.zeros((3, 1, 3))),
                  tmp_path / 'x.c3d')


TRC = """PathFileType\t4\t(X/Y/Z)\tjaw.trc
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames
60\t60\t3\t2\t{units}\t60\t1\t3
Frame#\tTime\tINC\t\t\tCON\t\t
\t\tX1\tY1\tZ1\tX2\tY2\tZ2

1\t0.0\t1.0\t2.0\t3.0\t4.0\t5.0\t6.0
2\t0.016667\t1.5\t2.5\t3.5\t\t\t
3\t0.033333\t2.0\t3.0\t4.0\t7.0\t8.0\t9.0
"""


def test_trc_hand_written_units_and_gaps(tmp_path):
    (tmp_path / 'jaw.trc').write_text(TRC.format(units='mm'))
    rec = read_trc(tmp_path / 'jaw.trc')
    assert rec.marker_names == ('INC', 'CON')
    np.testing.assert_allclose(rec.times_s, [0.0, 0.016667, 0.033333])
    np.testing.assert_allclose(rec.marker('INC')[1], [1.5e-3, 2.5e-3, 3.5e-3])
    assert np.isnan(rec.marker('CON')[1]).all()
    np.testing.assert_allclose(rec.marker('CON')[2], [7e-3, 8e-3, 9e-3])
    (tmp_path / 'm.trc').write_text(TRC.format(units='m'))
    np.testing.assert_allclose(read_trc(tmp_path / 'm.trc').marker('CON')[0], [4.0, 5.0, 6.0])
    write_trc(rec, tmp_path / 'back.trc', length_unit='cm')
    back = read_trc(tmp_path / 'back.trc')
    np.testing.assert_allclose(back.markers_m, rec.markers_m, rtol=1e-12)
    assert (tmp_path / 'back.trc').read_text().splitlines()[2].split('\t')[4] == 'cm'


@pytest.mark.parametrize('edit, message', [
    (lambda s: s.replace('\tmm\t', '\tfurlong\t'), "unknown length unit 'furlong'"),
    (lambda s: s.replace('PathFileType', 'Path'), 'not a TRC file'),
    (lambda s: s.replace('Units\t', 'Unit\t'), 'lacks header field'),
    (lambda s: s.rsplit('\n3\t', 1)[0] + '\n', 'truncated: 2 data rows, NumFrames says 3'),
    (lambda s: s.replace('\t4.0\t5.0\t6.0', '\tnan\tnan\tnan').replace('\t7.0\t8.0\t9.0', '\t\t\t'),
     r"marker column\(s\) \['CON'\] are empty"),
    (lambda s: s.replace('1.5\t', 'x1.5\t'), "'x1.5' is not a number"),
    (lambda s: s.replace('\t0.016667\t', '\t\t'), 'Time is missing'),
])
def test_trc_malformed(tmp_path, edit, message):
    (tmp_path / 'bad.trc').write_text(edit(TRC.format(units='mm')))
    with pytest.raises(TrackingFileError, match=message):
        read_trc(tmp_path / 'bad.trc')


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
    ('time,x_mm,y_mm,z_mm,qx,qy,qz,qw', ['0,1,2,3,0,0,0,1'], '# point: body_origin\n', 'has no unit'),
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
