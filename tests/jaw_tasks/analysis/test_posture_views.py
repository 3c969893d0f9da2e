"""jaw_tasks.analysis.posture_views: unmirrored views, posture figures drawn where the poses put them."""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
from matplotlib.image import imread

from jaw_sim.meshes import (
    load_model_mesh,
    transform,
)
from jaw_sim.rotations import exp_so3
from tests.support.markers_cases import LOWER_INCISOR_M


def _png_size(path: Path) -> tuple[int, int]:
    header = path.read_bytes()[:24]
    assert header[:8] == b'\x89PNG\r\n\x1a\n'
    return struct.unpack('>II', header[16:24])


def _near(pixels: np.ndarray, marks: list[tuple[int, int]], radius_px: float = 9.0) -> np.ndarray:
    """Which pixels (row, column) lie within ``radius_px`` of a mark (the 10 pt '+' is 7 px across)."""
    return np.any([np.hypot(*(pixels - mark).T) <= radius_px for mark in marks], axis=0)


def test_views_are_unmirrored_with_patient_left_on_viewer_right() -> None:
    from jaw_tasks.analysis.posture_views import VIEWS
    for view in VIEWS:
        h, v = (np.eye(3)[i] for i in view.axes)
        h = -h if view.invert_horizontal else h
        np.testing.assert_array_equal(np.cross(h, v), view.toward_viewer)
    sagittal, frontal, horizontal = VIEWS
    assert sagittal.toward_viewer == (-1.0, 0.0, 0.0) and sagittal.invert_horizontal  # anterior right
    assert frontal.axes[0] == 0 and not frontal.invert_horizontal  # +x (patient left) to the right
    assert horizontal.toward_viewer == (0.0, 0.0, 1.0)


def test_posture_figure_png(tmp_path: Path) -> None:
    from jaw_tasks.analysis.posture_views import (
        BOTTOM_MARGIN_IN,
        DPI,
        PANEL_SIZE_IN,
        TOP_MARGIN_IN,
        plot_posture_views,
    )
    rotations = [np.zeros(3), [0.2, 0, 0], [0, 0, 0.15], [0, -0.03, 0.1], [0.1, 0.1, 0], [0.005, 0, 0]]
    postures = {f'P{i}': (exp_so3(np.asarray(w, float)), np.array([0.0, 0.001 * i, -0.001 * i]))
                for i, w in enumerate(rotations)}
    path, size = plot_posture_views(postures, tmp_path / 'postures.png', incisor_point_m=LOWER_INCISOR_M,
                                    incisor_at_ip_m=LOWER_INCISOR_M)
    assert path.is_file() and _png_size(path) == size
    expected_height = (PANEL_SIZE_IN[1] * len(postures) + TOP_MARGIN_IN + BOTTOM_MARGIN_IN) * DPI
    assert size == (round(3 * PANEL_SIZE_IN[0] * DPI), round(expected_height))
    pixels = imread(path)
    assert pixels.shape[:2] == (size[1], size[0]) and pixels[..., :3].var() > 0


