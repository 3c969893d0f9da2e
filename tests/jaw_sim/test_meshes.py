"""jaw_sim.meshes: OBJ reading, decimation budgets and bounds, transforms, malformed files refused."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from jaw_sim.meshes import (
    TriangleMesh,
    decimate_to,
    load_model_mesh,
    load_obj,
    mesh_path,
    mesh_volume_m3,
    transform,
)
from jaw_sim.rotations import exp_so3

POSTCAN_VERTICES = 14855


POSTCAN_VOLUME_M3 = 34.181e-6


POSTCAN_X_RANGE_M = (-58.95e-3, 18.56e-3)


@pytest.fixture(scope='module')
def postcan() -> TriangleMesh:
    """The full-resolution fragment mesh."""
    return load_model_mesh('postcan')


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'mesh.obj'
    path.write_text(text)
    return path


def _cyclic(triangle: np.ndarray) -> tuple[int, ...]:
    k = int(np.argmin(triangle))
    return tuple(int(i) for i in np.roll(triangle, -k))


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
