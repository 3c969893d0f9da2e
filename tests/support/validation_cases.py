"""Agreement margins shared by the validation-run tests."""
from __future__ import annotations

MARGIN = 1.10  # 10 % on RMS figures


def within(measured: float, value: float, slack: float) -> bool:
    return value <= MARGIN * measured + slack
