"""The simulator node's late-step marks and periodic diagnostics, in a real graph run (simulator, recorder and a
controller stand-in that answers chosen states one state late), read back by the analysis."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.analysis.report import write_report
from jaw_tasks.analysis.series import late_step_marks, series_from_bag
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.postures import posture
from jaw_tasks.core.summary import summarize
from jaw_tasks.ros.replay import open_loop
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import OK, WARN, diagnostics_cdr, diagnostics_from_cdr

H_S = 0.005
H_NS = 5_000_000
N_STEPS = 120
PERIOD_S = 0.1
#: States answered only when the next state arrives: each of their steps is late for certain (the
#: answer cannot come before the step it answers has been taken). 50-53: a burst of 4.
DELAYED = frozenset({3, 13, 23, 33, 50, 51, 52, 53, 77, 101})
#: The stand-in's diagnostics values (the analysis reads these columns).
STAND_IN_QP = {'held': 0, 'qp_iterations': 0, 'qp_solve_time_s': 0.0, 'compute_time_s': 0.0}


def _nodes(lock_step: bool) -> dict[str, type]:
    """Node classes: the simulator, the recorder, the controller stand-in and an idle target source."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from jaw_tasks.ros.env import wait_for_acks
    from jaw_tasks.ros.nodes.recorder import RecorderNode
    from jaw_tasks.ros.nodes.simulator import SimulatorNode
    from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos

    names = build_model().activation_names
    rest = posture('REST')

    class DelayingController(Node):
        """Answers every state with activations 0.02 (k mod 5) for state k (and the REST target and a diagnostics
        message, as the controller would); a state in DELAYED only when the next state arrives."""

        def __init__(self, **kwargs: Any) -> None:
            super().__init__('inverse_controller', **kwargs)
            self.error: str | None = None
            self.published = {m.ACTIVATIONS: 0, m.TARGET_POSE: 0, m.DIAGNOSTICS: 0}
            self.pending: list[int] = []
            self.delayed_ns: list[int] = []
            self._pub = self.create_publisher(JointState, m.ACTIVATIONS, PUBLISHER_QOS)
            self._target = self.create_publisher(PoseStamped, m.TARGET_POSE, PUBLISHER_QOS)
            self._diag = self.create_publisher(DiagnosticArray, m.DIAGNOSTICS, PUBLISHER_QOS)
            self.create_subscription(Odometry, m.STATE, self.on_state, subscriber_qos(lock_step), raw=True)

        done = False

        def on_state(self, data: bytes) -> None:
            t_ns = m.cdr_stamp_ns('nav_msgs/msg/Odometry', data) or 0
            for held in self.pending:
                self._answer(held)
            self.pending = []
            if not lock_step and round(t_ns / H_NS) in DELAYED:
                self.pending.append(t_ns)
                self.delayed_ns.append(t_ns)
            else:
                self._answer(t_ns)

        def _answer(self, t_ns: int) -> None:
            self._target.publish(m.pose_cdr(rest.R, rest.p_m, t_ns))
            self._diag.publish(diagnostics_cdr('inverse_controller', OK, 'optimal', t_ns, STAND_IN_QP))
            level = 0.02 * (round(t_ns / H_NS) % 5)  # each answer differs from the previous one
            self._pub.publish(m.activations_cdr(names, np.full(len(names), level), t_ns))
            for topic in self.published:
                self.published[topic] += 1

        def finish(self) -> None:
            wait_for_acks((self._target, self._diag, self._pub))

    class IdleSource(Node):
        def __init__(self, **kwargs: Any) -> None:
            super().__init__('idle_source', **kwargs)
            self.error, self.published, self.done = None, {}, True

        def finish(self) -> None:
            return None

    return {'recorder': RecorderNode, 'inverse_controller': DelayingController, 'idle_source': IdleSource,
            'simulator': SimulatorNode}


def run(tmp_path: Path, lock_step: bool) -> tuple[Any, Path]:
    from jaw_tasks.ros.in_process import run_in_process

    bag = tmp_path / 'bag'
    params = {'recorder': {'use_sim_time': True, 'bag_path': str(bag), 'lock_step': lock_step},
              'inverse_controller': {}, 'idle_source': {},
              'simulator': {'use_sim_time': True, 'h_s': H_S, 'lock_step': lock_step, 'duration_s': N_STEPS * H_S,
                            'min_subscribers': 2, 'marker_rate_hz': 0.0, 'clock_period_s': 10 * H_S,
                            'diagnostics_period_s': PERIOD_S}}
    outcome = run_in_process(_nodes(lock_step), params, 60.0, source='idle_source')
    assert outcome.errors == []
    return outcome, bag


