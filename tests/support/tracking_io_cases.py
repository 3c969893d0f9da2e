"""Known marker trajectories shared by the C3D and CSV tests."""
from __future__ import annotations

import numpy as np

RNG = np.random.default_rng(13)


N, K = 7, 3


TIMES = np.arange(N) / 100.0


MARKERS_MM = RNG.uniform(-90.0, 90.0, (N, K, 3))
