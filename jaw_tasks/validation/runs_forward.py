"""Forward reference runs of the intact JawLarynxDemo driven by recorded excitations: ``hingeopenchew``, ``leftchew``.

Set-up: each active input probe of the run's ``.art`` file drives what its ``props`` name:
``axialSprings/<muscle>:excitation`` that muscle line, ``exciters/rmy`` / ``lmy`` both mylohyoid
parts (``muscleGroupsInfo.txt``: group ``my`` = am + pm; the recorded ``musclesExcitation.raw``
lists ``ram``/``lam`` only because its probe does not record ``rpm``/``lpm``). ``rmy_parts=
'anterior'`` drives the anterior parts alone (the alternative reading, measured in the report).
Probes of muscles that do not reach the jaw (posterior digastric, stylo-, sterno-, thyro-, omohyoid)
move only the hyoid, which is fixed in our model, and are listed as not represented. An input is 0
before its start time and holds its value after its stop time. The recorded bolus resistances
(``rightBolusForce.raw``, ``leftBolusForce.raw``, N) act at the molar bite points along the bite-
plane normal (opening); the recorded ``rightbolus`` force follows from ArtiSynth's own recorded pose
at the x < 0 molar (``rbite``, FoodBolus law 3.5 N/mm x (10 mm - distance to RBITE): RMS 0.96 N, at
+x 2.41 N), as ours. ``leftchew`` is run with the muscle sides mirrored (see :func:`leftchew`).

How ArtiSynth's muscles were driven beyond what the probes say (:class:`RecordedDrive`), measured on its
own recorded pose and forces (:mod:`jaw_tasks.validation.recorded_drive`): a closer tone of 0.001 and
lateral pterygoids weaker per unit excitation than ``JawModel.java`` (inferior x 0.745, superior x 0.59).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from jaw_sim.loads import PointLoad
from jaw_sim.model import JawModel, ModelConfig, build_model, model_data
from jaw_tasks.io.artisynth_probes import (
    ProbeData,
    read_probe_data,
    read_probe_definitions,
)
from jaw_tasks.validation.compare import Trace
from jaw_tasks.validation.runs_passive import RunResult
from jaw_tasks.validation.setups import (
    JAW_LARYNX_DEMO,
    MM,
    on_times,
    reference_dir,
    run_forward,
)

#: Our time step for the forward runs, s (JawLarynxDemo: symplectic Euler at 0.1 ms).
H_S = 5e-4
#: ArtiSynth's mylohyoid exciters: our activation (both parts) and the anterior line.
MYLOHYOID_EXCITERS = {'rmy': ('RMY', 'ram'), 'lmy': ('LMY', 'lam')}
#: Muscle forces below this reference range (N) are left out of the mean correlation.
FORCE_RANGE_N = 1.0
#: The closers of ``JawModel.java`` (its ``closerMuscleList.txt``), without the side letter.
CLOSERS = ('at', 'mt', 'pt', 'sm', 'dm', 'mp')


@dataclass(frozen=True)
class RecordedDrive:
    """How the recorded JawLarynxDemo runs drove the muscles, beyond their input probes.

    ``closer_tone``: an excitation added to every closer line (:data:`CLOSERS`, both sides) all run
    long (ArtiSynth's net excitations are recorded with 2 decimals, so 0.001 is invisible in them).
    ``force_scale``: muscle line (``'lat'``) or muscle without the side letter (``'ip'``) -> factor on its
    maximum force (the line's own entry wins).
    Both are measured on ArtiSynth's own record, independent of our dynamics
    (:mod:`jaw_tasks.validation.recorded_drive`).
    """

    closer_tone: float = 0.0
    force_scale: dict[str, float] = field(default_factory=dict)


#: As the input probes say: no tone, ``JawModel.java``'s maximum forces.
AS_PROBED = RecordedDrive()
#: As ArtiSynth's recorded forces say (``hingeopenchew`` closers: tone 0.00100; ``leftchew`` lateral
#: pterygoids: force per excitation 0.740-0.746 and 0.590-0.592 of ``JawModel.java``'s 66.9 N and 28.7 N).
AS_RECORDED = RecordedDrive(closer_tone=1e-3, force_scale={'ip': 0.745, 'sp': 0.59})


def driven_model(config: ModelConfig, drive: RecordedDrive) -> JawModel:
    """The model of ``config`` with the maximum forces of ``drive.force_scale`` scaled."""
    model = build_model(config)
    scale = np.array([drive.force_scale.get(name, drive.force_scale.get(name[1:], 1.0)) for name in model.line_names])
    return replace(model, muscle_law=replace(model.muscle_law, max_force_N=model.muscle_law.max_force_N * scale))


def closer_tone(model: JawModel, tone: float) -> np.ndarray:
    """Activation vector with ``tone`` on every activation that drives closers only (0 elsewhere)."""
    out = np.zeros(model.n_activations)
    for j in range(model.n_activations):
        lines = [model.line_names[i] for i in np.flatnonzero(model.activation_map[:, j])]
        if lines and all(line[1:] in CLOSERS for line in lines):
            out[j] = tone
    return out


def mirror_name(name: str) -> str:
    """The other side's muscle or exciter name (``'rpt'`` -> ``'lpt'``, ``'RMY'`` -> ``'LMY'``)."""
    return {'l': 'r', 'r': 'l', 'L': 'R', 'R': 'L'}[name[0]] + name[1:]


def excitation_inputs(folder: str, art: str, model: JawModel) -> tuple[dict[str, ProbeData], list[str]]:
    """Active excitation probes of a run by the muscle line they drive, and the active probes not represented.

    ``RMY``/``LMY`` stand for both mylohyoid parts when the model drives them together.
    """
    inputs, ignored = {}, []
    for probe in read_probe_definitions(reference_dir() / folder / art):
        if not (probe.kind == 'NumericInputProbe' and probe.active and probe.props and probe.attached_file):
            continue
        (prop,) = probe.props
        if not prop.endswith(':excitation'):
            ignored.append(f'{probe.attached_file} ({prop})')
            continue
        target = prop.split(':')[0].rsplit('/', 1)[-1]
        line = target
        if target in MYLOHYOID_EXCITERS:
            activation, anterior = MYLOHYOID_EXCITERS[target]
            line = anterior if model.config.rmy == 'separate_parts' else activation
        if line not in model.line_names and line not in model.activation_names:
            ignored.append(f'{probe.attached_file} ({target}: not attached to the jaw)')
            continue
        inputs[line] = read_probe_data(reference_dir() / folder / probe.attached_file)
    return inputs, ignored


def probe_values(probe: ProbeData, times_s: np.ndarray) -> np.ndarray:
    """First column of an input probe at ``times_s``: 0 before its start, held after its stop."""
    values = probe.at(np.minimum(times_s, probe.stop_s))[:, 0]
    return np.where(times_s < probe.start_s, 0.0, values)


def activation_function(model: JawModel, inputs: dict[str, ProbeData], duration_s: float,
                        h_s: float, baseline: np.ndarray | None = None) -> Callable[[float], np.ndarray]:
    """``a(t)`` at the step end times ``k h`` over ``model.activation_names`` from excitation probes.

    ``baseline`` (per activation) is added to the inputs before clipping to [0, 1] (ArtiSynth sums
    the excitation sources of a muscle).
    """
    columns = {}
    for line, probe in inputs.items():
        if line in model.activation_names and line not in model.line_names:
            columns[model.activation_names.index(line)] = probe
            continue
        row = model.activation_map[model.line_names.index(line)]
        j = int(np.argmax(row))
        if np.count_nonzero(model.activation_map[:, j]) != 1:
            raise ValueError(f'activation {model.activation_names[j]} drives several lines; cannot drive {line} alone')
        columns[j] = probe

    steps = np.arange(1, round(duration_s / h_s) + 1) * h_s
    table = np.zeros((len(steps), model.n_activations))
    for j, probe in columns.items():
        table[:, j] = probe_values(probe, steps)
    if baseline is not None:
        table += baseline
    np.clip(table, 0.0, 1.0, out=table)

    def activations(t_s: float) -> np.ndarray:
        return table[min(round(t_s / h_s), len(steps)) - 1]
    return activations


def bolus_loads(folder: str, model: JawModel, duration_s: float, h_s: float) -> Callable[[float], list[PointLoad]]:
    """Recorded bolus resistances as point loads at the molars along the bite-plane normal (N)."""
    data = model_data()
    loads = []
    for side, point in (('right', 'right_molar'), ('left', 'left_molar')):
        probe = read_probe_data(reference_dir() / folder / f'{side}BolusForce.raw')
        normal = np.asarray(data['constraints']['RBITE' if side == 'right' else 'LBITE']['normal'], dtype=float)
        loads.append((model.body_points_m[model.point_index(point)], normal, probe))
    steps = np.arange(1, round(duration_s / h_s) + 1) * h_s
    tables = [probe.at(steps)[:, 0] for _, _, probe in loads]

    def at(t_s: float) -> list[PointLoad]:
        k = min(round(t_s / h_s) - 1, len(steps) - 1)
        return [PointLoad(p, n * table[k]) for (p, n, _), table in zip(loads, tables) if table[k] != 0.0]
    return at


def recorded_hyoid(folder: str, model: JawModel) -> Callable[[float], np.ndarray]:
    """Far ends of the muscle lines with the hyoid-attached ones moved along ArtiSynth's hyoid displacement."""
    by_name = {m['name']: m['insertion_body'] == 'hyoid' for m in model_data()['muscles']}
    on_hyoid = np.array([by_name[name] for name in model.line_names])
    displacement = read_probe_data(reference_dir() / folder / 'hyoidDisp.raw')
    base = model.line_fixed_point_m.copy()

    def at(t_s: float) -> np.ndarray:
        points = base.copy()
        points[on_hyoid] += displacement.at(t_s) * MM
        return points
    return at


def forward_run(folder: str, art: str, config: ModelConfig = JAW_LARYNX_DEMO, duration_s: float | None = None,
                h_s: float = H_S, progress: Callable[[float], None] | None = None,
                rmy_parts: str = 'both', muscle_sides: str = 'as_named', hyoid: str = 'fixed',
                drive: RecordedDrive = AS_RECORDED) -> RunResult:
    """Reproduce a recorded-excitation run: incisor, both TMJ points and the muscle forces.

    ``rmy_parts``: ``'both'`` (ArtiSynth's ``my`` group) or ``'anterior'`` (anterior parts only).
    ``muscle_sides='mirrored'`` drives each of our left lines with the input ArtiSynth's probes name
    for the right muscle and vice versa, and compares ArtiSynth's force of muscle ``rXX`` with our
    ``lXX`` line (the one that received its input): the set-up of ``leftchew``, whose recorded run
    had its ``r``-named muscles on the +x side (:mod:`jaw_tasks.validation.muscle_sides`).
    ``hyoid='recorded'`` moves the hyoid ends of the
    suprahyoid lines along ArtiSynth's recorded hyoid displacement (translation only: its rotation
    was not recorded), which measures what our fixed hyoid costs. ``drive``: the tone and force
    scales of the recorded run (:data:`AS_RECORDED`) or none (:data:`AS_PROBED`).
    """
    if hyoid not in ('fixed', 'recorded'):
        raise ValueError(f"hyoid: {hyoid!r} is not allowed; choose 'fixed' or 'recorded'")
    if muscle_sides not in ('as_named', 'mirrored'):
        raise ValueError(f"muscle_sides: {muscle_sides!r} is not allowed; choose 'as_named' or 'mirrored'")
    if rmy_parts not in ('both', 'anterior'):
        raise ValueError(f"rmy_parts: {rmy_parts!r} is not allowed; choose 'both' or 'anterior'")
    config = replace(config, rmy='both_parts' if rmy_parts == 'both' else 'separate_parts')
    model = driven_model(config, drive)
    inputs, ignored = excitation_inputs(folder, art, model)
    mirrored = muscle_sides == 'mirrored'
    if mirrored:
        inputs = {mirror_name(k): v for k, v in inputs.items()}
    ref_dir = reference_dir() / folder
    incisor_ref = read_probe_data(ref_dir / 'incisorDisp.raw')
    duration = float(incisor_ref.times_s[-1]) if duration_s is None else duration_s
    names = ('lower_incisor', 'right_condyle', 'left_condyle')
    points = model.body_points_m[[model.point_index(n) for n in names]]
    activations = activation_function(model, inputs, duration, h_s, closer_tone(model, drive.closer_tone))
    run = run_forward(model, duration, h_s, points, activations=activations,
                      loads=bolus_loads(folder, model, duration, h_s), progress=progress,
                      line_fixed_points=None if hyoid == 'fixed' else recorded_hyoid(folder, model))
    traces = []
    for k, (label, file) in enumerate((('incisor', 'incisorDisp.raw'), ('right TMJ', 'rtmjDisp.raw'),
                                       ('left TMJ', 'ltmjDisp.raw'))):
        ref = read_probe_data(ref_dir / file)
        keep = ref.times_s <= run.t_s[-1] + 1e-9
        ours = on_times(run.t_s, (run.points_m[:, k] - points[k]) / MM, ref.times_s[keep])
        traces.append(Trace(f'{folder}: {label} displacement', 'mm', ref.times_s[keep], ours, ref.values[keep],
                            ('x', 'y', 'z'), vector=True))
    forces = read_probe_data(ref_dir / 'musclesForceNorm.raw')
    columns = next(p for p in read_probe_definitions(ref_dir / art)
                   if p.attached_file == 'musclesForceNorm.raw').component_names
    keep = forces.times_s <= run.t_s[-1] + 1e-9
    lines = [model.line_names.index(mirror_name(c) if mirrored else c) for c in columns]
    ours = on_times(run.t_s, run.tensions_N[:, lines], forces.times_s[keep])
    traces.append(Trace(f'{folder}: muscle forces', 'N', forces.times_s[keep], ours, forces.values[keep],
                        tuple(columns)))
    hyoid_mm = read_probe_data(ref_dir / 'hyoidDisp.raw').values
    notes = (f'excitation inputs: {", ".join(sorted(inputs))}'
             + (" (ArtiSynth's left/right names mirrored: its r muscles on our +x side)" if mirrored else ''),
             f'not represented (hyoid fixed here): {"; ".join(ignored) or "none"}',
             f"ArtiSynth's hyoid moved up to {np.linalg.norm(hyoid_mm, axis=1).max():.1f} mm (fixed in ours)",
             f'closer tone {drive.closer_tone:g}; maximum force scaled: '
             + (', '.join(f'{k} x {v:g}' for k, v in sorted(drive.force_scale.items())) or 'none'))
    return RunResult(folder, 'JawLarynxDemo (our hyoid fixed)', tuple(traces), notes, run)


def hingeopenchew(config: ModelConfig = JAW_LARYNX_DEMO, duration_s: float | None = None,
                  progress: Callable[[float], None] | None = None, drive: RecordedDrive = AS_RECORDED) -> RunResult:
    """``hingeopenchew``: hinge opening and chewing closure of the intact jaw (right bolus)."""
    return forward_run('hingeopenchew', '1hingeopenchew.art', config, duration_s, progress=progress, drive=drive)


def leftchew(config: ModelConfig = JAW_LARYNX_DEMO, duration_s: float | None = None,
             progress: Callable[[float], None] | None = None, muscle_sides: str = 'mirrored',
             drive: RecordedDrive = AS_RECORDED) -> RunResult:
    """``leftchew``: the Hannam et al. (2008) chewing cycle (bolus forces recorded), muscle sides mirrored.

    Its input probes are ``rightchew``'s with the left and right file names exchanged, while the
    recorded run behaves as if its ``r``-named muscles were on the +x side: its recorded passive
    forces fit our mirrored lines (:func:`jaw_tasks.validation.muscle_sides.side_test`: 0.12 N vs
    0.28 N as named) and so does its lateral excursion (x correlation 0.99 vs −0.96).
    ``muscle_sides='as_named'`` runs it as named (measured in the report).
    """
    return forward_run('leftchew', 'leftchew.art', config, duration_s, progress=progress, muscle_sides=muscle_sides,
                       drive=drive)
