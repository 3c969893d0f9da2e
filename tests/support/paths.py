"""Paths of the checkout the tests run from."""
from __future__ import annotations

from pathlib import Path

#: The repository root (the folder holding README.md, config/ and tests/).
REPO_ROOT = Path(__file__).resolve().parents[2]
