"""Triangle meshes of the jaw model: OBJ loading, vertex-clustering decimation, rigid transforms.

The OBJ files in ``jaw_sim/data/meshes`` are in millimetres in the world frame at the
intercuspal position (IP); :func:`load_obj` converts them to metres, the unit used everywhere
else in the project. Because the jaw body frame coincides with the world frame at IP, the
loaded vertices are also the body coordinates of the fragment.
"""
from __future__ import annotations

import importlib.resources
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
IndexArray = NDArray[np.int64]

MM_TO_M = 1e-3
MESH_DIR_IN_PACKAGE = ('data', 'meshes')
_BISECTION_STEPS = 12


@dataclass(frozen=True)
class TriangleMesh:
    """An indexed triangle mesh in metres; both arrays are read-only.

    Parameters
    ----------
    vertices_m : ndarray, shape (N, 3)
        Vertex positions (m).
    triangles : ndarray, shape (M, 3)
        Vertex indices of each triangle, counter-clockwise seen from outside for closed meshes.
    """

    vertices_m: Array
    triangles: IndexArray

    def __post_init__(self) -> None:
        vertices = np.array(self.vertices_m, dtype=np.float64)
        triangles = np.array(self.triangles, dtype=np.int64).reshape(-1, 3)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise ValueError(f'vertices_m must have shape (N, 3), got {vertices.shape}')
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(vertices)):
            raise ValueError(f'triangle indices must lie in [0, {len(vertices)})')
        vertices.setflags(write=False)
        triangles.setflags(write=False)
        object.__setattr__(self, 'vertices_m', vertices)
        object.__setattr__(self, 'triangles', triangles)

    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return len(self.vertices_m)

    @property
    def n_triangles(self) -> int:
        """Number of triangles."""
        return len(self.triangles)

    def bounds_m(self) -> tuple[Array, Array]:
        """Return the axis-aligned bounding box ``(min_xyz, max_xyz)`` of the vertices (m)."""
        return self.vertices_m.min(axis=0), self.vertices_m.max(axis=0)

    def triangle_corners_m(self) -> Array:
        """Return the corner positions of every triangle, shape (M, 3, 3) (m)."""
        return self.vertices_m[self.triangles]


# --------------------------------------------------------------------------- OBJ parsing

def load_obj(path: str | Path) -> TriangleMesh:
    """Load a Wavefront OBJ surface mesh given in millimetres.

    Only ``v`` and ``f`` records are used; ``vt``, ``vn``, ``g``, ``s``, ``o``, ``usemtl``,
    comments and other records are ignored. Face vertices may be written ``v``, ``v/vt``,
    ``v//vn`` or ``v/vt/vn``; negative indices count back from the last vertex defined before
    the face. Polygons are fan-triangulated around their first vertex.

    Parameters
    ----------
    path : str or Path
        The OBJ file.

    Returns
    -------
    TriangleMesh
        Vertices converted to metres.

    Raises
    ------
    ValueError
        If a ``v`` or ``f`` record is malformed or an index is out of range; the message names
        the file and the 1-based line number.
    """
    path = Path(path)
    raw = path.read_bytes()
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as err:
        raise _obj_error(path, raw[:err.start].count(b'\n') + 1, 'not UTF-8 text') from None
    records = _scan_records(path, text)
    vertices_mm = _parse_vertices(path, records)
    triangles = _parse_faces(path, records, len(vertices_mm))
    if len(triangles) == 0:
        raise _obj_error(path, max(records.n_lines, 1), 'file contains no faces')
    return TriangleMesh(vertices_mm * MM_TO_M, triangles)


@dataclass
class _ObjRecords:
    """Raw tokens of the ``v`` and ``f`` records of one OBJ file, with their line numbers."""

    vertex_tokens: list[str]
    vertex_lines: list[int]
    face_tokens: list[str]
    face_sizes: list[int]
    face_lines: list[int]
    face_vertices_before: list[int]
    n_lines: int


