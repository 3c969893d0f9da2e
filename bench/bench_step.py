"""Benchmark of the library closed-loop step against MuJoCo (issue 14, target 1: <= 5x).

Run: ``./run.sh bench`` or ``python bench/bench_step.py`` (~40 s). In one run, interleaved in
rounds so that the machine's speed changes hit every row alike:

* the yardstick: ``mujoco.mj_step`` of an in-memory MJCF of the same size (1 free body, 14
  spatial tendons from skull sites to jaw sites, 14 muscle actuators, gravity, h = 1 ms);
* the closed-loop step (controller ``compute`` + simulator ``step``, the state and target made
  before the clock starts) over REST->OPEN and a clench at DEV15 (500 + 500 steps), median per
  round, for the reference path with daqp, the fused path with daqp and the fused path with the
  compiled active-set QP (``active_set``), and the compiled loop (``kernel='compiled'``: every step
  of a task in one compiled call; per step its in-kernel wall time of the whole step: state as
  received, target checks, controller, QP, simulator, row);
* the ratio of each to the yardstick, median over rounds;
* the default path (``RunConfig()``: ``kernel='compiled'``, ``active_set``) as ``jaw-lab run
  rest_to_open --no-ros`` runs it: its marginal step (the loop's wall time per step) and its set-up
  (task with its REST posture, ``Run``, the loop's arguments and targets) for the model of a
  previous run (REST cached) and for a new ``ModelConfig`` (REST settled), each against the yardstick
  of its round and against the run's own loop (target: set-up <= the loop); and, once, the first run
  in a fresh process (numba loading its cached kernels), phase by phase;
* the whole ``run_task`` per step in thread CPU time (set-up, target sampling, steps, rows, series) of
  the fused path and of the compiled loop, and the target sampling it includes.

Then where the time of the fused step goes (and, below it, of the compiled loop's step): each piece
called alone, warm, on a REST->OPEN state (its caches hot, unlike in the loop), as a multiple of the
yardstick. Then the QP agreement
on the 1,000 recorded problems (the fused run's): max |x - x_BVLS| of
daqp and active_set and max |x_daqp - x_active_set|, with iterations and failures; and the compiled
loop's activations against daqp and BVLS on the compiled loop's own problems.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).parent))
from bench_qp import reference_solution
from bench_sim import timed

from jaw_inverse.fused import control_kernel, problem_kernel
from jaw_inverse.qp.active_set import monotonic_s, solve_from
from jaw_inverse.qp.problem import BoxQP
from jaw_inverse.qp.registry import make_solver
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import check_target
from jaw_sim.fused import step_kernel
from jaw_sim.kernels import integrate, linear_response, prepare_step, solve_kkt_split
from jaw_sim.model import ModelConfig
from jaw_sim.so3_kernels import through_quaternion
from jaw_tasks.core.compiled_loop import CompiledLoop, _sample_by_calls, sample_targets
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.tasks import make_task

TASKS = ('rest_to_open', 'clench_dev15')
ROUNDS = 3
MUJOCO_STEPS = 3000
PATHS = {  # label: (kernel, solver)
    'reference (daqp)': ('reference', 'daqp'),
    'fused (daqp)': ('fused', 'daqp'),
    'fused (active_set)': ('fused', 'active_set'),
}


def mujoco_model() -> mujoco.MjModel:
    """1 free body and 14 muscle actuators on spatial tendons, built in memory."""
    rng = np.random.default_rng(0)
    skull = rng.uniform(-0.05, 0.05, (14, 3)) + [0.0, 0.0, 0.06]
    jaw = rng.uniform(-0.03, 0.03, (14, 3))
    sites_world = ''.join(f'<site name="s{i}" pos="{p[0]} {p[1]} {p[2]}"/>' for i, p in enumerate(skull))
    sites_jaw = ''.join(f'<site name="j{i}" pos="{p[0]} {p[1]} {p[2]}"/>' for i, p in enumerate(jaw))
    tendons = ''.join(f'<spatial name="t{i}"><site site="s{i}"/><site site="j{i}"/></spatial>' for i in range(14))
    rest = np.linalg.norm(skull - jaw, axis=1)
    muscles = ''.join(f'<muscle name="m{i}" tendon="t{i}" force="100" lengthrange="{0.5 * r} {1.5 * r}"/>'
                      for i, r in enumerate(rest))
    xml = f"""<mujoco><option timestep="0.001" gravity="0 0 -9.81"/>
      <worldbody>{sites_world}
        <body name="jaw"><freejoint/><geom type="box" size="0.04 0.04 0.02" mass="0.2"/>{sites_jaw}</body>
      </worldbody><tendon>{tendons}</tendon><actuator>{muscles}</actuator></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def time_mujoco(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Median µs of one ``mj_step`` (activations 0.2, state reset every 100 steps)."""
    data.ctrl[:] = 0.2
    samples = np.empty(MUJOCO_STEPS)
    for i in range(MUJOCO_STEPS):
        if i % 100 == 0:
            mujoco.mj_resetData(model, data)
            data.ctrl[:] = 0.2
        t0 = time.perf_counter()
        mujoco.mj_step(model, data)
        samples[i] = time.perf_counter() - t0
    return 1e6 * float(np.median(samples))


def time_closed_loop(kernel: str, solver: str, problems: list | None = None) -> tuple[float, float, float]:
    """Median µs of compute + step, of compute alone and of the QP solve, over both tasks."""
    loop, compute, qp = [], [], []
    for name in TASKS:
        task = make_task(name)
        run = Run(task, RunConfig(kernel=kernel, controller=ControllerConfig(solver=solver)))
        controller, simulator, com_b = run.controller, run.simulator, run.model.com_body_m
        for _ in range(task.n_steps(run.config.h_s)):
            target = run.target()
            state = simulator.state.as_received(com_b)
            t0 = time.perf_counter()
            control = controller.compute(state, target)
            t1 = time.perf_counter()
            simulator.step(control.activations)
            t2 = time.perf_counter()
            loop.append(t2 - t0)
            compute.append(t1 - t0)
            qp.append(control.solution.solve_time_s)
            if problems is not None:
                problems.append((name, control.problem))
    return tuple(1e6 * float(np.median(x)) for x in (loop, compute, qp))  # type: ignore[return-value]


COMPILED = 'compiled loop (active_set)'
DEFAULT_TASK = 'rest_to_open'
#: A fresh process's first default run, phase by phase (printed as JSON by a child process).
FIRST_RUN = """
import json, time
t0 = time.perf_counter()
from jaw_tasks.core.compiled_loop import CompiledLoop
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.tasks import make_task
t1 = time.perf_counter()
task = make_task('rest_to_open')
run = Run(task, RunConfig())
loop = CompiledLoop(run, task.n_steps(run.config.h_s))
t2 = time.perf_counter()
loop.advance(1)
t3 = time.perf_counter()
loop.advance(loop.n)
t4 = time.perf_counter()
print(json.dumps({'imports': t1 - t0, 'setup': t2 - t1, 'first_step': t3 - t2, 'loop': t4 - t3, 'n': loop.n - 1}))
"""


def time_default_run(model_config: ModelConfig) -> tuple[float, float, int]:
    """CPU s of the default ``run_task``'s set-up and of its loop, and its steps, for REST->OPEN.

    Set-up: what :func:`run_task` does before the first step (the task with its REST posture,
    ``Run``, the compiled loop's arguments and sampled targets); loop: every step (one compiled call).
    Thread CPU time, as for the whole runs below: on a loaded machine the wall time of a 10-40 ms
    phase is mostly waiting for a CPU.
    """
    t0 = time.thread_time()
    task = make_task(DEFAULT_TASK, model_config)
    run = Run(task, RunConfig(model=model_config))
    loop = CompiledLoop(run, task.n_steps(run.config.h_s))
    t1 = time.thread_time()
    loop.advance(loop.n)
    t2 = time.thread_time()
    loop.series()
    return t1 - t0, t2 - t1, loop.n


def first_run_in_a_fresh_process() -> dict[str, float]:
    """Phases of the first default run in a new Python process (numba loads its cached kernels), s."""
    out = subprocess.run([sys.executable, '-c', FIRST_RUN], check=True, capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    return json.loads(out.stdout.strip().splitlines()[-1])


def print_default_path(samples: list[dict[str, tuple[float, float, int]]], yard: list[float]) -> None:
    """The default path's marginal step and set-up, each as a ratio to the same round's yardstick."""
    print(f'{"default run_task (RunConfig()), REST->OPEN":44}{"value":>10}{"x MuJoCo":>10}{"x loop":>8}'
          f'{"target":>10}')
    loop_us = [1e6 * s['same model'][1] / s['same model'][2] for s in samples]
    print(f'{"marginal step (loop CPU / steps), µs":44}{np.median(loop_us):>10.1f}'
          f'{np.median([u / y for u, y in zip(loop_us, yard)]):>10.1f}{"":>8}{"<= 5x":>10}')
    for label in ('same model', 'new ModelConfig'):  # CPU ms
        setup_us = [1e6 * s[label][0] for s in samples]
        per_loop = [s[label][0] / s['same model'][1] for s in samples]
        print(f'{"set-up, " + label + ", ms":44}{1e-3 * np.median(setup_us):>10.2f}'
              f'{np.median([u / y for u, y in zip(setup_us, yard)]):>10.0f}{np.median(per_loop):>8.2f}'
              f'{"<= 1 loop":>10}')
    first = first_run_in_a_fresh_process()
    print(f'{"first run in a fresh process: set-up, wall ms":44}{1e3 * first["setup"]:>10.1f}{"":>10}'
          f'{first["setup"] / first["loop"]:>8.1f}  (imports {1e3 * first["imports"]:.0f} ms, first step '
          f'{1e3 * first["first_step"]:.0f} ms: numba loads the cached kernels once per process)')


def compiled_run(name: str) -> CompiledLoop:
    """A compiled loop of task ``name`` run to its end (targets sampled first)."""
    task = make_task(name)
    run = Run(task, RunConfig(kernel='compiled', controller=ControllerConfig(solver='active_set')))
    loop = CompiledLoop(run, task.n_steps(run.config.h_s))
    loop.advance(loop.n)
    return loop


def time_compiled() -> tuple[float, float, float]:
    """Median µs of the compiled loop's whole step, of its controller part and of its QP, over both tasks."""
    loops = [compiled_run(name) for name in TASKS]
    return tuple(1e6 * float(np.median(np.concatenate([loop.rows[c] for loop in loops])))  # type: ignore[return-value]
                 for c in ('step_time_s', 'compute_time_s', 'qp_solve_time_s'))


def time_run_task(kernel: str) -> tuple[float, float]:
    """CPU µs per step of a whole ``run_task`` (both tasks), and of the target sampling it includes.

    Thread CPU time, not wall time: a whole run (15-500 ms) on a machine loaded 8x over waits for a
    CPU for a large and varying part of its wall time. The fused path calls ``Task.target`` per step
    (timed alone here by sampling every step that way); the compiled loop samples them in one
    compiled call (:func:`sample_targets`).
    """
    steps, total, sampling = 0, 0.0, 0.0
    for name in TASKS:
        task = make_task(name)
        config = RunConfig(kernel=kernel, controller=ControllerConfig(solver='active_set'))
        t0 = time.thread_time()
        series = run_task(task, config)
        total += time.thread_time() - t0
        steps += series.n
        run = Run(task, config)
        sample = sample_targets if kernel == 'compiled' else _sample_by_calls
        t0 = time.thread_time()
        sample(run, series.n)
        sampling += time.thread_time() - t0
    return 1e6 * total / steps, 1e6 * sampling / steps


def timed_us(fun, n: int = 2000) -> float:
    """Median µs of ``fun()`` called ``n`` times in a row (after untimed warm-up calls)."""
    return timed(fun, n)[0]


def _mid_movement():  # type: ignore[no-untyped-def]
    """REST->OPEN (active_set) run to step 250: the run, its controller and simulator, the state and target there."""
    run = Run(make_task('rest_to_open'), RunConfig(controller=ControllerConfig(solver='active_set')))
    for _ in range(250):
        run.step()
    sim = run.simulator
    return run, run.controller, sim, sim.state.as_received(run.model.com_body_m), run.target()


def pieces() -> list[tuple[str, float]]:
    """µs of each piece of the fused closed-loop step (active_set), alone, at step 250 of REST->OPEN."""
    run, ctl, sim, state, target = _mid_movement()
    a, h, cfg = ctl.previous_activations, run.config.h_s, ctl.config
    static = sim.evaluator._static
    ev = sim.evaluate()
    active = ~sim.unilateral
    impulse, free = (h * (ev.A @ a))[:, None], np.ones(1)
    args = ctl._kernel_args(state, target)
    solver = ctl._solver
    qp_args = (ctl.lower, ctl.upper, a.copy(), solver._side.copy(), True, solver.active_tol, solver.max_iter,
               solver.dual_tol, solver._work, np.zeros(2, dtype=np.int64))
    out = control_kernel(*args, *qp_args)
    s = sim.state
    step_args = (s.R, s.com_m, s.v_m_s, s.omega_rad_s, h, sim.model.mass_kg, *static, a, sim._active, sim.unilateral,
                 -1e-9, 1 + 1e-9)
    return [
        ('controller.compute (whole)', timed_us(lambda: ctl.compute(state, target))),
        ('  check_target (Python + kernel)', timed_us(lambda: check_target(
            target, ctl.model.constraint_names, max_displacement_m=cfg.max_target_displacement_m,
            max_force_N=cfg.max_target_force_N, reference_point_m=ctl._incisor_b))),
        ('  kernel arguments (Python)', timed_us(lambda: ctl._kernel_args(state, target))),
        ('  control_kernel (one call)', timed_us(lambda: control_kernel(*args, *qp_args))),
        ('    prepare_step (evaluation)', timed_us(lambda: prepare_step(*args[:16]))),
        ('    linear_response (KKT, 14 rhs, LAPACK)', timed_us(lambda: linear_response(
            ev.M_hat, ev.G, ev.rhs_free, ev.g, ev.A, h, active))),
        ('  BoxQP of the result (Python)', timed_us(lambda: BoxQP(out[:169].reshape(13, 13), out[169:182],
                                                                   ctl.lower, ctl.upper))),
        ('simulator.step (whole)', timed_us(lambda: (sim.reset(s), sim.step(a)))),
        ('  step_kernel (one call)', timed_us(lambda: step_kernel(*step_args))),
        ('    KKT solve, 1 rhs (LAPACK)', timed_us(lambda: solve_kkt_split(
            ev.M_hat, ev.G, ev.rhs_free, ev.g, impulse, free, active))),
        ('    integrate (SE(3))', timed_us(lambda: integrate(s.R, s.com_m, s.twist, h))),
    ]


@numba.njit
def _repeat(kernel, samples, args, clock):  # type: ignore[no-untyped-def]
    """``kernel(*args)`` once per entry of ``samples``, each call's time (s) into it; from compiled code."""
    for i in range(samples.shape[0]):
        start = monotonic_s(clock)
        kernel(*args)
        samples[i] = monotonic_s(clock) - start


def in_kernel_us(kernel, *args, n: int = 2000) -> float:  # type: ignore[no-untyped-def]
    """Median µs of one call of ``kernel`` from compiled code, as the compiled loop calls it.

    Medians of single calls, not means of a loop: on a loaded machine a mean includes the times the
    process waits for a CPU (load 16 on 2 CPUs: 2x the median).
    """
    clock, samples = np.zeros(2, dtype=np.int64), np.empty(n)
    _repeat(kernel, samples[:10], args, clock)
    _repeat(kernel, samples, args, clock)
    return 1e6 * float(np.median(samples))


def compiled_pieces(step_us: float, compute_us: float, qp_us: float) -> list[tuple[str, float]]:
    """Where the compiled loop's step goes: its medians in the loop, and each piece called from compiled code."""
    run, ctl, sim, state, target = _mid_movement()
    a, h, solver, s = ctl.previous_activations, run.config.h_s, ctl._solver, sim.state
    args = ctl._kernel_args(state, target)
    qp_args = (ctl.lower, ctl.upper, a.copy(), solver._side.copy(), True, solver.active_tol, solver.max_iter,
               solver.dual_tol, solver._work, np.zeros(2, dtype=np.int64))
    out = control_kernel(*args, *qp_args)
    P, q = out[:169].reshape(13, 13).copy(), out[169:182].copy()
    static = sim.evaluator._static
    step_args = (s.R, s.com_m, s.v_m_s, s.omega_rad_s, h, sim.model.mass_kg, *static, a, sim._active,
                 sim.unilateral, -1e-9, 1 + 1e-9)
    ev = sim.evaluate()
    active = ~sim.unilateral
    impulse, free = (h * (ev.A @ a))[:, None], np.ones(1)
    problem = in_kernel_us(problem_kernel, *args)
    step = in_kernel_us(step_kernel, *step_args)
    return [
        ('compiled loop step (median in the loop)', step_us),
        ('  controller part (as received .. QP)', compute_us),
        ('    problem_kernel (from compiled code)', problem),
        ('      prepare_step (evaluation)', in_kernel_us(prepare_step, *args[:16])),
        ('      linear_response (KKT, 14 rhs, LAPACK)', in_kernel_us(
            linear_response, ev.M_hat, ev.G, ev.rhs_free, ev.g, ev.A, h, active)),
        ('    box QP, hot start (median in the loop)', qp_us),
        ('    through_quaternion (as received)', in_kernel_us(through_quaternion, s.R)),
        ('  simulator part + row (difference)', step_us - compute_us),
        ('    step_kernel (from compiled code)', step),
        ('      prepare_step (evaluation)', in_kernel_us(prepare_step, *step_args[:16])),
        ('      KKT solve, 1 rhs (LAPACK)', in_kernel_us(
            solve_kkt_split, ev.M_hat, ev.G, ev.rhs_free, ev.g, impulse, free, active)),
        ('      integrate (SE(3))', in_kernel_us(integrate, s.R, s.com_m, s.twist, h)),
        ('  the rest: checks, QP start, row (difference)', step_us - problem - qp_us - step),
        ('  (QP alone, hot, from compiled code)', in_kernel_us(
            solve_from, P, q, ctl.lower, ctl.upper, a.copy(), solver._side.copy(), np.zeros(13), True,
            solver.active_tol, solver.max_iter, solver.dual_tol, solver._work)),
    ]


def compiled_agreement() -> None:
    """The compiled loop's activations against daqp and BVLS on the compiled loop's own problems.

    The problems are the fused (active_set) run's, which is the compiled loop's bit for bit (tested).
    """
    print(f'{"compiled loop QPs (its own problems)":40}{"|cl-daqp|":>13}{"|cl-BVLS|":>11}{"|daqp-BVLS|":>13}')
    for name in TASKS:
        loop = compiled_run(name)
        run = Run(make_task(name), RunConfig(controller=ControllerConfig(solver='active_set')))
        daqp, x_d = make_solver('daqp', 13), None
        err_cd = err_cb = err_db = 0.0
        for i in range(loop.n):
            _, control = run.step()
            assert np.array_equal(control.activations, loop.rows['activation'][i]), (name, i)
            ref = reference_solution(control.problem)
            sd = daqp.solve(control.problem, warm_start=x_d)
            x_d = sd.x
            lb, ub, a_c = control.problem.lb, control.problem.ub, loop.rows['activation'][i]
            err_cd = max(err_cd, float(np.abs(a_c - sd.x.clip(lb, ub)).max()))
            err_cb = max(err_cb, float(np.abs(a_c - ref.clip(lb, ub)).max()))
            err_db = max(err_db, float(np.abs(sd.x - ref).max()))
        label = f'{name} ({loop.n} problems)'
        print(f'{label:40}{err_cd:>13.1e}{err_cb:>11.1e}{err_db:>13.1e}')


def qp_agreement(problems: list) -> None:
    """Print the agreement of daqp, active_set and BVLS on the recorded problems, per task."""
    print(f'{"QP agreement on the recorded problems":40}{"|daqp-BVLS|":>13}{"|as-BVLS|":>11}{"|daqp-as|":>11}'
          f'{"iter med/max":>14}{"!found":>8}')
    for name in TASKS:
        mine = [p for task, p in problems if task == name]
        daqp, active = make_solver('daqp', 13), make_solver('active_set', 13)
        x_d = x_a = None
        err_d = err_a = err_da = 0.0
        iterations, failures = [], 0
        for problem in mine:
            ref = reference_solution(problem)
            sd = daqp.solve(problem, warm_start=x_d)
            sa = active.solve(problem, warm_start=x_a)
            x_d, x_a = sd.x, sa.x
            failures += (not sd.found) + (not sa.found)
            iterations.append(sa.iterations)
            err_d = max(err_d, float(np.abs(sd.x - ref).max()))
            err_a = max(err_a, float(np.abs(sa.x - ref).max()))
            err_da = max(err_da, float(np.abs(sd.x - sa.x).max()))
        label = f'{name} ({len(mine)} problems)'
        print(f'{label:40}{err_d:>13.1e}{err_a:>11.1e}{err_da:>11.1e}'
              f'{f"{np.median(iterations):.0f}/{max(iterations)}":>14}{failures:>8}')


def main() -> None:
    """Print the tables."""
    model = mujoco_model()
    data = mujoco.MjData(model)
    for kernel, solver in PATHS.values():  # compile and warm
        time_closed_loop(kernel, solver)
    time_compiled()
    yard, rows = [], {label: [] for label in (*PATHS, COMPILED)}
    problems: list = []
    whole: dict[str, list[tuple[float, float]]] = {'fused': [], 'compiled': []}
    default: list[dict[str, tuple[float, float, int]]] = []
    time_default_run(ModelConfig())  # the REST of the default model cached, as from a previous run
    for r in range(ROUNDS):
        yard.append(time_mujoco(model, data))
        # a model configuration no run has used (its REST settles), then the default one again (cached)
        default.append({'new ModelConfig': time_default_run(ModelConfig(muscle_damping_Ns_per_m=1.0 + 1e-3 * (r + 1))),
                        'same model': time_default_run(ModelConfig())})
        for label, (kernel, solver) in PATHS.items():
            rows[label].append(time_closed_loop(kernel, solver, problems if r == 0 and kernel == 'fused'
                                                and solver == 'daqp' else None))
        rows[COMPILED].append(time_compiled())
        for kernel, samples in whole.items():
            samples.append(time_run_task(kernel))
    ys = float(np.median(yard))
    print(f'MuJoCo yardstick: mj_step, 1 free body + 14 muscles (nu={model.nu}, ntendon={model.ntendon}): '
          f'{ys:.1f} µs median over {ROUNDS} rounds ({min(yard):.1f}..{max(yard):.1f})')
    print_default_path(default, yard)
    print()
    print(f'{"closed-loop step (compute + step), µs":40}{"step":>8}{"compute":>9}{"QP":>7}{"x MuJoCo":>10}'
          f'{"target":>8}')
    for label, samples in rows.items():
        loop, compute, qp = (float(np.median([s[i] for s in samples])) for i in range(3))
        ratio = float(np.median([s[0] / y for s, y in zip(samples, yard)]))
        print(f'{label:40}{loop:>8.1f}{compute:>9.1f}{qp:>7.1f}{ratio:>10.1f}{"<= 5":>8}')
    ref = float(np.median([s[0] for s in rows['reference (daqp)']]))
    fused = float(np.median([s[0] for s in rows['fused (active_set)']]))
    new = float(np.median([s[0] for s in rows[COMPILED]]))
    print(f'{"=> speed-up fused (active_set) / reference":40}{ref / fused:>8.2f}')
    print(f'{"=> speed-up compiled loop / fused (as)":40}{fused / new:>8.2f}')
    print(f'{"=> speed-up compiled loop / reference":40}{ref / new:>8.2f}')
    print()
    print(f'{"whole run_task per step (active_set), CPU µs":44}{"run":>8}{"targets":>9}{"x MuJoCo":>10}')
    for kernel, samples in whole.items():
        total, sampling = (float(np.median([s[i] for s in samples])) for i in range(2))
        print(f'{kernel:44}{total:>8.1f}{sampling:>9.1f}{total / ys:>10.1f}')
    totals = {kernel: float(np.median([s[0] for s in samples])) for kernel, samples in whole.items()}
    print(f'{"=> speed-up of the whole run, compiled / fused":44}{totals["fused"] / totals["compiled"]:>8.2f}')
    print()
    print(f'{"where the fused step goes (alone, warm)":44}{"µs":>8}{"x MuJoCo":>10}')
    for label, us in pieces():
        print(f'{label:44}{us:>8.1f}{us / ys:>10.1f}')
    print()
    print(f'{"where the compiled loop step goes":44}{"µs":>8}{"x MuJoCo":>10}')
    compute_new, qp_new = (float(np.median([s[i] for s in rows[COMPILED]])) for i in (1, 2))
    for label, us in compiled_pieces(new, compute_new, qp_new):
        print(f'{label:44}{us:>8.1f}{us / ys:>10.1f}')
    print()
    qp_agreement(problems)
    compiled_agreement()


if __name__ == '__main__':
    main()
