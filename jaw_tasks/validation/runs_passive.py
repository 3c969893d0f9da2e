"""Passive reference runs of the intact JawDemo: ``incisorForce``, ``stiffness``, ``stability``.

No muscle is excited; gravity, passive muscle tension, damping and the one-sided contacts act.

* ``incisorForce``: downward incisor load; driven with the **recorded** applied force
  ``incForce.raw`` (mN), not the input ``incForceMag.txt``, whose ramp (3.4 N peak) is not what
  the run applied (4.86 N peak recorded; the probe evidently ran with another magnitude file).
* ``stiffness``: vertical incisor force 0, +4, 0, -4 N every 0.5 s (cubic, ``incforce.txt``, mN).
* ``stability``: released at IP, settles under gravity; the old model's incisor marker lacks the
  1 mm anterior offset (y = -46.96 mm), so that point is tracked here.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from jaw_sim.loads import PointLoad
from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.compare import Trace
from jaw_tasks.validation.setups import (
    JAW_DEMO,
    MILLINEWTON,
    MM,
    ForwardRun,
    on_times,
    reference_dir,
    run_forward,
)

#: Time step of our runs, s (JawDemo: 1 ms backward Euler).
H_S = 1e-3
#: The old stability model's incisor marker, relative to ours (no 1 mm anterior offset), m.
OLD_MARKER_OFFSET_M = np.array([0.0, 1e-3, 0.0])


@dataclass(frozen=True)
class RunResult:
    """One reference run reproduced: its traces, how it was set up and (forward runs) the run itself."""

    name: str
    setup: str
    traces: tuple[Trace, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    forward: ForwardRun | None = None


def _incisor_trace(name: str, config: ModelConfig, duration_s: float, reference: str,
                   load_file: str | None, point_offset_m: np.ndarray | None = None,
                   progress: Callable[[float], None] | None = None) -> Trace:
    model = build_model(config)
    point = model.body_points_m[model.point_index('lower_incisor')]
    if point_offset_m is not None:
        point = point + point_offset_m
    loads = None
    if load_file is not None:
        probe = read_probe_data(reference_dir() / load_file)
        steps = np.arange(1, round(duration_s / H_S) + 1) * H_S
        forces = probe.at(steps) * MILLINEWTON

        def loads(t_s: float) -> list[PointLoad]:
            return [PointLoad(point, forces[round(t_s / H_S) - 1])]
    run = run_forward(model, duration_s, H_S, point[None, :], loads=loads, progress=progress)
    ref = read_probe_data(reference_dir() / reference)
    keep = ref.times_s <= run.t_s[-1] + 1e-9
    t = ref.times_s[keep]
    theirs = ref.values[keep]
    if theirs.shape[1] == 3 and reference.endswith('pos.txt'):
        theirs = theirs - ref.values[0]  # absolute marker position -> displacement
    ours = on_times(run.t_s, (run.points_m[:, 0] - point) / MM, t)
    return Trace(f'{name}: incisor displacement', 'mm', t, ours, theirs, ('x', 'y', 'z'), vector=True)


def incisor_force(config: ModelConfig = JAW_DEMO, duration_s: float = 10.0,
                  progress: Callable[[float], None] | None = None) -> RunResult:
    """``incisorForce``: the recorded downward incisor load (up to 4.86 N) for ``duration_s``."""
    trace = _incisor_trace('incisorForce', config, duration_s, 'incisorForce/incDisp.raw',
                           'incisorForce/incForce.raw', progress=progress)
    return RunResult('incisorForce', 'JawDemo', (trace,),
                     ('driven by the recorded incForce.raw (peak 4.86 N), not incForceMag.txt (3.4 N peak)',))


def stiffness(config: ModelConfig = JAW_DEMO, duration_s: float = 20.0,
              progress: Callable[[float], None] | None = None) -> RunResult:
    """``stiffness``: +-4 N vertical incisor force, 2 s period, for ``duration_s``."""
    trace = _incisor_trace('stiffness', config, duration_s, 'stiffness/incDisp.raw', 'stiffness/incforce.txt',
                           progress=progress)
    return RunResult('stiffness', 'JawDemo', (trace,))


def stability(config: ModelConfig = JAW_DEMO, duration_s: float = 10.0,
              progress: Callable[[float], None] | None = None) -> RunResult:
    """``stability``: released at IP, no load; the old incisor marker (1 mm further back)."""
    trace = _incisor_trace('stability', config, duration_s, 'stability/pos.txt', None, OLD_MARKER_OFFSET_M,
                           progress=progress)
    return RunResult('stability', 'JawDemo (old model: incisor marker y = -46.96 mm)', (trace,),
                     (f'first {duration_s:g} s of 30 s (the reference is constant to 1e-5 mm after 4 s)',))