def _obj_error(path: Path, line: int, message: str) -> ValueError:
    """Return the ValueError for a malformed OBJ file at a 1-based line."""
    return ValueError(f'{path}:{line}: malformed OBJ: {message}')


def _scan_records(path: Path, text: str) -> _ObjRecords:
    """Split the OBJ text into vertex and face tokens, checking the token counts per line."""
    lines = text.splitlines()
    rec = _ObjRecords([], [], [], [], [], [], len(lines))
    vertex_tokens, vertex_lines = rec.vertex_tokens, rec.vertex_lines
    face_tokens, face_sizes, face_lines = rec.face_tokens, rec.face_sizes, rec.face_lines
    for lineno, line in enumerate(lines, start=1):
        parts = line.split()
        if not parts:
            continue
        key = parts[0]
        if key == 'v':
            if len(parts) not in (4, 5, 7):  # x y z, x y z w, x y z r g b
                raise _obj_error(path, lineno, f'vertex needs 3 coordinates, got {line.strip()!r}')
            vertex_tokens += parts[1:4]
            vertex_lines.append(lineno)
        elif key == 'f':
            if len(parts) < 4:
                raise _obj_error(path, lineno, f'face needs at least 3 vertices, got {line.strip()!r}')
            del parts[0]
            face_tokens += [p.partition('/')[0] for p in parts] if '/' in line else parts
            face_sizes.append(len(parts))
            face_lines.append(lineno)
            rec.face_vertices_before.append(len(vertex_lines))
    return rec


