"""jaw_tasks.study.noise: target noise is seeded Gaussian and part of the run."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.errors import ConfigError
from jaw_tasks.study.kinds import expand_study
from tests.support.study_cases import SHORT, tiny_spec


def test_target_noise_is_seeded_gaussian_and_part_of_the_run():
    from jaw_tasks.core.tasks import make_task
    from jaw_tasks.study.noise import with_target_noise

    task = make_task('clench_ip', bite_force_N=20.0, **SHORT)
    noisy = with_target_noise(task, 1e-4, 5)
    offsets = np.array([noisy.target(i * 1e-3, 1e-3).frame.p_m - task.target(i * 1e-3, 1e-3).frame.p_m
                        for i in range(2000)])
    assert abs(offsets.mean()) < 1e-5 and abs(offsets.std() - 1e-4) < 5e-6  # N(0, sigma) per axis
    again = with_target_noise(task, 1e-4, 5).target(0.017, 1e-3).frame.p_m
    assert np.array_equal(again, noisy.target(0.017, 1e-3).frame.p_m)
    study = expand_study(tiny_spec(patients=[{'name': 'n', 'target_noise_m': {'values': [0.0, 1e-4]}}],
                                   tasks=[{'task': 'clench_ip', 'bite_force_N': 20.0, **SHORT}]))
    quiet, loud = study.runs
    assert (quiet.target_noise_m, loud.target_noise_m, loud.noise_seed) == (0.0, 1e-4, 5) and quiet.hash != loud.hash
    with pytest.raises(ConfigError, match=r"patient 'n'.target_noise_m: a capacity search runs without"):
        expand_study(tiny_spec(patients=[{'name': 'n', 'target_noise_m': 1e-4}],
                               tasks=[{'task': 'clench_ip', 'capacity': True}]))
    with pytest.raises(ConfigError, match=r"patient 'n'.target_noise_m: 0.1 is out of range"):
        expand_study(tiny_spec(patients=[{'name': 'n', 'target_noise_m': 0.1}]))
