"""Tests for jaw_sim.meshes, jaw_tasks.ros.markers and jaw_tasks.analysis.posture_views."""
from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from jaw_sim.meshes import (
    TriangleMesh,
    decimate_to,
    load_model_mesh,
    load_obj,
    mesh_path,
    mesh_volume_m3,
    transform,
)
from jaw_sim.rotations import exp_so3, matrix_from_quaternion_xyzw

POSTCAN_VERTICES = 14855
POSTCAN_VOLUME_M3 = 34.181e-6
POSTCAN_X_RANGE_M = (-58.95e-3, 18.56e-3)
LOWER_INCISOR_M = np.array([0.0, -47.96e-3, 41.76e-3])
N_MUSCLES = 14


@pytest.fixture(scope='module')
def postcan() -> TriangleMesh:
    """The full-resolution fragment mesh."""
    return load_model_mesh('postcan')


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'mesh.obj'
    path.write_text(text)
    return path


# --------------------------------------------------------------------------- meshes

def test_postcan_matches_data_readme(postcan: TriangleMesh) -> None:
    assert postcan.n_vertices == POSTCAN_VERTICES
    assert mesh_volume_m3(postcan) == pytest.approx(POSTCAN_VOLUME_M3, rel=1e-3)
    lo, hi = postcan.bounds_m()
    assert lo[0] == pytest.approx(POSTCAN_X_RANGE_M[0], abs=1e-5)
    assert hi[0] == pytest.approx(POSTCAN_X_RANGE_M[1], abs=1e-5)


def test_model_meshes_are_cached_and_read_only(postcan: TriangleMesh) -> None:
    assert load_model_mesh('postcan') is postcan
    with pytest.raises(ValueError):
        postcan.vertices_m[0, 0] = 1.0
    with pytest.raises(FileNotFoundError, match='postcan'):
        mesh_path('no_such_mesh')


