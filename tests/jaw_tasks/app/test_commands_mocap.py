"""``jaw-lab stream`` of ArtiSynth probes: a known movement written as position + axis-angle probes drives the graph."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_sim.rotations import exp_so3, log_so3
from jaw_tasks.analysis.series import series_from_bag
from jaw_tasks.app.cli import main
from jaw_tasks.core.postures import posture

RATE_HZ = 100.0
DURATION_S = 0.3


def movement(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """REST towards OPEN (half the way, cosine profile, geodesic rotation): body-origin poses (R, p_m)."""
    rest, opened = posture('REST'), posture('OPEN')
    w = log_so3(opened.R @ rest.R.T)
    s = (1 - np.cos(np.pi * t_s / DURATION_S)) / 4
    R = np.array([exp_so3(si * w) @ rest.R for si in s])
    return R, rest.p_m + s[:, None] * (opened.p_m - rest.p_m)


def write_artisynth_probes(folder: Path, t_s: np.ndarray, R: np.ndarray, p_m: np.ndarray) -> Path:
    """jaw:position (mm) and jaw:orientation (axis-angle, rad) probe files and their .art definition."""
    rotvec = np.array([log_so3(r) for r in R])
    angle = np.linalg.norm(rotvec, axis=1)
    axis = rotvec / angle[:, None]
    header = f'0 {float(t_s[-1])!r} 1.0\nLinear {{}} explicit\n'
    rows_p = '\n'.join(' '.join(repr(float(v)) for v in (t, *1e3 * p)) for t, p in zip(t_s, p_m))
    rows_r = '\n'.join(' '.join(repr(float(v)) for v in (t, *a, g)) for t, a, g in zip(t_s, axis, angle))
    (folder / 'jawPosition.txt').write_text(header.format(3) + rows_p + '\n')
    (folder / 'jawAxisangle.txt').write_text(header.format(4) + rows_r + '\n')
    stop = float(t_s[-1])
    probes = ''.join(f'  NumericInputProbe\n  [ name="{name}"\n    stopTime={stop!r}\n    attachedFile="{file}"\n'
                     f'    props=\n    [\n      models/jawmodel/rigidBodies/jaw:{prop}\n    ]\n  ]\n'
                     for name, file, prop in (('jaw position', 'jawPosition.txt', 'position'),
                                              ('jaw orientation', 'jawAxisangle.txt', 'orientation')))
    (folder / 'poseProbe.art').write_text(f'[\n{probes}]\n')
    return folder / 'poseProbe.art'


@pytest.mark.ros
def test_stream_artisynth_probes_through_the_lock_step_graph(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """The probes' incisor path is each step's target (to 1e-9 m), and the simulated incisor tracks it."""
    t = np.arange(round(DURATION_S * RATE_HZ) + 1) / RATE_HZ
    R, p = movement(t)
    art = write_artisynth_probes(tmp_path, t, R, p)
    assert main(['stream', str(art), '--out', str(tmp_path / 'run')]) == 0
    printed = capfd.readouterr().out
    assert 'steps 299, late 0; samples 31: sent 31, dropouts 0' in printed
    model = build_model()
    series = series_from_bag(tmp_path / 'run' / 'bag', model)
    b = model.body_points_m[model.point_index('lower_incisor')]
    probe_incisor = np.einsum('nij,j->ni', R, b) + p  # the stream interpolates the incisor on a straight line
    expected = np.stack([np.interp(series['t_s'], t, probe_incisor[:, k]) for k in range(3)], axis=1)
    np.testing.assert_allclose(series['target_incisor_m'], expected, rtol=0, atol=1e-9)
    error_mm = 1e3 * np.linalg.norm(series['incisor_m'] - expected, axis=1)
    moved_mm = 1e3 * np.linalg.norm(probe_incisor[-1] - probe_incisor[0])
    assert moved_mm > 5.0 and error_mm.mean() < 0.1 and error_mm.max() < 0.5, (moved_mm, error_mm.mean())
    # the position data file with its orientation probe, point and a sample rate (mocap_source's parameters)
    assert main(['stream', str(tmp_path / 'jawPosition.txt'), '--orientation-probe', str(tmp_path / 'jawAxisangle.txt'),
                 '--point', 'body_origin', '--probe-rate-hz', '50', '--out', str(tmp_path / 'run50')]) == 0
    assert 'steps 299, late 0; samples 16: sent 16, dropouts 0' in capfd.readouterr().out
    at_50 = series_from_bag(tmp_path / 'run50' / 'bag', model)
    # 50 Hz samples of the probes, then the stream's interpolation; to 1 µm, since the probes interpolate the origin
    # and the axis-angle linearly where this interpolates the incisor
    t50 = np.arange(16) / 50.0
    inc50 = np.stack([np.interp(t50, t, probe_incisor[:, k]) for k in range(3)], axis=1)
    expected50 = np.stack([np.interp(at_50['t_s'], t50, inc50[:, k]) for k in range(3)], axis=1)
    np.testing.assert_allclose(at_50['target_incisor_m'], expected50, rtol=0, atol=1e-6)


def test_stream_refuses_a_probe_data_file_without_its_point(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    t = np.arange(4) / RATE_HZ
    art = write_artisynth_probes(tmp_path, t, *movement(t))
    assert main(['stream', str(art.parent / 'jawPosition.txt'), '--out', str(tmp_path / 'run'),
                 '--orientation-probe', str(art.parent / 'jawAxisangle.txt')]) == 2
    assert 'does not say which body point its positions are; give point' in capfd.readouterr().err
    assert main(['stream', str(art.parent / 'jawPosition.txt'), '--out', str(tmp_path / 'run'),
                 '--point', 'body_origin']) == 2
    assert 'positions alone give no jaw orientation; give orientation_probe' in capfd.readouterr().err
    assert not (tmp_path / 'run').exists()