def test_posture_figure_draws_marks_and_fragment_where_the_poses_put_them(tmp_path: Path) -> None:
    """The '+' and the IP circle sit at the projected incisor, the fragment at its projected outline."""
    from scipy.spatial import cKDTree

    from jaw_tasks.analysis.posture_views import (
        DPI,
        FRAGMENT_MAX_TRIANGLES,
        FRAGMENT_MESH_NAME,
        VIEWS,
        posture_figure,
    )
    ip = LOWER_INCISOR_M
    postures = {'IP': (np.eye(3), np.zeros(3)),
                'OPEN': (exp_so3(np.array([0.35, 0.0, 0.0])), np.array([0.0, -0.004, -0.006])),
                'LEFT': (exp_so3(np.array([0.0, 0.05, -0.1])), np.array([0.004, 0.0, 0.0]))}
    fig = posture_figure(postures, incisor_point_m=ip, incisor_at_ip_m=ip)
    path = tmp_path / 'marks.png'
    fig.savefig(path, dpi=DPI, format='png')  # draws: axes positions are final from here on
    rgb = imread(path)[..., :3]
    height = rgb.shape[0]
    fragment = load_model_mesh(FRAGMENT_MESH_NAME, FRAGMENT_MAX_TRIANGLES)
    u, v = (w.ravel() for w in np.meshgrid(np.linspace(0, 1, 9), np.linspace(0, 1, 9)))
    u, v = u[u + v <= 1], v[u + v <= 1]
    a, b, c = np.moveaxis(fragment.triangle_corners_m(), 1, 0)
    samples = (a[:, None] + u[:, None] * (b - a)[:, None] + v[:, None] * (c - a)[:, None]).reshape(-1, 3)

    def pixels(ax, points_m: np.ndarray, view) -> np.ndarray:
        """PNG (row from the top, column) of points (N, 3) in m."""
        xy = ax.transData.transform(1e3 * np.asarray(points_m).reshape(-1, 3)[:, list(view.axes)])
        return np.rint(np.stack([height - xy[:, 1], xy[:, 0]], axis=1)).astype(int)

    def pixel(ax, point_m: np.ndarray, view) -> tuple[int, int]:
        (row, col), = pixels(ax, point_m, view)
        return int(row), int(col)

    axes = np.array(fig.axes).reshape(len(postures), len(VIEWS))
    ip_circle_px = 6 / 2 * DPI / 72  # marker size 6 pt
    for row, (name, (R, p)) in zip(axes, postures.items()):
        incisor = R @ ip + p
        for ax, view in zip(row, VIEWS):
            r, c = pixel(ax, incisor, view)
            assert rgb[r, c].max() < 0.3, (name, view.name, rgb[r, c])  # the black '+'
            # The red IP circle: red pixels on a ring of the marker's radius around IP's pixel.
            r0, c0 = pixel(ax, ip, view)
            angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
            ring = [(round(r0 + ip_circle_px * np.sin(a)), round(c0 + ip_circle_px * np.cos(a))) for a in angles]
            red = [rgb[i, j, 0] > 0.7 and rgb[i, j, 1] < 0.45 for i, j in ring]
            assert sum(red) >= 12, (name, view.name)
            # Fragment colour (brown: red above blue) reaches the projected outline of the placed mesh,
            # to 3 px, and not beyond it; the black '+' (10 pt) and the red circle may cover the outline
            # near them, so there the outline is allowed to recede to the vertices outside the marks.
            px = pixels(ax, transform(fragment, R, p).vertices_m, view)
            marks = [(r, c), (r0, c0)]
            hidden = _near(px, marks)
            panel = ax.get_window_extent()
            top, left = int(height - panel.y1) + 2, int(panel.x0) + 2
            crop = rgb[top:int(height - panel.y0) - 2, left:int(panel.x1) - 2]
            brown = crop[..., 0] - crop[..., 2] > 0.08
            seen = np.argwhere(brown) + (top, left)
            seen = seen[~_near(seen, marks)]  # the marks' anti-aliased edges blend with the fragment
            for k in (0, 1):  # rows, then columns
                assert px[:, k].min() - 3 <= seen[:, k].min() <= px[~hidden, k].min() + 3, (name, view.name, k)
                assert px[~hidden, k].max() - 3 <= seen[:, k].max() <= px[:, k].max() + 3, (name, view.name, k)
            # Inside: the pixels of the mesh's own vertices are fragment-coloured (but for the grid
            # lines, drawn over the meshes, and anti-aliased silhouette edges; measured >= 0.95).
            visible = px[~hidden]
            assert brown[visible[:, 0] - top, visible[:, 1] - left].mean() > 0.85, (name, view.name)
            # Outside: no fragment colour further than 2 px from the projection of the mesh's surface
            # (sampled at 45 points per triangle).
            surface = pixels(ax, transform(samples, R, p), view)
            distance_px, _ = cKDTree(surface).query(seen)
            assert (distance_px > 2).mean() < 0.005, (name, view.name, (distance_px > 2).mean())
