"""jaw_sim.fused: the one-call simulator step against the reference step, from any state, with loads; settling."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.errors import SimulationError
from jaw_sim.fused import FusedSimulator
from jaw_sim.loads import PointLoad
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.tasks import make_task
from tests.support.fused_cases import TASKS


@pytest.mark.parametrize('task_name', TASKS)
def test_fused_simulator_step_equals_the_reference_from_any_state(task_name: str) -> None:
    run = Run(make_task(task_name), RunConfig())
    fused = FusedSimulator(run.model, run.config.h_s)
    for _ in range(120):
        state, active = run.simulator.state, run.simulator._active.copy()
        record, _ = run.step()
        fused.reset(state)
        fused._active = active
        other = fused.step(record.activations)
        for name in record._fields:
            assert np.array_equal(np.asarray(getattr(other, name)), np.asarray(getattr(record, name))), name
        for mine, theirs in zip(fused.state, run.simulator.state):
            assert np.array_equal(mine, theirs)
        assert np.array_equal(fused._active, run.simulator._active)


def test_fused_simulator_steps_with_external_loads_as_the_reference() -> None:
    """A step with loads (no load term in the kernel) is the reference's step; the load moves the jaw."""
    model = build_model()
    a = np.full(model.n_activations, 0.05)
    loads = [PointLoad(np.array([0.0, -0.048, 0.042]), np.array([0.3, -1.0, 4.0]))]
    reference, fused, unloaded = Simulator(model, 1e-3), FusedSimulator(model, 1e-3), FusedSimulator(model, 1e-3)
    for _ in range(20):
        reference.step(a, loads)
        fused.step(a, loads)
        unloaded.step(a)
    for mine, theirs in zip(fused.state, reference.state):
        assert np.array_equal(mine, theirs)
    assert np.linalg.norm(fused.state.com_m - unloaded.state.com_m) > 1e-9
    assert np.array_equal(fused._active, reference._active)
    fused.step(a)  # and back on the kernel path
    reference.step(a)
    assert np.allclose(fused.state.com_m, reference.state.com_m, rtol=0.0, atol=1e-15)


def test_fused_simulator_refuses_what_the_reference_refuses() -> None:
    model = build_model()
    n = model.n_activations
    for bad, message in ((np.zeros(n - 1), r'expected shape'), (np.full(n, 1.1), r'is outside \[0, 1\]'),
                         (np.full(n, np.nan), r'is outside \[0, 1\]')):
        for cls in (Simulator, FusedSimulator):
            with pytest.raises(SimulationError, match=message):
                cls(model, 1e-3).step(bad)


def test_settle_is_the_reference_steps_until_at_rest() -> None:
    """``settle`` takes the reference's zero-activation steps in one call and stops at the same step."""
    model = build_model()
    reference, fused = Simulator(model, 1e-3), FusedSimulator(model, 1e-3)
    steps = 0
    while np.linalg.norm(reference.state.twist) >= 1e-9 or steps == 0:
        reference.step(np.zeros(model.n_activations))
        steps += 1
    assert fused.settle(1e-9, 30_000)
    assert fused.state.t_s == reference.state.t_s and steps > 1000  # the same number of steps, a real settling
    for mine, theirs in zip(fused.state, reference.state):
        assert np.array_equal(mine, theirs)
    assert np.array_equal(fused._active, reference._active)
    short = FusedSimulator(model, 1e-3)
    assert not short.settle(1e-9, 100)  # not at rest after 0.1 s: reported, the state is the 100th step's
    assert short.state.t_s == pytest.approx(0.1)


def test_settle_refuses_compliant_contact_by_name() -> None:
    soft = FusedSimulator(build_model(ModelConfig(contact_compliance_per_kg=1e-3)), 1e-3)
    with pytest.raises(SimulationError, match='settle: compliant contact'):
        soft.settle(1e-9, 10)
