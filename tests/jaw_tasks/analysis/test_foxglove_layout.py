"""The Foxglove layout: every plotted message path picks, in a recorded bag read by mcap_ros2 (not our
reader), the numbers the run's series holds under that label; the 3D panel shows a MarkerArray topic
of the bag; the file lands beside the bag and is the SDK's layout JSON."""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from jaw_tasks.analysis.foxglove_layout import LAYOUT_SUFFIX, foxglove_layout, layout_path, write_layout
from jaw_tasks.wire.messages import MARKERS
from tests.support.report_cases import LibraryRun

_STEP = re.compile(r'\.?([A-Za-z_]\w*)|\[(\d+|:)\]|\{key=="([^"]+)"\}')


def _panels(node: dict[str, Any]) -> list[dict[str, Any]]:
    if node['type'] == 'panel':
        return [node]
    return [p for item in node['items'] for p in _panels(item['content'])]


def _select(message: Any, path: str) -> Any:
    """Evaluate a Foxglove message path (fields, ``[i]``, ``[:]``, ``{key=="..."}``) on a decoded message."""
    values = [message]
    for field, index, key in _STEP.findall(path):
        if field:
            values = [getattr(v, field) for v in values]
        elif index == ':':
            values = [item for v in values for item in v]
        elif index:
            values = [v[int(index)] for v in values]
        else:
            values = [v for v in values if v.key == key]
    (value,) = values
    return value


def _decoded(bag: Path, topic: str) -> list[Any]:
    """Every message of ``topic`` in the bag, decoded by mcap_ros2 from the bag's own schemas."""
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [decoded for _, _, _, decoded in reader.iter_decoded_messages(topics=[topic])]


def _plotted(bag: Path, value: str) -> np.ndarray:
    topic, path = value.split('.', 1)
    messages = _decoded(bag, topic)
    messages.sort(key=lambda msg: (msg.header.stamp.sec, msg.header.stamp.nanosec))
    return np.array([float(_select(msg, path)) for msg in messages])


@pytest.mark.parametrize('name', ['open_to_close', 'clench_dev15'])
def test_plotted_paths_are_the_runs_numbers(runs: dict[str, LibraryRun], name: str) -> None:
    run = runs[name]
    series = run.series
    layout = json.loads(foxglove_layout(series.activation_names, series.constraint_names).to_json())
    assert layout['version'] == 1
    panels = _panels(layout['content'])
    (scene,) = [p for p in panels if p['panelType'] == 'ThreeDee']
    assert scene['config']['topics'][MARKERS]['visible'] and scene['config']['followTf'] == 'skull'
    assert any(msg.markers for msg in _decoded(run.bag, MARKERS))
    expected = {**{a: series['activation'][:, i] for i, a in enumerate(series.activation_names)},
                **{f'{c} (N)': series['constraint_force_N'][:, k] for k, c in enumerate(series.constraint_names)},
                'position_error_m': series['position_error_m']}
    if run.task.is_clench:  # the target for the end of each step
        expected['bite target (N)'] = series['target_force_N'][:, series.constraint_names.index('RBITE')]
    plotted = {s['label']: s['value'] for p in panels if p['panelType'] == 'Plot' for s in p['config']['paths']}
    assert set(plotted) == set(expected)
    for label, value in plotted.items():
        np.testing.assert_allclose(_plotted(run.bag, value), expected[label], rtol=0, atol=1e-12, err_msg=label)
    assert np.ptp(series['activation']) > 0.01


def test_layout_is_written_beside_the_bag(runs: dict[str, LibraryRun]) -> None:
    bag = runs['clench_dev15'].bag
    path = write_layout(bag, ('RAT',), ('RTMJ',))
    assert path == bag.parent / f'{bag.name}{LAYOUT_SUFFIX}' and path.parent == bag.parent
    assert json.loads(path.read_text())['content']['type'] == 'split'
    assert layout_path(bag / 'x.mcap') == bag / f'x{LAYOUT_SUFFIX}'
