"""Fixtures shared by the test modules below this folder (one run per session)."""
from tests.support.ros_graph_cases import one_process, processes  # noqa: F401 (fixtures)
