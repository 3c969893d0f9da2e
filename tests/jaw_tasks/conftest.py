"""Fixtures shared by the test modules below this folder (one run per session)."""
from tests.support.report_cases import report, runs  # noqa: F401 (fixtures)
