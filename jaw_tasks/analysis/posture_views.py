"""Posture figures in the style of the paper's Figure 2: sagittal, frontal and horizontal views.

Each view is a parallel projection of the fixed skull (maxilla, cranium, hyoid; light grey)
and of the jaw fragment at the posture's pose (darker), drawn as flat-shaded filled
triangles sorted back to front (painter's algorithm) within each; the fragment is always drawn
over the skull, which would otherwise hide it in the view from above. View conventions (model
frame: +x patient left, +y posterior, +z superior):

* sagittal — seen from the patient's right (viewer on −x): anterior (−y) to the right, up = +z;
* frontal — viewer facing the patient (on −y): patient's left (+x) on the viewer's right, up = +z;
* horizontal — seen from above (viewer on +z): +x to the right, posterior (+y) up, so the
  face points down the page.

All three are proper (unmirrored) views. Axes are in millimetres, with major ticks and grid
lines every 10 mm (labelled every 20 mm).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import TriMesh
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MultipleLocator
from matplotlib.tri import Triangulation
from numpy.typing import ArrayLike, NDArray

from jaw_sim.meshes import TriangleMesh, load_model_mesh, transform

Array = NDArray[np.float64]
Pose = tuple[ArrayLike, ArrayLike]

M_TO_MM = 1e3
SKULL_MESH_NAMES = ('maxilla', 'cranium_t', 'hyoid_t')
FRAGMENT_MESH_NAME = 'postcan'
SKULL_MAX_TRIANGLES = 1500
FRAGMENT_MAX_TRIANGLES = 2000
SKULL_RGB = (0.84, 0.84, 0.84)
FRAGMENT_RGB = (0.55, 0.45, 0.35)
AMBIENT = 0.45
DIFFUSE = 0.55
GRID_MM = 10.0
TICK_LABEL_MM = 20
LIMIT_MARGIN_MM = 5.0
PANEL_SIZE_IN = (3.6, 3.2)
TOP_MARGIN_IN = 0.3
BOTTOM_MARGIN_IN = 0.7
DPI = 100


_TICK_LABELS = FuncFormatter(lambda x, _: f'{x:.0f}' if round(x) % TICK_LABEL_MM == 0 else '')


@dataclass(frozen=True)
class _View:
    """A parallel projection onto two world axes."""

    name: str
    axes: tuple[int, int]
    toward_viewer: tuple[float, float, float]
    invert_horizontal: bool
    xlabel: str
    ylabel: str


VIEWS = (
    _View('sagittal (from right)', (1, 2), (-1.0, 0.0, 0.0), True, 'y (mm), anterior →', 'z (mm)'),
    _View('frontal (facing patient)', (0, 2), (0.0, -1.0, 0.0), False, 'x (mm), patient left →', 'z (mm)'),
    _View('horizontal (from above)', (0, 1), (0.0, 0.0, 1.0), False, 'x (mm), patient left →',
          'y (mm), posterior ↑'),
)


@dataclass(frozen=True)
class _Layer:
    """World triangles (mm) of one mesh, its colour, and whether back faces may be culled."""

    corners_mm: Array
    rgb: tuple[float, float, float]
    cull_back_faces: bool


def plot_posture_views(postures: Mapping[str, Pose], out_png: str | Path, *,
                       incisor_point_m: ArrayLike,
                       incisor_at_ip_m: ArrayLike | None = None) -> tuple[Path, tuple[int, int]]:
    """Draw one row of sagittal, frontal and horizontal views per posture and save a PNG.

    Parameters
    ----------
    postures, incisor_point_m, incisor_at_ip_m
        See :func:`posture_figure`.
    out_png : str or Path
        Output file (PNG).

    Returns
    -------
    path : Path
        The written file.
    size_px : (int, int)
        Width and height of the image in pixels.
    """
    fig = posture_figure(postures, incisor_point_m=incisor_point_m, incisor_at_ip_m=incisor_at_ip_m)
    out = Path(out_png)
    fig.savefig(out, dpi=DPI, format='png')
    return out, fig.canvas.get_width_height()


def posture_figure(postures: Mapping[str, Pose], *, incisor_point_m: ArrayLike,
                   incisor_at_ip_m: ArrayLike | None = None) -> Figure:
    """The figure of :func:`plot_posture_views`: one row of three views per posture.

    Parameters
    ----------
    postures : mapping of str to (R, p)
        Posture name → jaw pose (``x_world = R x_body + p``, p in m); one row each, in order.
    incisor_point_m : array_like, shape (3,)
        Lower mid-incisor point in body coordinates (m); marked ``+`` at each posture.
    incisor_at_ip_m : array_like, shape (3,), optional
        Lower mid-incisor point at IP in world coordinates (m); marked with a red circle.

    Returns
    -------
    Figure
        An Agg-backed figure, ``DPI`` dots per inch; ``fig.axes`` row by row, three per posture.
    """
    if not postures:
        raise ValueError('postures must contain at least one (R, p) pose')
    poses = {name: _pose(name, pose) for name, pose in postures.items()}
    incisor_m = _vector3(incisor_point_m, 'incisor_point_m')
    ip_mm = None if incisor_at_ip_m is None else _vector3(incisor_at_ip_m, 'incisor_at_ip_m') * M_TO_MM
    skull = [_layer(load_model_mesh(n, SKULL_MAX_TRIANGLES), SKULL_RGB, False) for n in SKULL_MESH_NAMES]
    fragment = load_model_mesh(FRAGMENT_MESH_NAME, FRAGMENT_MAX_TRIANGLES)
    placed = {name: _layer(transform(fragment, R, p), FRAGMENT_RGB, True) for name, (R, p) in poses.items()}
    limits = _limits_mm([skull[0], skull[2], *placed.values()])

    height_in = PANEL_SIZE_IN[1] * len(poses) + TOP_MARGIN_IN + BOTTOM_MARGIN_IN
    fig = Figure(figsize=(PANEL_SIZE_IN[0] * len(VIEWS), height_in), dpi=DPI)
    FigureCanvasAgg(fig)
    grid = fig.subplots(len(poses), len(VIEWS), squeeze=False, sharex='col')  # x labels: bottom row
    fig.subplots_adjust(left=0.07, right=0.98, bottom=BOTTOM_MARGIN_IN / height_in,
                        top=1 - TOP_MARGIN_IN / height_in, wspace=0.3, hspace=0.2)
    fig.text(0.5, 0.25 / height_in, _legend_text(ip_mm is not None), ha='center', fontsize=9)
    skull_faces = [_sorted_faces(skull, view) for view in VIEWS]
    for row, (name, (R, p)) in zip(grid, poses.items()):
        incisor_mm = (R @ incisor_m + p) * M_TO_MM
        for ax, view, backdrop in zip(row, VIEWS, skull_faces):
            _add_faces(ax, backdrop, zorder=1)
            _add_faces(ax, _sorted_faces([placed[name]], view), zorder=2)
            _mark_points(ax, view, incisor_mm, ip_mm)
            _style_axes(ax, view, limits, f'{name}: {view.name}')
    for ax, view in zip(grid[-1], VIEWS):
        ax.set_xlabel(view.xlabel, fontsize=8)
    return fig


def _legend_text(with_ip: bool) -> str:
    """Return the figure footnote explaining the marks."""
    ip = '   red circle: lower incisor at IP' if with_ip else ''
    return f'+: lower mid-incisor point at the posture{ip}   grid: {GRID_MM:.0f} mm'


def _vector3(value: ArrayLike, name: str) -> Array:
    """Return ``value`` as a finite float 3-vector, or raise ValueError naming it."""
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f'{name} must be a finite 3-vector, got {value!r}')
    return v


def _pose(name: str, pose: Pose) -> tuple[Array, Array]:
    """Return a posture's (R, p) as arrays, checking shapes."""
    R, p = (np.asarray(a, dtype=np.float64) for a in pose)
    if R.shape != (3, 3) or p.shape != (3,):
        raise ValueError(f'posture {name!r}: R must be (3, 3) and p (3,), got {R.shape} and {p.shape}')
    return R, p