def _parse_vertices(path: Path, rec: _ObjRecords) -> Array:
    """Convert the vertex tokens to an (N, 3) array (file units), reporting the bad line."""
    try:
        values = np.array(rec.vertex_tokens, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        bad = next(i for i, tok in enumerate(rec.vertex_tokens) if not _is_number(tok, float))
        raise _obj_error(path, rec.vertex_lines[bad // 3],
                         f'bad vertex coordinate {rec.vertex_tokens[bad]!r}') from None
    finite = np.isfinite(values).all(axis=1)
    if not finite.all():
        raise _obj_error(path, rec.vertex_lines[int(np.argmin(finite))], 'non-finite vertex coordinate')
    return values


def _is_number(token: str, kind: type[int] | type[float]) -> bool:
    """Return whether ``kind(token)`` succeeds."""
    try:
        kind(token)
    except ValueError:
        return False
    return True


def _parse_faces(path: Path, rec: _ObjRecords, n_vertices: int) -> IndexArray:
    """Resolve the face index tokens to 0-based indices and fan-triangulate the polygons."""
    sizes = np.array(rec.face_sizes, dtype=np.int64)
    token_lines = np.repeat(np.array(rec.face_lines, dtype=np.int64), sizes)
    try:
        raw = np.array(rec.face_tokens, dtype=np.int64)
    except ValueError:
        bad = next(i for i, tok in enumerate(rec.face_tokens) if not _is_number(tok, int))
        raise _obj_error(path, int(token_lines[bad]),
                         f'bad face vertex index {rec.face_tokens[bad]!r}') from None
    before = np.repeat(np.array(rec.face_vertices_before, dtype=np.int64), sizes)
    index = np.where(raw > 0, raw - 1, before + raw)
    bad = (raw == 0) | (index < 0) | (index >= n_vertices)
    if bad.any():
        first = int(np.argmax(bad))
        raise _obj_error(path, int(token_lines[first]),
                         f'face vertex index {int(raw[first])} out of range ({n_vertices} vertices)')
    return _fan_triangulate(index, sizes)


def _fan_triangulate(index: IndexArray, sizes: IndexArray) -> IndexArray:
    """Fan-triangulate polygons stored back to back in ``index`` with ``sizes`` corners each."""
    n_tri = sizes - 2
    first = np.repeat(np.cumsum(sizes) - sizes, n_tri)
    k = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri) + 1
    return np.stack([index[first], index[first + k], index[first + k + 1]], axis=1)


# --------------------------------------------------------------------------- geometry

def mesh_volume_m3(mesh: TriangleMesh) -> float:
    """Enclosed volume (m³) by the divergence theorem; meaningful for closed, outward meshes."""
    a, b, c = np.moveaxis(mesh.triangle_corners_m(), 1, 0)
    return float(np.einsum('ij,ij->', a, np.cross(b, c)) / 6.0)


@overload
def transform(mesh_or_points: TriangleMesh, R: ArrayLike, p: ArrayLike) -> TriangleMesh: ...
@overload
def transform(mesh_or_points: ArrayLike, R: ArrayLike, p: ArrayLike) -> Array: ...


def transform(mesh_or_points: TriangleMesh | ArrayLike, R: ArrayLike, p: ArrayLike) -> TriangleMesh | Array:
    """Apply the rigid map ``x_w = R x + p`` to a mesh or to points.

    Parameters
    ----------
    mesh_or_points : TriangleMesh or array_like, shape (..., 3)
        Body-frame geometry (m).
    R : array_like, shape (3, 3)
        Rotation matrix.
    p : array_like, shape (3,)
        Translation (m).

    Returns
    -------
    TriangleMesh or ndarray
        A new mesh with the same triangles, or the transformed points with the input's shape.
    """
    R = np.asarray(R, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    if R.shape != (3, 3) or p.shape != (3,):
        raise ValueError(f'R must be (3, 3) and p (3,), got {R.shape} and {p.shape}')
    if isinstance(mesh_or_points, TriangleMesh):
        return TriangleMesh(mesh_or_points.vertices_m @ R.T + p, mesh_or_points.triangles)
    points = np.asarray(mesh_or_points, dtype=np.float64)
    if points.shape[-1:] != (3,):
        raise ValueError(f'points must have shape (..., 3), got {points.shape}')
    return points @ R.T + p


# --------------------------------------------------------------------------- decimation

def decimate(mesh: TriangleMesh, cell_size_m: float) -> TriangleMesh:
    """Simplify a mesh by vertex clustering on a cubic grid.

    The vertices in each grid cell (origin at the bounding-box minimum) are merged into their
    mean; triangles that collapse (two corners in the same cell) and repeated triangles (same
    vertices in the same cyclic order) are dropped, and unreferenced vertices removed. Every
    vertex moves by less than one cell per axis, so the bounding box shrinks by less than
    ``cell_size_m`` on each side.

    Parameters
    ----------
    mesh : TriangleMesh
        The mesh to simplify.
    cell_size_m : float
        Edge length of the grid cells (m), > 0.

    Returns
    -------
    TriangleMesh
        The simplified mesh (may have no triangles if the cell is larger than the mesh).
    """
    if not (np.isfinite(cell_size_m) and cell_size_m > 0):
        raise ValueError(f'cell_size_m must be a positive finite length, got {cell_size_m}')
    cluster, n_clusters = _cluster_vertices(mesh.vertices_m, cell_size_m)
    centres = _cluster_means(mesh.vertices_m, cluster, n_clusters)
    triangles = _unique_triangles(cluster[mesh.triangles])
    return _compact(centres, triangles)


def decimate_to(mesh: TriangleMesh, max_triangles: int) -> TriangleMesh:
    """Decimate with the smallest grid cell (found by bisection) that gives ≤ ``max_triangles``.

    The triangle count is not strictly monotonic in the cell size; the result is the finest
    mesh found during the bisection with at most ``max_triangles`` triangles. A mesh that is
    already small enough is returned unchanged.
    """
    if max_triangles < 1:
        raise ValueError(f'max_triangles must be >= 1, got {max_triangles}')
    if mesh.n_triangles <= max_triangles:
        return mesh
    lo_min, hi_max = mesh.bounds_m()
    hi = float(np.max(hi_max - lo_min))
    best = decimate(mesh, hi)
    lo = hi * 1e-4
    for _ in range(_BISECTION_STEPS):
        mid = float(np.sqrt(lo * hi))
        candidate = decimate(mesh, mid)
        if candidate.n_triangles <= max_triangles:
            hi, best = mid, candidate
        else:
            lo = mid
    return best


def _cluster_vertices(vertices_m: Array, cell_size_m: float) -> tuple[IndexArray, int]:
    """Return the grid-cell cluster id of every vertex and the number of occupied cells."""
    cells = np.floor((vertices_m - vertices_m.min(axis=0)) / cell_size_m).astype(np.int64)
    dims = cells.max(axis=0) + 1
    if np.prod(dims.astype(np.float64)) < 2.0**62:
        _, cluster = np.unique(np.ravel_multi_index(cells.T, dims), return_inverse=True)
    else:  # cells far smaller than the mesh: a flat cell key would overflow int64
        _, cluster = np.unique(cells, axis=0, return_inverse=True)
    cluster = cluster.reshape(-1)
    return cluster, int(cluster.max()) + 1


def _cluster_means(vertices_m: Array, cluster: IndexArray, n_clusters: int) -> Array:
    """Return the mean position of the vertices of each cluster, shape (n_clusters, 3)."""
    counts = np.bincount(cluster, minlength=n_clusters)
    sums = np.stack([np.bincount(cluster, weights=vertices_m[:, k], minlength=n_clusters)
                     for k in range(3)], axis=1)
    return sums / counts[:, None]


def _unique_triangles(triangles: IndexArray) -> IndexArray:
    """Drop degenerate triangles and repeats (same cyclic order), keeping orientation."""
    a, b, c = triangles.T
    triangles = triangles[(a != b) & (b != c) & (c != a)]
    shift = np.argmin(triangles, axis=1)
    rows = np.arange(len(triangles))[:, None]
    canonical = triangles[rows, (shift[:, None] + np.arange(3)) % 3]
    _, keep = np.unique(canonical, axis=0, return_index=True)
    return canonical[np.sort(keep)]


def _compact(vertices_m: Array, triangles: IndexArray) -> TriangleMesh:
    """Remove vertices no triangle references and renumber the triangles."""
    used, inverse = np.unique(triangles, return_inverse=True)
    return TriangleMesh(vertices_m[used], inverse.reshape(-1, 3))


# --------------------------------------------------------------------------- model meshes

def mesh_path(name: str) -> Path:
    """Path of the model mesh ``jaw_sim/data/meshes/<name>.obj``.

    Parameters
    ----------
    name : str
        Mesh name without extension: ``postcan``, ``maxilla``, ``cranium_t``, ``hyoid_t``,
        ``jaw_smooth``.

    Raises
    ------
    FileNotFoundError
        If there is no such mesh (the message lists the available names).
    """
    if not name or Path(name).name != name or name.endswith('.obj'):
        raise ValueError(f'mesh name must be a bare file stem such as "postcan", got {name!r}')
    directory = Path(str(importlib.resources.files('jaw_sim').joinpath(*MESH_DIR_IN_PACKAGE)))
    path = directory / f'{name}.obj'
    if not path.is_file():
        available = sorted(p.stem for p in directory.glob('*.obj'))
        raise FileNotFoundError(f'no model mesh {name!r} in {directory}; available: {available}')
    return path


@cache
def load_model_mesh(name: str, max_triangles: int | None = None) -> TriangleMesh:
    """Load (and optionally decimate) a model mesh; results are cached and read-only.

    Parameters
    ----------
    name : str
        Mesh name, see :func:`mesh_path`.
    max_triangles : int, optional
        If given, decimate with :func:`decimate_to` to at most this many triangles.
    """
    if max_triangles is None:
        return load_obj(mesh_path(name))
    return decimate_to(load_model_mesh(name), max_triangles)
