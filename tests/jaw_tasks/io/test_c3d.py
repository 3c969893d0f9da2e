"""jaw_tasks.io.c3d: a C3D file written by ezc3d itself read with units and invisible markers, and written back."""
from __future__ import annotations

import struct

import ezc3d
import numpy as np
import pytest

from jaw_tasks.io.c3d import read_c3d, write_c3d
from jaw_tasks.io.recording import TrackingFileError, TrackingRecording
from tests.support.tracking_io_cases import MARKERS_MM, RNG, TIMES, K, N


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


def _with_header_last_frame(path, last_frame):
    """The ezc3d file with its header's last frame (word 5, Intel order) changed: a header that claims more."""
    data = bytearray(path.read_bytes())
    struct.pack_into('<H', data, 8, last_frame)
    path.write_bytes(bytes(data))


def test_c3d_refuses_a_file_holding_fewer_or_more_frames_than_its_header_declares(tmp_path):
    """Issue 25 item 5: what was read and what was declared are both named; nothing is streamed in part."""
    path = tmp_path / 'full.c3d'
    _ezc3d_file(path, residual_invalid=())
    assert read_c3d(path).n == N
    data = path.read_bytes()
    frame_bytes = 4 * K * 4  # float32 x, y, z, residual per marker
    data_start = 512 * (ezc3d.c3d(str(path))['parameters']['POINT']['DATA_START']['value'][0] - 1)
    complete = 2
    (tmp_path / 'cut.c3d').write_bytes(data[:data_start + complete * frame_bytes + frame_bytes // 2])
    assert ezc3d.c3d(str(tmp_path / 'cut.c3d'))['data']['points'].shape[2] == complete  # ezc3d reads what is there
    with pytest.raises(TrackingFileError, match=f'cut.c3d: the header declares {N} frames, the file holds '
                                                f'{complete} complete frames'):
        read_c3d(tmp_path / 'cut.c3d')
    _with_header_last_frame(path, N + 1)
    with pytest.raises(TrackingFileError, match=f'declares {N + 1} frames, the file holds {N} complete frames'):
        read_c3d(path)


def test_c3d_marker_exactly_at_the_origin_is_not_seen(tmp_path):
    """(0, 0, 0) with residual 0 is how many systems write a lost marker (and ezc3d's padding): NaN, never data."""
    path = tmp_path / 'zero.c3d'
    _ezc3d_file(path, residual_invalid=())
    c3d = ezc3d.c3d(str(path))
    points = c3d['data']['points']
    points[:3, 0, 1] = 0.0
    c3d['data']['points'] = points
    c3d.write(str(path))
    rec = read_c3d(path)
    assert np.isnan(rec.markers_m[1, 0]).all()
    np.testing.assert_allclose(rec.markers_m[1, 1:], MARKERS_MM[1, 1:] * 1e-3, rtol=1e-6)