def _layer(mesh: TriangleMesh, rgb: tuple[float, float, float], cull_back_faces: bool) -> _Layer:
    """Return the drawable layer of a mesh already in world coordinates (m)."""
    return _Layer(mesh.triangle_corners_m() * M_TO_MM, rgb, cull_back_faces)


def _limits_mm(layers: list[_Layer]) -> tuple[Array, Array]:
    """Return the (min, max) world corner of the given layers, with a margin (mm)."""
    corners = np.concatenate([layer.corners_mm.reshape(-1, 3) for layer in layers])
    return corners.min(axis=0) - LIMIT_MARGIN_MM, corners.max(axis=0) + LIMIT_MARGIN_MM


def _shaded_faces(layer: _Layer, view: _View) -> tuple[Array, Array, Array]:
    """Return the visible triangles' 2-D corners (mm), face colours and depths toward the viewer."""
    toward = np.asarray(view.toward_viewer)
    a, b, c = np.moveaxis(layer.corners_mm, 1, 0)
    normals = np.cross(b - a, c - a)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    facing = normals @ toward
    keep = facing > 0 if layer.cull_back_faces else slice(None)
    light = AMBIENT + DIFFUSE * np.abs(facing[keep])
    colors = light[:, None] * np.asarray(layer.rgb)
    corners = layer.corners_mm[keep]
    return corners[:, :, list(view.axes)], colors, corners.mean(axis=1) @ toward


