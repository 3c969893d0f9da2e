"""The YAML files in config/ say exactly what the library defaults are, and load back validated."""
from __future__ import annotations

import pytest

from jaw_sim.errors import ConfigError
from jaw_tasks.app.commands_run import load_run_config
from jaw_tasks.core.loop import RunConfig
from tests.support.paths import REPO_ROOT

CONFIG = REPO_ROOT / 'config'


def test_run_yaml_equals_the_library_defaults():
    assert load_run_config(CONFIG / 'run.yaml') == RunConfig()


def test_run_yaml_errors_name_the_file_and_field(tmp_path):
    bad = tmp_path / 'run.yaml'
    bad.write_text('controller:\n  w_l2: -1\n')
    with pytest.raises(ConfigError, match=r'run.yaml.controller.w_l2: -1.0 is out of range; allowed \(0.0, inf\)'):
        load_run_config(bad)
    bad.write_text('model:\n  variant: jaw\n')
    with pytest.raises(ConfigError, match=r"run.yaml.model.variant: 'jaw' is not allowed; choose one of"):
        load_run_config(bad)
    bad.write_text('h_s: 0.5\n')
    with pytest.raises(ConfigError, match=r'h_s: 0.5 is out of range; allowed \(0.0, 0.01\]'):
        load_run_config(bad)
