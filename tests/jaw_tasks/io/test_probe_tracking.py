"""ArtiSynth position + axis-angle probes read as jaw poses: the reference recordings, units, sampling, bad files."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_tasks.io.formats import format_of, read_tracking, write_tracking
from jaw_tasks.io.probe_tracking import probe_point, read_probe_tracking
from jaw_tasks.io.recording import TrackingFileError
from tests.support.paths import REFERENCE


def write_probe(path: Path, rows: list[list[float]], start_s: float = 0.0, stop_s: float = 1.0,
                interpolation: str = 'Linear') -> Path:
    """An ArtiSynth probe data file: header ``start stop scale``, ``<interp> <n> explicit``, rows ``t v...``."""
    width = len(rows[0]) - 1
    lines = [f'{start_s} {stop_s} 1.0', f'{interpolation} {width} explicit', *(' '.join(map(repr, r)) for r in rows)]
    path.write_text('\n'.join(lines) + '\n')
    return path


def write_definition(path: Path, probes: list[tuple[str, str]]) -> Path:
    """A .art file of NumericInputProbes, each ``(property path, attached file)``."""
    body = ''.join(f'  NumericInputProbe\n  [ name="p{i}"\n    stopTime=1.0\n    attachedFile="{file}"\n'
                   f'    props=\n    [\n      {prop}\n    ]\n  ]\n' for i, (prop, file) in enumerate(probes))
    path.write_text(f'[\n{body}]\n')
    return path


def rotation_about_x(angle_rad: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    R = np.zeros((len(angle_rad), 3, 3))
    R[:, 0, 0] = 1.0
    R[:, 1, 1], R[:, 1, 2], R[:, 2, 1], R[:, 2, 2] = c, -s, s, c
    return R


def test_the_sydney_recording_by_its_definition_file() -> None:
    """poseProbe.art: jaw:position (body origin, mm), jaw:orientation (axis (1, 0, 0), angle in rad) up to 15 s."""
    recording = read_tracking(REFERENCE / 'sydney/poseProbe.art')
    raw_p = np.loadtxt(REFERENCE / 'sydney/jawPosition.txt', skiprows=2)
    raw_r = np.loadtxt(REFERENCE / 'sydney/jawAxisangle.txt', skiprows=2)
    active = raw_p[:, 0] <= 15.0 + 1e-9  # the probes' stopTime in the .art (the orientation file runs to 15.106 s)
    assert recording.point == 'body_origin' and recording.frame == 'skull' and recording.has_pose
    assert recording.n == int(active.sum()) == 1009 and 66.0 < recording.rate_hz < 67.5
    np.testing.assert_array_equal(recording.times_s, raw_p[active, 0])
    np.testing.assert_allclose(recording.p_m, raw_p[active, 1:] * 1e-3, rtol=0, atol=1e-15)
    assert (raw_r[active, 1:4] == [1.0, 0.0, 0.0]).all()
    np.testing.assert_allclose(recording.R, rotation_about_x(raw_r[active, 4]), rtol=0, atol=1e-15)
    assert np.degrees(raw_r[active, 4]).max() == pytest.approx(12.03, abs=0.01)  # the recording opens to 12 deg


def test_a_data_file_with_point_and_orientation_probe_cubic_sampled_at_rate(tmp_path: Path) -> None:
    """The inverse run's cubic incisor target (3 knots), sampled at 100 Hz (default) and 50 Hz."""
    angle = write_probe(tmp_path / 'angle.txt', [[0.0, 1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0, 0.2]],
                        start_s=0.002, stop_s=1.002)
    target = REFERENCE / 'inverse/target_positions.txt'
    recording = read_tracking(target, point='lower_incisor', orientation_probe=angle)
    assert recording.point == 'lower_incisor' and recording.n == 101
    np.testing.assert_allclose(recording.times_s, 0.002 + 0.01 * np.arange(101), atol=1e-12)
    knots = np.array([[0.0, -47.9584, 41.7642], [0.0, -45.042415500000004, 22.489323842734265]]) * 1e-3
    np.testing.assert_allclose(recording.p_m[[0, 50, 100]], knots[[0, 1, 0]], atol=1e-15)
    # ArtiSynth's cubic at a quarter (t = 0.252 s): chord-slope Hermite, 0.5 (v0 + v1) + 0.125 (v1 - v0) by hand
    np.testing.assert_allclose(recording.p_m[25], 0.5 * knots.sum(0) + 0.125 * (knots[1] - knots[0]), atol=1e-15)
    np.testing.assert_allclose(recording.R[50], rotation_about_x(np.array([0.1]))[0], atol=1e-15)  # linear angle
    assert read_tracking(target, point='lower_incisor', orientation_probe=angle, probe_rate_hz=50.0).n == 51


def test_units_are_options(tmp_path: Path) -> None:
    pos = write_probe(tmp_path / 'pos.txt', [[0.0, 0.01, 0.02, 0.03], [0.5, 0.01, 0.02, 0.04]])
    rot = write_probe(tmp_path / 'rot.txt', [[0.0, 0.0, 0.0, 2.0, 0.0], [0.5, 0.0, 0.0, 2.0, 10.0]])
    recording = read_tracking(pos, point='body_origin', orientation_probe=rot, length_unit='m', angle_unit='deg')
    np.testing.assert_allclose(recording.p_m[-1], [0.01, 0.02, 0.04], atol=1e-15)
    c, s = np.cos(np.radians(10.0)), np.sin(np.radians(10.0))
    np.testing.assert_allclose(recording.R[-1], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)  # about +z
    with pytest.raises(TrackingFileError, match="unknown length unit 'inch'"):
        read_tracking(pos, point='body_origin', orientation_probe=rot, length_unit='inch')