def _panel_limits(view: _View, limits: tuple[Array, Array]) -> tuple[tuple[float, float], ...]:
    """Return the (x, y) axis limits (mm) of a view's panel, x reversed if the view says so."""
    (lo, hi), (h, v) = limits, view.axes
    xlim = (float(hi[h]), float(lo[h])) if view.invert_horizontal else (float(lo[h]), float(hi[h]))
    return xlim, (float(lo[v]), float(hi[v]))


def _sorted_faces(layers: list[_Layer], view: _View) -> tuple[Array, Array]:
    """Return the layers' visible triangles, back to front: 2-D corners (M, 3, 2) in mm and colours (M, 3)."""
    parts = [_shaded_faces(layer, view) for layer in layers]
    corners, colors, depth = (np.concatenate(x) for x in zip(*parts))
    order = np.argsort(depth)
    return corners[order], colors[order]


def _add_faces(ax: Axes, faces: tuple[Array, Array], zorder: float) -> None:
    """Add flat-coloured triangles (from :func:`_sorted_faces`), drawn in order, to a panel.

    A gouraud TriMesh with three equal vertex colours per triangle is a flat-shaded mesh
    that Agg fills in one call, far faster than one Path per triangle.
    """
    corners, colors = faces
    xy = corners.reshape(-1, 2)
    triangulation = Triangulation(xy[:, 0], xy[:, 1], np.arange(len(xy)).reshape(-1, 3))
    ax.add_collection(TriMesh(triangulation, facecolors=np.repeat(colors, 3, axis=0), zorder=zorder),
                      autolim=False)


def _mark_points(ax: Axes, view: _View, incisor_mm: Array, ip_mm: Array | None) -> None:
    """Mark the incisor at the posture (+) and, if given, at IP (red circle)."""
    h, v = view.axes
    ax.plot(incisor_mm[h], incisor_mm[v], '+', color='black', ms=10, mew=1.5, zorder=4)
    if ip_mm is not None:
        ax.plot(ip_mm[h], ip_mm[v], 'o', mfc='none', mec='red', ms=6, mew=1.2, zorder=4)


def _style_axes(ax: Axes, view: _View, limits: tuple[Array, Array], title: str) -> None:
    """Set limits, equal aspect, the 10 mm grid, the y label and the title of one panel."""
    xlim, ylim = _panel_limits(view, limits)
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    ax.set_aspect('equal', adjustable='box')
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MultipleLocator(GRID_MM))
        axis.set_major_formatter(_TICK_LABELS)
    ax.grid(True, color='0.55', linewidth=0.4, alpha=0.7)
    ax.set_axisbelow(False)  # grid over the meshes
    ax.tick_params(labelsize=7, length=2)
    ax.set_ylabel(view.ylabel, fontsize=8)
    ax.set_title(title, fontsize=9, y=1.0)  # fixed y: skips the costly automatic placement
