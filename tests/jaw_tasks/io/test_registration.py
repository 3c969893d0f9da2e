"""jaw_tasks.io.registration: transforms from values and files, marker-coordinate files, static-trial registration."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_tasks.core.postures import posture
from jaw_tasks.core.tracking import RigidTransform, fit_poses
from jaw_tasks.io.recording import TrackingFileError, TrackingRecording
from jaw_tasks.io.registration import (
    read_marker_coordinates,
    read_transform,
    registration_for,
    transform_from_values,
    transform_values,
    write_marker_coordinates,
)
from tests.support.mocap_file_cases import (
    CLUSTER_BODY_M,
    CLUSTER_NAMES,
    HEAD_NAMES,
    HEAD_SKULL_M,
    TRACKER_TO_SKULL,
    static_then_moving,
)


def test_seven_twelve_and_sixteen_values_are_the_same_transform() -> None:
    R, p = TRACKER_TO_SKULL
    quat = Rotation.from_matrix(R).as_quat()
    sixteen = transform_values(TRACKER_TO_SKULL)
    for values in ([*p, *quat], np.hstack([R, p[:, None]]).ravel().tolist(), sixteen):
        got = transform_from_values(values)
        np.testing.assert_allclose(got.R, R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(got.p_m, p, rtol=0, atol=0)
    assert sixteen[12:] == [0.0, 0.0, 0.0, 1.0] and sixteen[3] == p[0]  # row by row, translation in the last column


@pytest.mark.parametrize('values, message', [
    ([0.0] * 6, 'expected 7 values .* got 6'),
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], r'the quaternion \(values 4-7\) is zero'),
    ([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1.1, 0], r'not a rotation \(\|R\^T R - I\|'),
    ([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0], 'det -1.000, must be \\+1'),
    ([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1], 'last row of a 4x4 .* must be 0 0 0 1'),
    ([np.nan] + [0.0] * 6, 'all finite'),
])
def test_a_transform_that_is_not_one_is_refused_by_name(values: list[float], message: str) -> None:
    with pytest.raises(TrackingFileError, match='tracker_to_skull: .*' + message):
        transform_from_values(values)


def test_a_transform_from_values_a_text_file_or_yaml(tmp_path) -> None:
    R, p = TRACKER_TO_SKULL
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = R, p
    text = tmp_path / 'reg.txt'
    text.write_text('\n'.join(' '.join(repr(float(v)) for v in row) for row in matrix) + '\n')
    mapping = tmp_path / 'reg.yaml'
    mapping.write_text(f'tracker_to_skull: {matrix.tolist()}\nnote: measured\n')
    inline = ','.join(repr(float(v)) for v in matrix.ravel())
    for spec in (str(text), str(mapping), inline):
        got = read_transform(spec)
        np.testing.assert_allclose(got.R, R, rtol=0, atol=1e-15)
        np.testing.assert_allclose(got.p_m, p, rtol=0, atol=1e-15)
    (tmp_path / 'other.yaml').write_text('skull: [1, 2]\n')
    with pytest.raises(TrackingFileError, match=r"no key 'tracker_to_skull' \(it has \['skull'\]\)"):
        read_transform(str(tmp_path / 'other.yaml'))
    with pytest.raises(TrackingFileError, match=r"--tracker-to-skull: not a file, and not numbers: 'missing\.yaml'"):
        read_transform('missing.yaml', '--tracker-to-skull')


def test_marker_coordinates_round_trip_in_any_length_unit_and_refusals(tmp_path) -> None:
    for unit in ('mm', 'cm', 'm'):
        path = tmp_path / f'body_{unit}.csv'
        write_marker_coordinates(path, CLUSTER_NAMES, CLUSTER_BODY_M, length_unit=unit, comment='test')
        names, body = read_marker_coordinates(path)
        assert names == CLUSTER_NAMES
        np.testing.assert_allclose(body, CLUSTER_BODY_M, rtol=1e-15, atol=1e-18)
    assert (tmp_path / 'body_mm.csv').read_text().splitlines()[1] == 'marker,x_mm,y_mm,z_mm'
    for text, message in (('marker,x_ft,y_ft,z_ft\na,1,2,3\n', 'header must be marker,x_<u>'),
                          ('marker,x_mm,y_mm,z_mm\na,1,2\n', 'row 2: expected a marker name and 3 finite numbers'),
                          ('marker,x_mm,y_mm,z_mm\na,1,2,x\n', 'row 2: expected'),
                          ('marker,x_mm,y_mm,z_mm\na,1,2,3\na,4,5,6\n', r"marker\(s\) \['a'\] listed twice"),
                          ('marker,x_mm,y_mm,z_mm\n', 'no markers')):
        (tmp_path / 'bad.csv').write_text(text)
        with pytest.raises(TrackingFileError, match=message):
            read_marker_coordinates(tmp_path / 'bad.csv')


def test_static_trial_recovers_a_known_tracker_to_skull_transform_to_1e_6(tmp_path) -> None:
    """Head markers with known skull coordinates: the trial's fit is the transform the markers were made with."""
    recording, truth_R, truth_p = static_then_moving()
    head = tmp_path / 'head.csv'
    write_marker_coordinates(head, HEAD_NAMES, HEAD_SKULL_M)
    registration, report = registration_for(recording, posture('IP'), static_trial_s=1.0,
                                            skull_marker_coordinates=head)
    assert registration is not None and registration.cluster_names == CLUSTER_NAMES
    np.testing.assert_allclose(registration.tracker_to_skull.R, TRACKER_TO_SKULL.R, rtol=0, atol=1e-6)
    np.testing.assert_allclose(registration.tracker_to_skull.p_m, TRACKER_TO_SKULL.p_m, rtol=0, atol=1e-6)
    np.testing.assert_allclose(registration.cluster_body_m, CLUSTER_BODY_M, rtol=0, atol=1e-6)
    assert report.method == 'static_trial' and report.frames == int((recording.times_s < 1.0).sum())
    assert report.residual_m < 1e-9  # noise-free markers
    fits = fit_poses(recording.marker_names, recording.markers_m, registration)
    np.testing.assert_allclose(fits.R, truth_R, rtol=0, atol=1e-6)
    np.testing.assert_allclose(fits.p_m, truth_p, rtol=0, atol=1e-6)
    # the transform given instead: the same jaw markers and poses
    given, _ = registration_for(recording, posture('IP'), static_trial_s=1.0, tracker_to_skull=TRACKER_TO_SKULL)
    assert given is not None
    np.testing.assert_allclose(given.cluster_body_m[:len(CLUSTER_NAMES)], CLUSTER_BODY_M, rtol=0, atol=1e-9)


