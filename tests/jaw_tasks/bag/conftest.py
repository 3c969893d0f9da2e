"""Fixtures shared by the test modules below this folder (one run per session)."""
from tests.support.bag_cases import written  # noqa: F401 (fixtures)