def test_points_named_by_artisynth_properties() -> None:
    assert probe_point('models/jawmodel/rigidBodies/jaw:position') == 'body_origin'
    assert probe_point('controllers/trackingController/targetPoints/lowerincisor_ref:targetPosition') == 'lower_incisor'
    assert probe_point('models/jawmodel/frameMarkers/rtmj:position') == 'right_condyle'
    assert probe_point('models/jawmodel/frameMarkers/lowerincisor:displacement') is None
    with pytest.raises(TrackingFileError, match="rigid body 'hyoid'"):
        probe_point('models/jawmodel/rigidBodies/hyoid:position')
    assert format_of('a.art') == format_of('b.txt') == format_of('c.raw') == 'probe'


@pytest.mark.parametrize(('case', 'message'), [
    ('no_point', 'does not say which body point'),
    ('no_orientation', 'positions alone give no jaw orientation; give orientation_probe'),
    ('three_values', 'an axis-angle orientation probe has 4 values per knot'),
    ('position_width', 'a position probe has 3 values per knot'),
    ('zero_axis', 'zero rotation axis with a non-zero angle at sample 1'),
    ('never_together', 'never active together'),
    ('truncated', r'pos.txt:5: expected a time and 3 values, got 3 numbers'),
    ('position_only_art', 'needs exactly one active input probe of rigidBodies/jaw:orientation'),
    ('two_positions_art', 'needs exactly one active input probe of a jaw position'),
    ('write', 'jaw_lab writes'),
])
def test_malformed_probes_are_refused_naming_what_is_missing(tmp_path: Path, case: str, message: str) -> None:
    pos = write_probe(tmp_path / 'pos.txt', [[0.0, 0.0, 0.0, 0.0], [0.5, 1.0, 0.0, 0.0]])
    rot = write_probe(tmp_path / 'rot.txt', [[0.0, 1.0, 0.0, 0.0, 0.0], [0.5, 1.0, 0.0, 0.0, 0.1]])
    options = {'point': 'body_origin', 'orientation_probe': rot}
    path = pos
    if case == 'no_point':
        options.pop('point')
    elif case == 'no_orientation':
        options.pop('orientation_probe')
    elif case == 'three_values':
        options['orientation_probe'] = write_probe(tmp_path / 'rv.txt', [[0.0, 0.0, 0.0, 0.0], [0.5, 0.1, 0.0, 0.0]])
    elif case == 'position_width':
        path = rot
    elif case == 'zero_axis':
        options['orientation_probe'] = write_probe(tmp_path / 'z.txt', [[0.0, 1, 0, 0, 0.0], [0.5, 0, 0, 0, 0.1]])
    elif case == 'never_together':
        options['orientation_probe'] = write_probe(tmp_path / 'late.txt', [[0.0, 1, 0, 0, 0.0], [0.5, 1, 0, 0, 0.1]],
                                                   start_s=2.0, stop_s=3.0)
    elif case == 'truncated':
        pos.write_text(pos.read_text() + '0.9 1.0 2.0\n')
    elif case in ('position_only_art', 'two_positions_art'):
        jaw = 'models/jawmodel/rigidBodies/jaw'
        probes = [(f'{jaw}:position', 'pos.txt')]
        probes += [(f'{jaw}:orientation', 'rot.txt'), ('models/jawmodel/frameMarkers/ltmj:position', 'pos.txt')] \
            if case == 'two_positions_art' else []
        path, options = write_definition(tmp_path / 'probes.art', probes), {}
    elif case == 'write':
        recording = read_probe_tracking(pos, **options)
        with pytest.raises(TrackingFileError, match=message):
            write_tracking(recording, tmp_path / 'out.art')
        return
    with pytest.raises(TrackingFileError, match=message):
        read_tracking(path, **options)


def test_a_definition_file_written_by_the_test(tmp_path: Path) -> None:
    """A .art of a lowerincisor marker position and the jaw orientation: the point comes from the property."""
    write_probe(tmp_path / 'inc.txt', [[0.0, 0.0, -47.9584, 41.7642], [0.5, 0.0, -47.9584, 40.0]])
    write_probe(tmp_path / 'rot.txt', [[0.0, 1.0, 0.0, 0.0, 0.0], [0.5, 1.0, 0.0, 0.0, 0.02]])
    art = write_definition(tmp_path / 'probes.art', [('models/jawmodel/frameMarkers/lowerincisor:position', 'inc.txt'),
                                                     ('models/jawmodel/rigidBodies/jaw:orientation', 'rot.txt')])
    recording = read_tracking(art)
    assert recording.point == 'lower_incisor' and recording.n == 2
    np.testing.assert_allclose(recording.p_m[1], [0.0, -47.9584e-3, 40.0e-3], atol=1e-15)
    assert read_tracking(art, point='body_origin').point == 'body_origin'  # the option overrides
    with pytest.raises(TrackingFileError, match='orientation_probe applies to a probe data file'):
        read_tracking(art, orientation_probe=tmp_path / 'rot.txt')
