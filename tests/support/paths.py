"""Paths of the checkout the tests run from, and the environment of a child process that imports it."""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

#: The repository root (the folder holding README.md, config/ and tests/).
REPO_ROOT = Path(__file__).resolve().parents[2]
#: ArtiSynth's recorded reference runs, as the installed jaw_sim ships them (jaw_sim/data/reference).
REFERENCE = Path(str(resources.files('jaw_sim').joinpath('data/reference')))


def checkout_env(**overrides: str) -> dict[str, str]:
    """This process's environment with the checkout first on ``PYTHONPATH``, for a fresh Python process.

    Parameters
    ----------
    **overrides
        Variables to set on top (for example ``ROS_DOMAIN_ID``).

    Returns
    -------
    dict of str to str
        The environment to pass as ``env=`` to :mod:`subprocess`.
    """
    python_path = os.pathsep.join([str(REPO_ROOT), *filter(None, [os.environ.get('PYTHONPATH')])])
    return {**os.environ, 'PYTHONPATH': python_path, **overrides}
