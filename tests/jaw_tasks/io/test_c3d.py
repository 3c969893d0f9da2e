"""jaw_tasks.io.c3d: a C3D file written by ezc3d itself read with units and invisible markers, and written back."""
from __future__ import annotations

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