@pytest.mark.ros
def test_real_time_late_steps_are_marked_per_step_and_counted_periodically(tmp_path: Path) -> None:
    outcome, bag = run(tmp_path, lock_step=False)
    sim, controller = outcome.nodes['simulator'], outcome.nodes['inverse_controller']
    assert sim.steps == N_STEPS
    delayed = set(controller.delayed_ns)
    assert len(delayed) == len(DELAYED)
    contents = read_bag(bag)
    marks, held = late_step_marks(contents)
    assert len(marks) == sim.late_steps == outcome.published[m.SIM_LATE_STEPS] >= len(DELAYED)
    assert delayed <= set(marks.tolist())  # every step without its answer is marked, at its start time
    assert (held < marks).all()  # it applied an earlier state's answer (which one: the open-loop replay below)
    diagnostics = [diagnostics_from_cdr(r.data) for r in contents.records[m.SIM_DIAGNOSTICS]]
    periodic, final = diagnostics[:-1], diagnostics[-1]
    period_steps = round(PERIOD_S / H_S)
    assert final.message == 'finished' and int(final.values['late_steps']) == sim.late_steps
    assert [int(d.values['steps']) for d in periodic] == list(range(period_steps, N_STEPS, period_steps))
    late_so_far = [int(d.values['late_steps']) for d in diagnostics]
    assert late_so_far == sorted(late_so_far)  # non-decreasing
    in_period = [int(d.values['late_steps_in_period']) for d in diagnostics]
    assert sum(in_period) == sim.late_steps and np.array_equal(np.cumsum(in_period), late_so_far)
    assert all((d.level == WARN) == (k > 0) for d, k in zip(periodic, in_period))
    for d in diagnostics:  # never faster than the wall clock (a late first step would let the next ones catch up)
        rate, wall = float(d.values['step_rate_hz']), float(d.values['stepping_wall_time_s'])
        assert rate < 1.15 / H_S and rate == pytest.approx((int(d.values['steps']) - 1) / wall, rel=1e-12), d.values
    # analysis: a late flag per step, the summary and the report
    series = series_from_bag(contents, h_s=H_S)
    flagged = np.round(series['t_s'][series['late'] > 0] * 1e9).astype(np.int64)
    np.testing.assert_array_equal(flagged, marks)  # every late step has its (late) answer's row
    summary = summarize(series)['late_steps']
    assert summary['count'] == sim.late_steps and summary['longest_burst'] >= 4
    write_report([bag], tmp_path / 'report')
    assert f'{sim.late_steps} ({summary["longest_burst"]})' in (tmp_path / 'report' / 'report.md').read_text()
    # open-loop replay: each late step replays with the answer its mark names, and that is what the simulator applied
    assert open_loop(contents).max_deviation_m < 1e-9
    naive = Simulator(build_model(), H_S, posture('REST').state(build_model()))
    deviation = [np.linalg.norm(naive.step(a).incisor_m - x) for a, x in zip(series['activation'], series['incisor_m'])]
    assert max(deviation) > 1e-6  # replaying each row's own answer at the late steps is not the run


@pytest.mark.ros
def test_lock_step_diagnostics_every_period_and_no_late_step(tmp_path: Path) -> None:
    outcome, bag = run(tmp_path, lock_step=True)
    contents = read_bag(bag)
    diagnostics = [diagnostics_from_cdr(r.data) for r in contents.records[m.SIM_DIAGNOSTICS]]
    assert [(d.values['steps'], d.message, d.level) for d in diagnostics] == [
        *((str(k), 'running', OK) for k in range(20, N_STEPS, 20)), (str(N_STEPS), 'finished', OK)]
    assert [d.t_ns for d in diagnostics] == [k * H_NS for k in range(20, N_STEPS + 1, 20)]
    assert outcome.published[m.SIM_LATE_STEPS] == 0 and len(late_step_marks(contents)[0]) == 0
    assert series_from_bag(contents, h_s=H_S)['late'].sum() == 0