def test_registration_refuses_what_does_not_fit_together(tmp_path) -> None:
    recording, _, _ = static_then_moving()
    body = tmp_path / 'body.csv'
    write_marker_coordinates(body, CLUSTER_NAMES, CLUSTER_BODY_M)
    ip = posture('IP')
    with pytest.raises(TrackingFileError, match='a static trial or marker body coordinates, not both'):
        registration_for(recording, ip, static_trial_s=1.0, marker_body_coordinates=body)
    with pytest.raises(TrackingFileError, match='give static_trial_s and no tracker_to_skull'):
        registration_for(recording, ip, skull_marker_coordinates=body)
    with pytest.raises(TrackingFileError, match=r"markers without body coordinates \(the file has \['j1'"):
        registration_for(recording, ip)
    two = TrackingRecording(recording.times_s, marker_names=('a', 'b'), markers_m=recording.markers_m[:, :2])
    with pytest.raises(TrackingFileError, match=r"2 jaw marker\(s\) \['a', 'b'\]; a pose needs at least 3 markers"):
        registration_for(two, ip, static_trial_s=1.0)
    pose = TrackingRecording(recording.times_s, R=np.tile(np.eye(3), (recording.n, 1, 1)),
                             p_m=np.zeros((recording.n, 3)))
    with pytest.raises(TrackingFileError, match=r"\['static_trial_s'\] apply to marker files"):
        registration_for(pose, ip, static_trial_s=1.0)
    # the body coordinates file: the cluster it names, the head markers left out of the fit
    registration, report = registration_for(recording, ip, marker_body_coordinates=body,
                                            tracker_to_skull=RigidTransform(*TRACKER_TO_SKULL))
    assert registration is not None and report.method == 'body_coordinates_file' and report.frames == recording.n
    assert report.residual_m < 1e-9
