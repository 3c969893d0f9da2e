"""Which side ArtiSynth's named muscles were on in a recorded run, from its own recorded pose and forces.

Independent of our dynamics: the recorded jaw pose (``jawPose.raw``, 4x4 per ms) puts our muscle
lines where ArtiSynth's jaw was; our Peck law (the same law, data README §3.3) with the run's own
input excitations then gives each line's tension. A muscle whose excitation is small is mostly
passive, so its tension follows its length, which depends on the side it is on once the jaw has
deviated sideways. Comparing ArtiSynth's recorded force of muscle ``rXX`` with the tension of our
``rXX`` line (as named) and of our ``lXX`` line (mirrored) tells which line it was.

Measured on ``leftchew`` (0.3–0.55 s, jaw deviated 4–6 mm to −x; the five passive-dominated
closers rmt, rpt, rdm, lmt, lpt): RMS 0.28 N as named, 0.12 N mirrored — the recorded run's
``r``-named muscles pulled on the +x side (the side of its ``ltmj`` marker), the mirror of
``JawModel.java``'s ``createRightSidePoint`` and of our data.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from jaw_sim.model import JawModel, build_model
from jaw_tasks.io.artisynth_probes import read_probe_data, read_probe_definitions
from jaw_tasks.io.probe_tracking import rigid_poses
from jaw_tasks.validation.runs_forward import excitation_inputs, mirror_name, probe_values
from jaw_tasks.validation.setups import JAW_LARYNX_DEMO, MM, reference_dir

#: Closers with small excitation in ``leftchew``: their recorded force is mostly passive (length-driven).
PASSIVE_DOMINATED = ('rmt', 'rpt', 'rdm', 'lmt', 'lpt')


@dataclass(frozen=True)
class SideTest:
    """RMS (N) between ArtiSynth's recorded forces and our law on its recorded pose, per hypothesis."""

    muscles: tuple[str, ...]
    rms_as_named_N: float
    rms_mirrored_N: float


def recorded_pose(folder: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, R (n, 3, 3) orthonormalised from the 2-decimal record, p m (n, 3)) of ``jawPose.raw``."""
    probe = read_probe_data(reference_dir() / folder / 'jawPose.raw')
    rotation, translation_mm = rigid_poses(probe.values, 'jawPose.raw')
    return probe.times_s, rotation, translation_mm * MM


def line_tension_on_pose(model: JawModel, line: str, activation: np.ndarray, t_s: np.ndarray,
                         rotation: np.ndarray, position_m: np.ndarray) -> np.ndarray:
    """Tension (N) of one of our muscle lines with the jaw at the given poses (far end fixed)."""
    i = model.line_names.index(line)
    jaw_point = np.einsum('kij,j->ki', rotation, model.line_jaw_point_m[i]) + position_m
    length = np.linalg.norm(jaw_point - model.line_fixed_point_m[i], axis=1)
    law = model.muscle_law
    one = type(law)(**{f: np.full(len(t_s), getattr(law, f)[i]) for f in law.__dataclass_fields__})
    return one.tension(activation, length, np.gradient(length, t_s))


def side_test(folder: str, art: str, muscles: tuple[str, ...] = PASSIVE_DOMINATED,
              window_s: tuple[float, float] = (0.3, 0.55)) -> SideTest:
    """Recorded forces of ``muscles`` against our law on the recorded pose, as named and mirrored."""
    model = build_model(replace(JAW_LARYNX_DEMO, rmy='separate_parts'))
    inputs, _ = excitation_inputs(folder, art, model)
    t_s, rotation, position_m = recorded_pose(folder)
    definitions = read_probe_definitions(reference_dir() / folder / art)
    columns = next(p for p in definitions if p.attached_file == 'musclesForceNorm.raw').component_names
    recorded = read_probe_data(reference_dir() / folder / 'musclesForceNorm.raw').at(t_s)
    keep = (t_s > window_s[0]) & (t_s < window_s[1])
    errors: dict[bool, list[np.ndarray]] = {False: [], True: []}
    for name in muscles:
        activation = np.clip(probe_values(inputs[name], t_s), 0.0, 1.0)
        for mirrored in (False, True):
            ours = line_tension_on_pose(model, mirror_name(name) if mirrored else name, activation,
                                        t_s, rotation, position_m)
            errors[mirrored].append((ours - recorded[:, columns.index(name)])[keep])
    rms = {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for k, v in errors.items()}
    return SideTest(muscles, rms[False], rms[True])
