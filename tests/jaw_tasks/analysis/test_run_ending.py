"""jaw_tasks.analysis.run_ending: how a run ended, from a bag written by the project's bag writer.

The bags hold the messages the nodes publish (their own encoders): 10 steps, 3 late-step marks, a
periodic simulator diagnostics saying 0 late steps (the count must come from the marks), the
controller's answers with their counts, and either a clean finish or the controller's stop and the
simulator's final ``stopped``; a third bag lacks the final diagnostics (a killed simulator).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from jaw_tasks.analysis.run_ending import run_ending
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.writer import BagWriter
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import ERROR, OK, controller_diagnostics_cdr, diagnostics_cdr

H_NS = 1_000_000
TYPES = {m.MUSCLES: 'sensor_msgs/msg/JointState', m.SIM_LATE_STEPS: 'sensor_msgs/msg/TimeReference',
         m.SIM_DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray', m.DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray'}


def _bag(folder: Path, ending: str | None) -> Path:
    """10 steps (3 of them late); the controller answered 7 of 11 states; ``ending``: the final diagnostics."""
    with BagWriter(folder) as bag:
        for topic, type_name in TYPES.items():
            bag.add_topic(topic, type_name)
        log = iter(range(1, 10_000))
        for i in range(10):
            bag.write(m.MUSCLES, m.joint_state_cdr(['RAT'], i * H_NS, [0.05], [0.0], [1.0]), next(log))
        for i in (2, 3, 7):
            bag.write(m.SIM_LATE_STEPS, m.late_step_cdr(i * H_NS, (i - 1) * H_NS), next(log))
        bag.write(m.SIM_DIAGNOSTICS, diagnostics_cdr('simulator', OK, 'running', 5 * H_NS,
                                                     {'steps': 5, 'late_steps': 0}), next(log))
        counts = {'states_sent': '11', 'states_answered': '7', 'states_dropped': '4', 'answer_rate': repr(7 / 11)}
        bag.write(m.DIAGNOSTICS, diagnostics_cdr('inverse_controller: tracking QP', OK, 'optimal', 9 * H_NS, counts),
                  next(log))
        if ending == 'stopped':
            bag.write(m.DIAGNOSTICS, controller_diagnostics_cdr(
                None, 10 * H_NS, held_steps=0, failed_steps=1, constraint_names=(),
                error='t = 0.010000 s: state exceeds max_angular_speed_rad_s', extra=counts), next(log))
            values = {'steps': 10, 'final': True, 'ending': 'stopped', 'stopped_at_s': repr(0.01)}
            bag.write(m.SIM_DIAGNOSTICS, diagnostics_cdr('simulator', ERROR, 'stopped: the controller stopped',
                                                         10 * H_NS, values), next(log))
        elif ending == 'finished':
            values = {'steps': 10, 'final': True, 'ending': 'finished', 'stopped_at_s': repr(0.01)}
            bag.write(m.SIM_DIAGNOSTICS, diagnostics_cdr('simulator', OK, 'finished', 10 * H_NS, values), next(log))
    return folder


def test_a_stopped_run_says_when_and_why_with_the_late_steps_of_its_marks(tmp_path: Path) -> None:
    ending = run_ending(read_bag(_bag(tmp_path / 'stopped', 'stopped')))
    assert not ending.complete and ending.ending == 'stopped' and ending.stopped_at_s == 0.01
    assert ending.steps == 10 and ending.late_steps == 3  # the periodic diagnostics said 0
    assert ending.reason == 'stopped: the controller stopped'
    assert ending.controller_stop == 't = 0.010000 s: state exceeds max_angular_speed_rad_s'
    assert (ending.states_sent, ending.states_answered) == (11, 7) and ending.answer_rate == 7 / 11
    assert ending.as_dict()['ending_message'] == ending.reason


def test_a_finished_run_is_complete_and_a_killed_simulator_is_unknown(tmp_path: Path) -> None:
    finished = run_ending(read_bag(_bag(tmp_path / 'finished', 'finished')))
    assert finished.complete and finished.stopped_at_s is None and finished.reason == '' == finished.controller_stop
    killed = run_ending(read_bag(_bag(tmp_path / 'killed', None)))
    assert not killed.complete and killed.ending == 'unknown' and 'no final simulator diagnostics' in killed.reason
    assert killed.steps == 10 and killed.late_steps == 3


def test_a_bag_without_answer_counts_has_no_rate(tmp_path: Path) -> None:
    folder = tmp_path / 'empty'
    with BagWriter(folder) as bag:
        bag.add_topic(m.MUSCLES, TYPES[m.MUSCLES])
        bag.write(m.MUSCLES, m.joint_state_cdr(['RAT'], 0, np.zeros(1), np.zeros(1), np.zeros(1)), 1)
    ending = run_ending(read_bag(folder))
    assert ending.states_sent == 0 and math.isnan(ending.answer_rate) and ending.as_dict()['answer_rate'] is None
