"""Sampled streams and the step size shared by the target-stream, stream-run and plausibility tests."""
from __future__ import annotations

from jaw_tasks.core.target_stream import TargetStream

H = 1e-3


def _stream(samples, **kw):
    stream = TargetStream(**kw)
    for t, R, p in samples:
        stream.add(t, R, p)
    return stream
