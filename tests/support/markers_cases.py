"""Model points shared by the marker and posture-figure tests."""
from __future__ import annotations

import numpy as np

LOWER_INCISOR_M = np.array([0.0, -47.96e-3, 41.76e-3])
