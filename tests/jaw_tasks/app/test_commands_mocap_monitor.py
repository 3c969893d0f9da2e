"""``jaw-lab stream --monitor / --monitor-limit``: the plausibility monitor's action and limits without code."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from jaw_tasks.app.cli import main
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.plausibility import PlausibilityLimits
from jaw_tasks.ros.node_settings import StreamSettings
from jaw_tasks.ros.stream_parameters import checked_monitor_limits, monitor_limits
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr
from tests.support.paths import REFERENCE
from tests.support.stream_cases import write_incisor_down_csv

#: The down.csv incisor moves 5 mm/s; this limit, m/s, makes every target implausible.
SLOW = 'max_incisor_speed_m_s=0.001'


def test_the_node_defaults_are_the_library_limits() -> None:
    assert monitor_limits(StreamSettings()) == PlausibilityLimits()
    given = checked_monitor_limits('hold', {'max_condyle_shift_m': 0.025})
    assert given == {'stream.monitor_max_condyle_shift_m': 0.025}


@pytest.mark.ros
def test_a_limit_given_on_the_command_line_stops_or_is_held(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    csv = write_incisor_down_csv(tmp_path / 'down.csv')
    assert main(['stream', str(csv), '--out', str(tmp_path / 'stop'), '--monitor-limit', SLOW]) == 1
    stopped = capfd.readouterr()
    assert 'target exceeds max_incisor_speed_m_s = 0.001' in stopped.err, stopped.err
    hold = ['--monitor', 'hold', '--monitor-limit', SLOW]
    assert main(['stream', str(csv), '--out', str(tmp_path / 'hold'), *hold]) == 0
    assert 'steps 199, late 0' in capfd.readouterr().out  # the whole stream: holding never stops a run
    last = diagnostics_from_cdr(read_bag(tmp_path / 'hold' / 'bag').records[m.DIAGNOSTICS][-1].data)
    assert int(last.values['monitor.max_incisor_speed_m_s']) >= 190
    assert 'max_incisor_speed_m_s' in last.values['monitor']


@pytest.mark.parametrize(('limit', 'message'), [
    ('max_condyle_shift=0.02', r"monitor limit\(s\) \['max_condyle_shift'\]: not among \['max_rotation_rad'"),
    ('max_condyle_shift_m=-1', r'max_condyle_shift_m'),
    ('max_condyle_shift_m', r"--monitor-limit 'max_condyle_shift_m': expected NAME=VALUE"),
    ('max_condyle_shift_m=wide', r"--monitor-limit 'max_condyle_shift_m=wide': expected NAME=VALUE"),
])
def test_a_bad_limit_is_refused_before_the_graph_starts(tmp_path: Path, capfd: pytest.CaptureFixture[str],
                                                        limit: str, message: str) -> None:
    csv = write_incisor_down_csv(tmp_path / 'down.csv')
    assert main(['stream', str(csv), '--out', str(tmp_path / 'run'), '--monitor-limit', limit]) == 2
    assert re.search(message, capfd.readouterr().err)
    assert not (tmp_path / 'run').exists()  # nothing written


def test_checked_limits_refuse_an_unknown_name() -> None:
    with pytest.raises(TaskError, match='not among'):
        checked_monitor_limits('stop', {'speed': 1.0})


@pytest.mark.ros
def test_a_recording_the_monitor_stops_reports_the_steps_it_ran(tmp_path: Path,
                                                               capfd: pytest.CaptureFixture[str]) -> None:
    """The measured sydney recording (jaw_sim/data/reference): the 20 mm condyle limit stops it after
    the simulator's periodic diagnostics (1 s); the steps printed are those up to the stop."""
    art = REFERENCE / 'sydney' / 'poseProbe.art'
    code = main(['stream', str(art), '--posture', 'IP', '--h-s', '0.005', '--out', str(tmp_path / 'run')])
    printed = capfd.readouterr()
    stop = re.search(r't = (\d+\.\d+) s: state exceeds max_condyle_shift_m = 0\.02 ', printed.err)
    assert code == 1 and stop and float(stop.group(1)) > 1.0, printed.err
    steps = int(re.search(r'^steps (\d+), late 0;', printed.out, re.M).group(1))
    assert steps == round(float(stop.group(1)) / 0.005) == read_bag(tmp_path / 'run' / 'bag').message_count(m.MUSCLES)
