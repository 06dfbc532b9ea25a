"""Triangle meshes of shells: validation, normals and the per-face shell maps.

A :class:`TriangleMesh` is a checked, connected, consistently oriented manifold triangle
mesh (libigl checks manifoldness and components).  Its shell is the discrete analogue of
the paper's ``X = s(theta) + Z n(theta)`` (``Eq:2``): on each face, in its barycentric
coordinates ``xi = (xi1, xi2)``,

    X(xi, Z) = p(xi) + Z n(xi),   p, n linear interpolants of the vertex positions and
                                  the unit vertex normals,

which is exactly the geometry of the prism extruded from the face along its vertex normals
(the FE mesh of a mesh case).  The vertex normals are angle weighted inside and fitted to the
neighbourhood at the boundary (:mod:`growshell.geometry.normals`), so that their differences
across a boundary face converge like an interior face's.  :func:`face_jacobians` gives
``dX/d(xi1, xi2, Z) = J0 + Z J1`` at any barycentric point; ``J1``'s columns (the differences
of the vertex normals across the face's edges) are the discrete shape operator of the mesh,
the second fundamental form ``b_ab = -p,a . n,b`` being its projection.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from growshell.errors import DegenerateSurfaceError, GrowshellError
from growshell.geometry import normals as mesh_normals

__all__ = ["TriangleMesh", "MeshError", "check_triangle_mesh", "face_jacobians", "angle_weighted_normals",
           "tip_angles", "same_connectivity", "bounding_box_diagonal", "NUMBERING", "numbered"]

#: How growshell numbers a mesh's vertices and faces, everywhere: in messages, in the vertex
#: numbers of ``[simulation.supports] clamped`` and in the output tables.  Vertex 0 is the
#: file's first vertex (an OBJ's first ``v`` line), face 0 its first face (first ``f`` line).
NUMBERING = "vertices and faces numbered from 0 in file order"


def numbered(message: str) -> str:
    """``message``, which names vertices or faces by number, with the numbering said once."""
    return f"{message} [{NUMBERING}]"


#: a face is degenerate when its area is below this fraction of the squared bbox diagonal
AREA_FLOOR = 1e-14


class MeshError(GrowshellError):
    """A mesh file or mesh that cannot be used (one line naming the file and the face or vertex)."""


def bounding_box_diagonal(points: np.ndarray) -> float:
    points = np.asarray(points, float).reshape(-1, 3)
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) if len(points) else 0.0


def _face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def tip_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The interior angle of each face at each of its corners, ``(nf, 3)``."""
    out = np.empty(faces.shape, float)
    for k in range(3):
        p = vertices[faces[:, k]]
        e1 = vertices[faces[:, (k + 1) % 3]] - p
        e2 = vertices[faces[:, (k + 2) % 3]] - p
        cross = np.linalg.norm(np.cross(e1, e2), axis=1)
        out[:, k] = np.arctan2(cross, np.einsum("ij,ij->i", e1, e2))
    return out


