"""Tasks shared by the fused simulator and controller tests."""
from __future__ import annotations

TASKS = ('rest_to_open', 'clench_dev15')