def test_obj_polygons_index_forms_and_negative_indices(tmp_path: Path) -> None:
    path = _write(tmp_path, '\n'.join([
        '# unit square and one extra vertex, in mm',
        'v 0 0 0', 'v 1000 0 0', 'v 1000 1000 0', 'v 0 1000 0',
        'vt 0 0', 'vn 0 0 1', 'g square', 's 1',
        'f 1/1/1 2/1/1 3/1/1 4/1/1',
        'v 0 0 1000',
        'f -5//1 -4//1 -1//1',
        'f 1/1 4/1 5/1',
    ]) + '\n')
    mesh = load_obj(path)
    np.testing.assert_allclose(mesh.vertices_m[1], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(mesh.vertices_m[4], [0.0, 0.0, 1.0])  # vertex order kept
    # The quad becomes two triangles of the same orientation; each triangle up to a cyclic shift.
    assert {_cyclic(t) for t in mesh.triangles} == {(0, 1, 2), (0, 2, 3), (0, 1, 4), (0, 3, 4)}


def _cyclic(triangle: np.ndarray) -> tuple[int, ...]:
    k = int(np.argmin(triangle))
    return tuple(int(i) for i in np.roll(triangle, -k))


@pytest.mark.parametrize(('text', 'line'), [
    ('v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n', 2),
    ('v 0 0 0\nv 1 0 0\nv 0 one 0\nf 1 2 3\n', 3),
    ('v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2\n', 5),
    ('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n', 5),
    ('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n', 4),
    ('v 0 0 0\nv 1 0 0\nf 1 2 -3\nv 0 1 0\n', 3),
    ('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 x/2 3/3\n', 4),
    ('v 0 0 0\nv 1 0 0\nv 0 1 0\n', 3),
])
def test_malformed_obj_is_rejected_naming_the_file(tmp_path: Path, text: str, line: int) -> None:
    """Each file is malformed at ``line``; trimesh reports no line, so the error names the file."""
    path = _write(tmp_path, text)
    with pytest.raises(ValueError, match=f'^{re.escape(str(path))}: '):
        load_obj(path)


def test_decimate_keeps_shape_bounds_and_volume(postcan: TriangleMesh) -> None:
    from scipy.spatial import cKDTree
    small = decimate_to(postcan, 3000)
    assert 2900 <= small.n_triangles <= 3000  # measured 3000 (of 29,700)
    a, b, c = small.triangles.T
    assert np.all((a != b) & (b != c) & (c != a))
    assert np.unique(small.triangles).size == small.n_vertices  # no unreferenced vertex
    for got, ref in zip(small.bounds_m(), postcan.bounds_m()):
        assert np.all(np.abs(got - ref) <= 0.5e-3)  # measured 0.16 mm
    assert mesh_volume_m3(small) == pytest.approx(POSTCAN_VOLUME_M3, rel=0.01)  # measured 0.4 %
    # Every kept vertex lies within 1.5 mm of an original vertex (measured 1.2 mm; original
    # edges are 0.8 mm, median): the surface is not moved, only coarsened.
    distance_m, _ = cKDTree(postcan.vertices_m).query(small.vertices_m)
    assert distance_m.max() < 1.5e-3
    again = decimate_to(postcan, 3000)
    np.testing.assert_array_equal(again.vertices_m, small.vertices_m)  # deterministic
    np.testing.assert_array_equal(again.triangles, small.triangles)
    assert decimate_to(small, 10_000) is small


@pytest.mark.parametrize('name', ['maxilla', 'cranium_t', 'hyoid_t'])
def test_skull_meshes_meet_every_marker_budget(name: str) -> None:
    for budget in (1500, 2000, 3000):
        mesh = load_model_mesh(name, budget)
        full = load_model_mesh(name)
        assert mesh.n_triangles <= budget
        assert mesh.n_triangles >= min(0.95 * budget, full.n_triangles)


def test_unreachable_budget_is_an_error() -> None:
    assert load_model_mesh('hyoid_t', 300).n_triangles <= 300  # reached with the second aggression
    with pytest.raises(ValueError, match=r'could not reach 100 triangles \(smallest: 116\)'):
        decimate_to(load_model_mesh('cranium_t'), 100)
    with pytest.raises(ValueError, match='max_triangles must be >= 4'):
        decimate_to(load_model_mesh('hyoid_t'), 3)


def test_transform_points_and_mesh(postcan: TriangleMesh) -> None:
    R = exp_so3(np.array([0.0, 0.0, np.pi / 2]))
    p = np.array([0.1, 0.2, 0.3])
    points = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    np.testing.assert_allclose(transform(points, R, p), [[[0.1, 1.2, 0.3], [-0.9, 0.2, 0.3]]], atol=1e-12)
    moved = transform(postcan, R, p)
    np.testing.assert_array_equal(moved.triangles, postcan.triangles)
    assert mesh_volume_m3(moved) == pytest.approx(mesh_volume_m3(postcan), rel=1e-9)
    with pytest.raises(ValueError):
        transform(points, R[:2], p)


# --------------------------------------------------------------------------- markers

@pytest.fixture(scope='module')
def builder():
    from jaw_tasks.ros.markers import MarkerBuilder
    return MarkerBuilder([f'm{i}' for i in range(N_MUSCLES)], target_axes_origin_m=LOWER_INCISOR_M)


@pytest.fixture(scope='module')
def pose() -> tuple[np.ndarray, np.ndarray]:
    return exp_so3(np.array([0.2, -0.05, 0.1])), np.array([0.002, 0.004, -0.003])


def _dynamic(builder, pose, activations=None, **kwargs):
    from builtin_interfaces.msg import Time
    rng = np.random.default_rng(0)
    ends = rng.uniform(-0.1, 0.1, (N_MUSCLES, 2, 3))
    act = np.linspace(0.0, 1.0, N_MUSCLES) if activations is None else activations
    msg = builder.dynamic_markers(Time(sec=3, nanosec=5), *pose, ends, act, **kwargs)
    return msg, ends, act


def _by_ns(msg, ns, marker_id=0):
    return next(m for m in msg.markers if m.ns == ns and m.id == marker_id)


def test_fragment_marker_carries_jaw_pose(builder, pose) -> None:
    msg, _, _ = _dynamic(builder, pose)
    frag = _by_ns(msg, 'fragment')
    assert frag.type == frag.TRIANGLE_LIST and frag.header.frame_id == 'skull'
    assert all(m.header.frame_id == 'skull' for m in msg.markers)
    q = frag.pose.orientation
    R = matrix_from_quaternion_xyzw(np.array([q.x, q.y, q.z, q.w]))
    np.testing.assert_allclose(R, pose[0], atol=1e-12)
    position = frag.pose.position
    np.testing.assert_allclose([position.x, position.y, position.z], pose[1])
    mesh = builder.fragment_mesh
    assert mesh.n_triangles <= 3000 and len(frag.points) == 3 * mesh.n_triangles
    first = mesh.vertices_m[mesh.triangles[0, 0]]
    np.testing.assert_allclose([frag.points[0].x, frag.points[0].y, frag.points[0].z], first)


def test_muscle_lines_and_activation_colours(builder, pose) -> None:
    msg, ends, act = _dynamic(builder, pose)
    lines = _by_ns(msg, 'muscles')
    assert lines.type == lines.LINE_LIST
    assert len(lines.points) == 2 * N_MUSCLES == len(lines.colors)
    got = np.array([[pt.x, pt.y, pt.z] for pt in lines.points]).reshape(N_MUSCLES, 2, 3)
    np.testing.assert_allclose(got, ends)
    rgb = np.array([[c.r, c.g, c.b] for c in lines.colors[::2]])
    redness = rgb[:, 0] - rgb[:, 1]
    assert np.all(np.diff(redness) > 0) and np.all(np.diff(rgb[:, 0]) >= 0)
    assert rgb[0, 0] == pytest.approx(rgb[0, 1]) and rgb[0, 1] > 0.5  # activation 0: grey
    np.testing.assert_allclose(rgb[-1], [1.0, 0.0, 0.0])  # activation 1: red
    with pytest.raises(ValueError):
        _dynamic(builder, pose, activations=np.zeros(N_MUSCLES - 1))


def test_bite_arrow_length_and_deletes(builder, pose) -> None:
    bite_point = np.array([-0.0248, -0.0204, 0.047])
    direction = np.array([0.0, 0.17365, -0.98481])
    msg, _, _ = _dynamic(builder, pose, bite_point_m=bite_point, bite_direction=2 * direction,
                         bite_force_N=120.0, target_point_m=LOWER_INCISOR_M, target_pose=pose)
    arrow = _by_ns(msg, 'bite_force')
    assert arrow.type == arrow.ARROW and arrow.action == arrow.ADD
    tail, head = (np.array([pt.x, pt.y, pt.z]) for pt in arrow.points)
    np.testing.assert_allclose(tail, bite_point)
    unit = direction / np.linalg.norm(direction)
    np.testing.assert_allclose(head - tail, 120.0 * builder.bite_scale_m_per_N * unit)
    assert builder.bite_scale_m_per_N == 1e-3
    sphere = _by_ns(msg, 'target', 0)
    assert sphere.type == sphere.SPHERE and sphere.pose.position.y == LOWER_INCISOR_M[1]
    assert _by_ns(msg, 'target', 1).action == sphere.ADD
    bare, _, _ = _dynamic(builder, pose)
    for ns, marker_id in (('bite_force', 0), ('target', 0), ('target', 1)):
        assert _by_ns(bare, ns, marker_id).action == arrow.DELETE


def test_static_markers_are_skull_meshes(builder) -> None:
    from builtin_interfaces.msg import Time
    msg = builder.static_markers(Time(sec=1))
    assert len(msg.markers) == 3
    for marker, mesh in zip(msg.markers, builder.skull_meshes.values()):
        assert marker.type == marker.TRIANGLE_LIST and marker.header.frame_id == 'skull'
        assert marker.pose.orientation.w == 1.0 and marker.pose.position.x == 0.0
        assert len(marker.points) == 3 * mesh.n_triangles


def test_default_marker_messages_fit_a_fast_dds_shared_memory_segment() -> None:
    """Fast DDS's shared-memory segment is 512 kB; a larger message can make others in its burst be lost."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message

    from jaw_tasks.ros.markers import MarkerBuilder
    default = MarkerBuilder([f'm{i}' for i in range(N_MUSCLES)])
    assert len(serialize_message(default.static_markers(Time(sec=1)))) < 512 * 1024
    frame, _, _ = _dynamic(default, (np.eye(3), np.zeros(3)))
    assert len(serialize_message(frame)) < 512 * 1024


def test_marker_array_serialization_round_trip(builder, pose) -> None:
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray
    msg, _, _ = _dynamic(builder, pose, bite_point_m=np.zeros(3), bite_direction=np.array([0, 0, -1.0]),
                         bite_force_N=50.0, target_pose=pose)
    for message in (msg, builder.static_markers(Time(sec=1))):
        assert deserialize_message(serialize_message(message), MarkerArray) == message


@pytest.mark.parametrize('extras', [{}, {'target_point_m': LOWER_INCISOR_M, 'bite_point_m': np.zeros(3),
                                          'bite_direction': np.array([0, 0, -1.0]), 'bite_force_N': 80.0}])
def test_dynamic_markers_cdr_is_the_serialized_message(builder, pose, extras) -> None:
    """The hand-written encoding is what rclpy serializes for the same MarkerArray (and decodes back to it)."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray
    msg, ends, act = _dynamic(builder, pose, target_pose=pose, **extras)
    ours = builder.dynamic_markers_cdr(Time(sec=3, nanosec=5), *pose, ends, act, target_pose=pose, **extras)
    assert deserialize_message(ours, MarkerArray) == msg
    assert len(serialize_message(msg)) == len(ours)  # equal bytes but padding, which rclpy leaves uninitialised


# --------------------------------------------------------------------------- figures

def _png_size(path: Path) -> tuple[int, int]:
    header = path.read_bytes()[:24]
    assert header[:8] == b'\x89PNG\r\n\x1a\n'
    return struct.unpack('>II', header[16:24])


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


def _near(pixels: np.ndarray, marks: list[tuple[int, int]], radius_px: float = 9.0) -> np.ndarray:
    """Which pixels (row, column) lie within ``radius_px`` of a mark (the 10 pt '+' is 7 px across)."""
    return np.any([np.hypot(*(pixels - mark).T) <= radius_px for mark in marks], axis=0)
