"""How ArtiSynth's recorded JawLarynxDemo runs drove their muscles, read from their own recorded forces.

Independent of our dynamics (as :mod:`jaw_tasks.validation.muscle_sides`): the recorded jaw pose
(``jawPose.raw``) puts our muscle lines where ArtiSynth's jaw was, the run's input probes give each
line's excitation ``a``, and our Peck law gives the tension ``Fmax (a FL(l) + 0.015 FP(l)) + d dl/dt``.
ArtiSynth's recorded tension (``musclesForceNorm.raw``) then tells what the probes leave out:

* :func:`excitation_offset`: the excitation ``e`` that, added to the inputs, best explains the record
  (least squares on ``Fmax FL(l)``). ``hingeopenchew``, closers without input (rat rmt rpt rdm,
  0.03-0.45 s, jaw opening 14 mm): ``e`` = 0.00099-0.00101, RMS 0.15/0.10/0.12/0.08 N -> 0.02/0.05/0.09/
  0.03 N. The closers carried a tone of 0.001, which the 2-decimal ``musclesExcitation.raw`` cannot show
  (``JawModel.java`` still has an unused ``myRestTone`` field and the closer list). ``leftchew``, all 12
  closers before their inputs start (0.05-0.42 s, mirrored sides): 0.00091-0.00112.
* :func:`active_gain`: the factor on the active part ``Fmax a FL(l)`` that best explains the record
  over the samples where it exceeds 0.3 N. ``leftchew`` (mirrored sides, with the tone): closers
  0.98-0.99, inferior lateral pterygoid 0.740/0.746, superior 0.590/0.592 (RMS 0.77/0.62 N and
  0.48/0.37 N -> 0.14/0.08 and 0.12/0.11 N). ArtiSynth's lateral pterygoids gave 0.745 and 0.59 of
  the force that ``JawModel.java``'s 66.9 N and 28.7 N give (their sum, 66.7 N, is the 66.9 N
  lateral pterygoid; the paper's CSAs, like our data, give 66.9 N and 28.7 N). The digastrics'
  gain (1.2) is not a force scale: their length depends on ArtiSynth's moving hyoid.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from jaw_sim.model import JawModel, build_model
from jaw_tasks.io.artisynth_probes import read_probe_data, read_probe_definitions
from jaw_tasks.validation.muscle_sides import recorded_pose
from jaw_tasks.validation.runs_forward import closer_tone, excitation_inputs, mirror_name, probe_values
from jaw_tasks.validation.setups import JAW_LARYNX_DEMO, reference_dir

#: Below this active force (N) a sample carries too little of the gain to weigh in :func:`active_gain`.
MIN_ACTIVE_N = 0.3


@dataclass(frozen=True)
class LineFit:
    """One muscle's fit: the fitted value, and the RMS (N) between record and our law before and after."""

    muscle: str
    value: float
    rms_before_N: float
    rms_after_N: float


@dataclass(frozen=True)
class _OnPose:
    recorded_N: np.ndarray  # (n,)
    active_unit_N: np.ndarray  # Fmax FL(l): tension per unit excitation
    excitation: np.ndarray
    passive_N: np.ndarray  # passive + damping tension


def _on_recorded_pose(folder: str, art: str, muscle: str, mirrored: bool, tone: float,
                      window_s: tuple[float, float] | None) -> _OnPose:
    model: JawModel = build_model(replace(JAW_LARYNX_DEMO, rmy='separate_parts'))
    inputs, _ = excitation_inputs(folder, art, model)
    t_s, rotation, position_m = recorded_pose(folder)
    columns = next(p for p in read_probe_definitions(reference_dir() / folder / art)
                   if p.attached_file == 'musclesForceNorm.raw').component_names
    recorded = read_probe_data(reference_dir() / folder / 'musclesForceNorm.raw').at(t_s)[:, columns.index(muscle)]
    line = mirror_name(muscle) if mirrored else muscle
    i = model.line_names.index(line)
    excitation = probe_values(inputs[muscle], t_s) if muscle in inputs else np.zeros(len(t_s))
    j = int(np.argmax(model.activation_map[i]))
    excitation = np.clip(excitation + closer_tone(model, tone)[j], 0.0, 1.0)
    jaw_point = np.einsum('kij,j->ki', rotation, model.line_jaw_point_m[i]) + position_m
    length = np.linalg.norm(jaw_point - model.line_fixed_point_m[i], axis=1)
    law = model.muscle_law
    one = type(law)(**{f: np.full(len(t_s), getattr(law, f)[i]) for f in law.__dataclass_fields__})
    fl, _ = one.active_length_tension(length)
    fp, _ = one.passive_length_tension(length)
    passive = one.max_force_N * one.passive_fraction * fp + one.damping_Ns_per_m * np.gradient(length, t_s)
    keep = np.ones(len(t_s), bool) if window_s is None else (t_s > window_s[0]) & (t_s < window_s[1])
    return _OnPose(recorded[keep], (one.max_force_N * fl)[keep], excitation[keep], passive[keep])


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2)))


def excitation_offset(folder: str, art: str, muscles: tuple[str, ...], window_s: tuple[float, float],
                      mirrored: bool = False) -> tuple[LineFit, ...]:
    """Per muscle, the excitation added to its inputs that best fits ArtiSynth's recorded tension."""
    fits = []
    for muscle in muscles:
        on = _on_recorded_pose(folder, art, muscle, mirrored, 0.0, window_s)
        base = on.active_unit_N * on.excitation + on.passive_N
        e = float(on.active_unit_N @ (on.recorded_N - base) / (on.active_unit_N @ on.active_unit_N))
        fits.append(LineFit(muscle, e, _rms(base - on.recorded_N), _rms(base + e * on.active_unit_N - on.recorded_N)))
    return tuple(fits)


def active_gain(folder: str, art: str, muscles: tuple[str, ...], mirrored: bool = False,
                tone: float = 0.0) -> tuple[LineFit, ...]:
    """Per muscle, the factor on our active tension that best fits ArtiSynth's recorded tension.

    Fitted over the samples whose active tension exceeds :data:`MIN_ACTIVE_N`; ``tone`` is the closer
    tone added to the inputs first.
    """
    fits = []
    for muscle in muscles:
        on = _on_recorded_pose(folder, art, muscle, mirrored, tone, None)
        active = on.active_unit_N * on.excitation
        big = active > MIN_ACTIVE_N
        if np.count_nonzero(big) < 20:
            raise ValueError(f'{folder}: muscle {muscle!r} is active above {MIN_ACTIVE_N} N in fewer than 20 samples')
        gain = float(active[big] @ (on.recorded_N - on.passive_N)[big] / (active[big] @ active[big]))
        fits.append(LineFit(muscle, gain, _rms(active + on.passive_N - on.recorded_N),
                            _rms(gain * active + on.passive_N - on.recorded_N)))
    return tuple(fits)
