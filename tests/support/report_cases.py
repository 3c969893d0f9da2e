"""Library runs recorded to bags and their report, shared by the analysis, capacity and CLI tests."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.serialization import serialize_message

from jaw_sim.meshes import load_model_mesh
from jaw_tasks.analysis.report import write_report
from jaw_tasks.bag.writer import BagWriter
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.tasks import Task, make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.markers import (
    FRAGMENT_MESH_NAME,
    SKULL_MESH_NAMES,
    MarkerBuilder,
    jaw_markers_cdr,
)
from jaw_tasks.ros.qos import MARKER_QOS, PUBLISHER_QOS, qos_profile_dict, time_msg
from jaw_tasks.wire.diagnostics import OK, controller_diagnostics_cdr, diagnostics_cdr
from jaw_tasks.wire.messages import (
    ACTIVATIONS,
    CLOCK,
    CONSTRAINT_FORCES,
    DIAGNOSTICS,
    GRAPH_TOPICS,
    MARKERS,
    MUSCLES,
    SIM_DIAGNOSTICS,
    STATE,
    TARGET_FORCES,
    TARGET_POSE,
    activations_cdr,
    clock_cdr,
    constraints_cdr,
    forces_cdr,
    muscles_cdr,
    odometry_cdr,
    pose_cdr,
    state_from_cdr,
    to_ns,
)

EXACT = 1e-9


#: Marker mesh sizes of the fixture. With the first defaults (a 717 kB skull message and 218 kB fragment
#: messages) the first burst exceeds Fast DDS's 512 kB shared-memory segment, and messages
#: published in the same burst are then sometimes lost to a subscriber in another process, even
#: though they are acknowledged (seen in tests/jaw_tasks/ros/test_replay.py; not with these sizes).
SKULL_TRIANGLES = 300


FRAGMENT_TRIANGLES = 500


@dataclass(frozen=True)
class LibraryRun:
    """A library run and the bag it was recorded into."""

    task: Task
    bag: Path
    series: TimeSeries
    incisor_body_m: np.ndarray


def _qos_yaml(qos) -> str:
    return yaml.safe_dump([qos_profile_dict(qos)], sort_keys=False)


def record_library_run(task: Task, folder: Path, *, marker_every: int = 10,
                       skip: dict[str, int] | None = None, exact_start: bool = False,
                       force_targets: bool | None = None) -> LibraryRun:
    """Run ``task`` in the library and record it in the graph's topic layout (jaw_tasks.wire.messages).

    ``skip`` maps a topic to a step whose message is left out (to make a damaged bag).
    ``force_targets``: write ``/jaw/target_constraint_forces`` (default: for clenches only, as the
    task streamer does; every topic's channel is registered either way).
    ``exact_start``: the simulator starts from the state its first ``/jaw/state`` message
    decodes to (the quaternion round trip changes the start posture by ~1e-13).
    """
    run = Run(task, RunConfig())
    model, h = run.model, run.config.h_s
    first_state = odometry_cdr(run.simulator.state, model.com_body_m, 0)
    if exact_start:
        run.simulator.reset(state_from_cdr(first_state, model.com_body_m)[1])
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    skull = {name: load_model_mesh(name, SKULL_TRIANGLES) for name in SKULL_MESH_NAMES}
    markers = MarkerBuilder(model.line_names, skull_meshes=skull, target_axes_origin_m=incisor_b,
                            fragment_mesh=load_model_mesh(FRAGMENT_MESH_NAME, FRAGMENT_TRIANGLES))
    skip = skip or {}
    with BagWriter(folder) as bag:
        for topic, type_name in GRAPH_TOPICS.items():
            bag.add_topic(topic, type_name, _qos_yaml(MARKER_QOS if topic == MARKERS else PUBLISHER_QOS))

        def write(topic: str, t_ns: int, data: bytes, step: int) -> None:
            if skip.get(topic) != step:  # zero-padded to 4 bytes, as DDS delivers it to another process
                bag.write(topic, data + bytes(-len(data) % 4), t_ns)

        write(MARKERS, 0, serialize_message(markers.static_markers(time_msg(0))), -1)
        first = run.target().frame
        write(TARGET_POSE, 0, pose_cdr(first.R, first.p_m, 0), -1)
        held = 0
        for i in range(task.n_steps(h)):
            state = run.simulator.state
            t_ns = to_ns(state.t_s)
            record, control = run.step()
            next_ns = to_ns(record.t_s + h)
            held += control.held
            write(CLOCK, t_ns, clock_cdr(t_ns), i)
            write(STATE, t_ns, first_state if i == 0 else odometry_cdr(state, model.com_body_m, t_ns), i)
            write(MUSCLES, t_ns, muscles_cdr(record, model.line_names, t_ns), i)
            write(CONSTRAINT_FORCES, t_ns, constraints_cdr(record, model.constraint_names, t_ns), i)
            write(ACTIVATIONS, t_ns, activations_cdr(model.activation_names, record.activations, t_ns), i)
            write(DIAGNOSTICS, t_ns, controller_diagnostics_cdr(control, t_ns, held_steps=held, failed_steps=0,
                                                                constraint_names=model.constraint_names), i)
            target = task.target(record.t_s + h, h).frame
            write(TARGET_POSE, t_ns, pose_cdr(target.R, target.p_m, next_ns), i)
            if task.is_clench if force_targets is None else force_targets:
                write(TARGET_FORCES, t_ns, forces_cdr(task.target(record.t_s, h).constraint_forces_N, next_ns), i)
            write(SIM_DIAGNOSTICS, t_ns, diagnostics_cdr('simulator', OK, 'stepping', t_ns, {'step': i}), i)
            if i % marker_every == 0:
                frame = task.target(record.t_s, h).frame
                write(MARKERS, t_ns, jaw_markers_cdr(markers, model, record, t_ns, (frame.R, frame.p_m)), i)
    return LibraryRun(task, folder, run.builder.build(), incisor_body_m=incisor_b)


@pytest.fixture(scope='session')
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, LibraryRun]:
    """A movement and a clench, each recorded into a bag."""
    folder = tmp_path_factory.mktemp('bags')
    return {name: record_library_run(make_task(name, duration_s=0.3), folder / name)
            for name in ('open_to_close', 'clench_dev15')}


@pytest.fixture(scope='session')
def report(runs: dict[str, LibraryRun], tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp('report')
    return write_report([r.bag for r in runs.values()], out)


def _truncate(run: LibraryRun) -> Path:
    mcap = next(run.bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])
    return mcap
