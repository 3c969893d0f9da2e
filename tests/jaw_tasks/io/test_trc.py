"""jaw_tasks.io.trc: a hand-written TRC file with units and gaps; malformed files refused."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.io.recording import TrackingFileError
from jaw_tasks.io.trc import read_trc, write_trc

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
