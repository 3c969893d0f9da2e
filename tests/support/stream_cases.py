"""Sampled streams and the step size shared by the target-stream, stream-run and plausibility tests."""
from __future__ import annotations

from pathlib import Path

from jaw_sim.model import build_model
from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.core.postures import posture
from jaw_tasks.core.target_stream import TargetStream

H = 1e-3


def _stream(samples, **kw):
    stream = TargetStream(**kw)
    for t, R, p in samples:
        stream.add(t, R, p)
    return stream


def write_incisor_down_csv(path: Path) -> Path:
    """A hand-written CSV: the incisor (mm) moving 1 mm down from REST in 0.2 s at 50 Hz, quaternions held."""
    model = build_model()
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    rest = posture('REST')
    rows = []
    for k in range(11):
        x = (rest.R @ incisor_b + rest.p_m) * 1e3 + [0.0, 0.0, -0.1 * k]
        rows.append(','.join([f'{0.02 * k:.2f}', *(repr(float(v)) for v in (*x, *quaternion_xyzw(rest.R)))]))
    path.write_text('# point: lower_incisor\ntime_s,x_mm,y_mm,z_mm,qx,qy,qz,qw\n' + '\n'.join(rows) + '\n')
    return path
