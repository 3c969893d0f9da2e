"""A Foxglove layout for a run: the 3D panel on ``/jaw/markers``, plots of activations, incisor error and bite force.

Built with the layout types of ``foxglove-sdk`` (``foxglove.layouts``, the app's ``version: 1`` layout
JSON), for a bag opened in Foxglove or for the live view of a running graph
(:mod:`jaw_tasks.ros.foxglove_relay`); the topics and fields are those of
:mod:`jaw_tasks.wire.messages`:

* 3D, in the frame ``skull``: ``/jaw/markers`` (skull, fragment, muscles by activation, target,
  bite-force arrow), seen from the front right;
* activations (0-1): ``/jaw/activations.position[i]``, one series per activation, by name;
* incisor error (m): the controller's ``position_error_m`` (a numeric string of
  ``/jaw/inverse/diagnostics``, which Foxglove's plot reads as a number);
* constraint forces (N): ``/jaw/constraint_forces.effort[k]`` per constraint (bite force: ``RBITE``),
  and the bite-force target ``/jaw/target_constraint_forces.effort[0]`` when the run has a bite plane.

:func:`write_layout` writes it beside a bag (``<bag>.foxglove_layout.json``); in Foxglove:
Layouts → Import from file.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import foxglove.layouts as fl

from jaw_sim.model import BITE_PLANES
from jaw_tasks.core.outputs import write_text_atomic
from jaw_tasks.wire.messages import ACTIVATIONS, CONSTRAINT_FORCES, DIAGNOSTICS, MARKERS, TARGET_FORCES

LAYOUT_SUFFIX = '.foxglove_layout.json'
FRAME_ID = 'skull'
#: The 3D camera: 0.35 m from the jaw, from the front right and a little above.
CAMERA = fl.ThreeDeeCameraState(distance=0.35, perspective=True, phi=70.0, theta_offset=-130.0,
                                target=(0.0, -0.03, -0.03), fovy=30.0, near=0.005, far=5.0)


def foxglove_layout(activation_names: Sequence[str], constraint_names: Sequence[str]) -> fl.Layout:
    """The layout of a run with these activations and constraints (the order of their JointState arrays).

    Parameters
    ----------
    activation_names : sequence of str
        ``/jaw/activations`` names, in order (``RAT`` ... ``RGH``).
    constraint_names : sequence of str
        ``/jaw/constraint_forces`` names, in order (``RTMJ``, ``RPOST`` and, for a clench, ``RBITE``).

    Returns
    -------
    foxglove.layouts.Layout
        ``.to_json()`` gives the file Foxglove imports.
    """
    scene = fl.ThreeDeePanel(title='jaw (skull frame)', config=fl.ThreeDeeConfig(
        follow_tf=FRAME_ID, camera_state=CAMERA,
        topics={MARKERS: fl.BaseRendererRosMarkerTopicSettings(visible=True)}))
    activations = _plot('activations (0-1)', [
        fl.PlotSeries(value=f'{ACTIVATIONS}.position[{i}]', label=name) for i, name in enumerate(activation_names)])
    error = _plot('incisor error (m)', [fl.PlotSeries(
        value=f'{DIAGNOSTICS}.status[0].values[:]{{key=="position_error_m"}}.value', label='position_error_m')])
    forces = [fl.PlotSeries(value=f'{CONSTRAINT_FORCES}.effort[{k}]', label=f'{name} (N)')
              for k, name in enumerate(constraint_names)]
    if any(name in BITE_PLANES for name in constraint_names):
        forces.append(fl.PlotSeries(value=f'{TARGET_FORCES}.effort[0]', label='bite target (N)', line_style='dashed'))
    plots = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=activations), fl.SplitItem(content=error),
        fl.SplitItem(content=_plot('constraint and bite forces (N)', forces))])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=scene), fl.SplitItem(proportion=2, content=plots)]))


def layout_path(bag: Path) -> Path:
    """Where :func:`write_layout` writes the layout of ``bag``: beside it, ``<bag name><LAYOUT_SUFFIX>``."""
    bag = Path(bag)
    return bag.with_name((bag.stem if bag.suffix == '.mcap' else bag.name) + LAYOUT_SUFFIX)


def write_layout(bag: Path, activation_names: Sequence[str], constraint_names: Sequence[str]) -> Path:
    """Write the layout of ``bag`` beside it (:func:`layout_path`, replaced if present); return its path."""
    return write_text_atomic(layout_path(bag), foxglove_layout(activation_names, constraint_names).to_json() + '\n')


def _plot(title: str, series: list[fl.PlotSeries]) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series, show_legend=True, legend_display='top',
                                                          x_axis_val='timestamp'))