def angle_weighted_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals, the face normals weighted by the tip angles (libigl), at every vertex
    (the boundary's included: :attr:`TriangleMesh.normals` fits those)."""
    return mesh_normals.angle_weighted(vertices, faces)


def _fail(source: str, message: str):
    raise MeshError(f"{source}: {message}")


def _fail_at(source: str, message: str):
    """:func:`_fail` for a message naming vertices or faces by number."""
    _fail(source, numbered(message))


def _check_edges(faces: np.ndarray, source: str) -> None:
    """Every undirected edge in one or two faces, traversed in opposite directions by the two."""
    nf = len(faces)
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    owner = np.tile(np.arange(nf), 3)
    undirected = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(undirected, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    over = np.flatnonzero(counts[inverse] > 2)
    if over.size:
        f = owner[over].min()
        edge = undirected[over[owner[over] == f][0]]
        _fail_at(source, f"face {f}: edge ({edge[0]}, {edge[1]}) is shared by {counts[inverse[over[0]]]} faces "
                      "(a non-manifold edge)")
    _, dinv, dcounts = np.unique(directed, axis=0, return_inverse=True, return_counts=True)
    dinv = dinv.ravel()
    twice = np.flatnonzero(dcounts[dinv] > 1)
    if twice.size:
        same = np.flatnonzero(dinv == dinv[twice[0]])
        f, g = np.sort(owner[same])[:2]
        a, b = directed[twice[0]]
        _fail_at(source, f"faces {f} and {g} are oriented oppositely (both traverse edge ({a}, {b}) in the same "
                      "direction): a flipped face or a non-orientable mesh")


def check_triangle_mesh(vertices, faces, source: str = "mesh") -> tuple[np.ndarray, np.ndarray]:
    """Checked ``(vertices (nv, 3) float, faces (nf, 3) int64)``; :class:`MeshError` naming the
    first offending vertex or face otherwise.

    Refused: no faces; non-finite coordinates; face indices out of range; vertices in no face;
    repeated vertices in a face or zero area; an edge in more than two faces; two faces
    traversing an edge in the same direction (flipped, or not orientable); a non-manifold
    vertex (libigl); several connected components (libigl).
    """
    import igl

    V = np.asarray(vertices, float)
    F = np.asarray(faces)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
        _fail(source, "no vertices (expected x y z coordinates)")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        _fail(source, "no triangle faces")
    bad = np.flatnonzero(~np.all(np.isfinite(V), axis=1))
    if bad.size:
        _fail_at(source, f"vertex {bad[0]}: non-finite coordinates {V[bad[0]].tolist()}")
    if not np.issubdtype(F.dtype, np.integer):
        _fail(source, "face indices are not integers")
    F = F.astype(np.int64)
    out = np.flatnonzero(np.any((F < 0) | (F >= len(V)), axis=1))
    if out.size:
        _fail_at(source, f"face {out[0]}: vertex index out of range 0..{len(V) - 1} ({F[out[0]].tolist()})")
    unused = np.setdiff1d(np.arange(len(V)), F.ravel())
    if unused.size:
        _fail_at(source, f"vertex {unused[0]} belongs to no face ({unused.size} such vertices)")
    repeated = np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2]))
    if repeated.size:
        _fail_at(source, f"face {repeated[0]}: a repeated vertex {F[repeated[0]].tolist()} (degenerate face)")
    diag = bounding_box_diagonal(V)
    area = _face_areas(V, F)
    flat = np.flatnonzero(~(area > AREA_FLOOR * diag ** 2))
    if flat.size:
        _fail_at(source, f"face {flat[0]}: zero area (degenerate face, {flat.size} such faces)")
    _check_edges(F, source)
    manifold = igl.is_vertex_manifold(F)
    if not np.all(manifold):
        _fail_at(source, f"vertex {int(np.flatnonzero(~manifold)[0])}: non-manifold vertex (two fans of faces meet)")
    count, component = igl.facet_components(F)
    if count > 1:
        second = int(np.flatnonzero(component != component[0])[0])
        _fail_at(source, f"{count} connected components (face {second} is not connected to face 0); "
                      "a shell is one piece")
    return np.ascontiguousarray(V), np.ascontiguousarray(F)


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A checked triangle mesh and its unit vertex normals.

    Attributes
    ----------
    vertices : (nv, 3) array
    faces : (nf, 3) int array
        Counter-clockwise seen from the side the normals point to.
    normals : (nv, 3) array
        Unit vertex normals, or given (the exact normals of a formula surface).  By default
        angle weighted (libigl) at interior vertices and, at boundary vertices, the normal of a
        quadratic height field fitted to the two rings of neighbours (second order, where the
        angle-weighted normal of the one-sided fan is first order;
        :func:`growshell.geometry.normals.vertex_normals`).
    source : str
        The file it came from, for messages.
    uv : (nv, 2) array or None
        Parameters (theta1, theta2) of the vertices, where known.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray = field(default=None, repr=False)
    source: str = "mesh"
    uv: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        V, F = check_triangle_mesh(self.vertices, self.faces, self.source)
        object.__setattr__(self, "vertices", V)
        object.__setattr__(self, "faces", F)
        if self.normals is None:
            n = mesh_normals.vertex_normals(V, F)
        else:
            n = np.asarray(self.normals, float)
            n = n / np.linalg.norm(n, axis=1, keepdims=True)
        if n.shape != V.shape or not np.all(np.isfinite(n)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(n), axis=1))[0]) if n.shape == V.shape else 0
            raise DegenerateSurfaceError(f"{self.source}: "
                                         + numbered(f"vertex {bad}: no normal (degenerate neighbourhood)"))
        object.__setattr__(self, "normals", n)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @cached_property
    def face_areas(self) -> np.ndarray:
        return _face_areas(self.vertices, self.faces)

    @cached_property
    def face_normals(self) -> np.ndarray:
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    @cached_property
    def centroids(self) -> np.ndarray:
        return self.vertices[self.faces].mean(axis=1)

    @cached_property
    def diagonal(self) -> float:
        return bounding_box_diagonal(self.vertices)

    @cached_property
    def mean_edge(self) -> float:
        V, F = self.vertices, self.faces
        e = np.concatenate([V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 1]], V[F[:, 0]] - V[F[:, 2]]])
        return float(np.mean(np.linalg.norm(e, axis=1)))

    @cached_property
    def boundary_vertices(self) -> np.ndarray:
        """Vertices on the boundary (empty for a closed mesh)."""
        return mesh_normals.boundary_vertices(self.faces)

    def corner_weights(self) -> np.ndarray:
        """``(nf, 3)``: tip angles over the angle sum at each vertex (for vertex averages)."""
        ang = tip_angles(self.vertices, self.faces)
        total = np.bincount(self.faces.ravel(), weights=ang.ravel(), minlength=self.n_vertices)
        return ang / total[self.faces]

    def to_vertices(self, face_values: np.ndarray) -> np.ndarray:
        """Angle-weighted average of per-face values ``(nf, ...)`` at the vertices ``(nv, ...)``."""
        w = self.corner_weights()
        vals = np.asarray(face_values, float)
        out = np.zeros((self.n_vertices,) + vals.shape[1:])
        for k in range(3):
            np.add.at(out, self.faces[:, k], w[:, k].reshape((-1,) + (1,) * (vals.ndim - 1)) * vals)
        return out


