"""Triangle meshes of the jaw model: loading, decimation and rigid transforms, on trimesh.

trimesh reads the OBJ files and computes volumes; decimation is trimesh's quadric decimation
(``fast-simplification``, deterministic: the same budget always gives the same mesh). trimesh's
OBJ reader is lenient: it reads ``f 0 1 2`` (an invalid 0 index) as the degenerate triangle
``[0, 0, 1]``, 2-coordinate vertices as 2-D points and ``f 1 2`` as no face (measured,
trimesh 5.2.0), so :func:`load_obj` checks what it returns and rejects such files with an
error naming the file (not the line: the library does not report one). trimesh is imported on
first use: its import takes 0.3-1.5 s (measured on this 2-core machine, quiet to loaded), which a
process that never loads a mesh does not pay; loading postcan takes 0.45 s, as the hand-written
parser did, and decimating it to 3000 triangles 0.2 s (vertex clustering took 0.44 s).

The OBJ files in ``jaw_sim/data/meshes`` are in millimetres in the world frame at the
intercuspal position (IP); :func:`load_obj` converts them to metres, the unit used everywhere
else in the project. Because the jaw body frame coincides with the world frame at IP, the
loaded vertices are also the body coordinates of the fragment.
"""
from __future__ import annotations

import importlib.resources
import warnings
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    import trimesh

Array = NDArray[np.float64]
IndexArray = NDArray[np.int64]

MM_TO_M = 1e-3
MESH_DIR_IN_PACKAGE = ('data', 'meshes')
_BUDGET_PASSES = 8
_AGGRESSIONS = (7, 10)  # fast-simplification's default, then its 'fast, lower quality' setting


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


# --------------------------------------------------------------------------- loading

def load_obj(path: str | Path) -> TriangleMesh:
    """Load a Wavefront OBJ surface mesh given in millimetres (read by trimesh).

    Only the vertices and faces are used; texture coordinates, normals, groups and materials
    are ignored, polygons are triangulated, and vertex order is kept.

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
        If the file cannot be parsed, has no faces, non-finite or non-3-D vertices, or a
        triangle that repeats a vertex (what trimesh makes of an invalid index); the message
        names the file.
    """
    import trimesh  # noqa: PLC0415 - on first use, see the module docstring

    path = Path(path)
    try:
        with warnings.catch_warnings():
            # trimesh 5.2.0 takes a NaN median over the missing texture indices of ``v//vn`` faces
            # (maxilla, cranium_t); the vertices and faces are still read exactly.
            warnings.filterwarnings('ignore', 'All-NaN slice encountered', RuntimeWarning)
            warnings.filterwarnings('ignore', 'invalid value encountered in cast', RuntimeWarning)
            mesh = trimesh.load_mesh(path, file_type='obj', process=False, maintain_order=True,
                                     skip_materials=True)
    except (ValueError, IndexError, TypeError, UnicodeDecodeError) as err:
        raise ValueError(f'{path}: not a readable OBJ mesh ({type(err).__name__}: {err})') from err
    vertices_mm = np.asarray(getattr(mesh, 'vertices', np.empty((0, 3))), dtype=np.float64)
    triangles = np.asarray(getattr(mesh, 'faces', np.empty((0, 3))), dtype=np.int64)
    if vertices_mm.ndim != 2 or vertices_mm.shape[1] != 3 or not np.isfinite(vertices_mm).all():
        raise ValueError(f'{path}: vertices must be finite x y z triples (mm), got shape {vertices_mm.shape}')
    if triangles.size == 0:
        raise ValueError(f'{path}: file contains no faces')
    a, b, c = triangles.reshape(-1, 3).T
    repeated = np.flatnonzero((a == b) | (b == c) | (c == a))
    if repeated.size:
        raise ValueError(f'{path}: face {repeated[0] + 1} repeats a vertex (an index out of range in the file?)')
    return TriangleMesh(vertices_mm * MM_TO_M, triangles)


def _trimesh(mesh: TriangleMesh) -> trimesh.Trimesh:
    """A writable copy as a trimesh object (no processing: vertex order and faces are kept)."""
    import trimesh  # noqa: PLC0415 - on first use, see the module docstring

    return trimesh.Trimesh(mesh.vertices_m.copy(), mesh.triangles.copy(), process=False)


# --------------------------------------------------------------------------- geometry

def mesh_volume_m3(mesh: TriangleMesh) -> float:
    """Enclosed volume (m³) by the divergence theorem (trimesh); meaningful for closed, outward meshes."""
    return float(_trimesh(mesh).volume)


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

def decimate_to(mesh: TriangleMesh, max_triangles: int) -> TriangleMesh:
    """Simplify to at most ``max_triangles`` triangles by quadric edge collapse (trimesh).

    trimesh's ``simplify_quadric_decimation`` (the ``fast-simplification`` library) collapses
    the edges whose removal moves the surface least; the result is deterministic. One pass can
    stop above the budget (its error threshold grows with a fixed iteration count: hyoid_t
    stops at 1680 for 1500), so passes repeat on the result, at most ``_BUDGET_PASSES`` times;
    if passes stall above it, decimation starts again from ``mesh`` with aggression 10 instead of
    7 (hyoid_t then reaches 300 triangles; with 7 it stalls at 592).
    A mesh that is already small enough is returned unchanged.

    Parameters
    ----------
    mesh : TriangleMesh
        The mesh to simplify.
    max_triangles : int
        Triangle budget, >= 4.

    Raises
    ------
    ValueError
        If the budget is below 4 or cannot be reached (measured: for a budget of 100, maxilla
        stops at 221 and cranium_t at 116; the project uses 300 to 3000).

    Returns
    -------
    TriangleMesh
        The simplified mesh, with no unreferenced vertices.
    """
    if max_triangles < 4:
        raise ValueError(f'max_triangles must be >= 4, got {max_triangles}')
    if mesh.n_triangles <= max_triangles:
        return mesh
    full = small = _trimesh(mesh)
    smallest = mesh.n_triangles
    for aggression in _AGGRESSIONS:
        for _ in range(_BUDGET_PASSES):
            before = len(small.faces)
            small = small.simplify_quadric_decimation(face_count=max_triangles, aggression=aggression)
            if len(small.faces) <= max_triangles:
                small.remove_unreferenced_vertices()
                return TriangleMesh(np.asarray(small.vertices), np.asarray(small.faces))
            smallest = min(smallest, len(small.faces))
            if len(small.faces) == before:  # stalled: start again, accepting larger errors per collapse
                break
        small = full
    raise ValueError(f'decimate_to: could not reach {max_triangles} triangles (smallest: {smallest})')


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