def face_jacobians(mesh: TriangleMesh, bary=(1 / 3, 1 / 3)) -> tuple[np.ndarray, np.ndarray]:
    """``(J0, J1)``, each ``(nf, 3, 3)``: ``dX/d(xi1, xi2, Z) = J0 + Z J1`` of the mesh's shell
    ``X = p(xi) + Z n(xi)`` (module docstring) at the barycentric point ``bary = (xi1, xi2)``."""
    V, N, F = mesh.vertices, mesh.normals, mesh.faces
    xi1, xi2 = bary
    p1, p2 = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
    n1, n2 = N[F[:, 1]] - N[F[:, 0]], N[F[:, 2]] - N[F[:, 0]]
    n = (1 - xi1 - xi2) * N[F[:, 0]] + xi1 * N[F[:, 1]] + xi2 * N[F[:, 2]]
    J0 = np.stack([p1, p2, n], axis=-1)
    J1 = np.stack([n1, n2, np.zeros_like(n1)], axis=-1)
    return J0, J1


def same_connectivity(reference: TriangleMesh, target: TriangleMesh) -> None:
    """:class:`MeshError` unless the two meshes have the same vertex count and the same faces
    (each row the same vertices in the same cyclic order): the vertex correspondence."""
    if reference.n_vertices != target.n_vertices:
        _fail(target.source, f"{target.n_vertices} vertices, the reference {reference.source} has "
                             f"{reference.n_vertices} (the meshes must correspond vertex by vertex)")
    if reference.n_faces != target.n_faces:
        _fail(target.source, f"{target.n_faces} faces, the reference {reference.source} has {reference.n_faces}")
    R, T = reference.faces, target.faces
    same = np.zeros(len(R), bool)
    for shift in range(3):
        same |= np.all(np.roll(T, shift, axis=1) == R, axis=1)
    if np.all(same):
        return
    f = int(np.flatnonzero(~same)[0])
    reversed_ = np.zeros(len(R), bool)
    for shift in range(3):
        reversed_ |= np.all(np.roll(T[:, ::-1], shift, axis=1) == R, axis=1)
    if np.all(reversed_):
        _fail_at(target.source, f"face {f}: the faces are wound opposite to the reference's ({T[f].tolist()} vs "
                             f"{R[f].tolist()}): the orientations disagree (reverse the winding of one mesh)")
    _fail_at(target.source, f"face {f}: vertices {T[f].tolist()}, the reference {reference.source} has "
                         f"{R[f].tolist()} (the meshes must have the same faces in the same order)")
