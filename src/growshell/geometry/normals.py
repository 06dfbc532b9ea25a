"""Unit vertex normals of a triangle mesh, second order at the boundary too.

At an interior vertex the normal is the tip-angle weighted mean of the incident faces'
normals (libigl), unchanged.  At a boundary vertex that mean sees only the faces on one side:
it is the normal of a half disc, off by ``O(h kappa)``, and the differences of the vertex
normals across a boundary face (the ``J1`` of :func:`~growshell.geometry.triangle_mesh.face_jacobians`,
the bending part of a mesh design) are then ``O(1)`` wrong.  There :func:`vertex_normals`
fits the quadratic height field

    w(u, v) = a u + b v + c u^2 + d u v + e v^2

through the vertex to its two rings of neighbours, in the tangent frame of the angle-weighted
normal ``n0`` (least squares, five unknowns), and takes the normal of the fit at the vertex,
``n0 - a t1 - b t2`` normalised: exact on quadrics, ``O(h^2)`` on a smooth surface.

The fit is kept only where it is sound; elsewhere the vertex keeps ``n0``: fewer than
:data:`MIN_POINTS` neighbours, a condition number of the (scaled) normal equations above
:data:`MAX_CONDITION` (a strip one face wide, neighbours on a line), or a fitted normal that
turns from ``n0`` by more than :data:`MAX_TURN` or by more than :data:`TURN_FACTOR` times the
largest angle between ``n0`` and the neighbours' own normals (a noisy patch: the fit may not
turn the normal further than the neighbourhood itself does).  A flat patch fits ``w = 0``
and keeps ``n0`` exactly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["vertex_normals", "fitted_boundary_normals", "boundary_vertices", "MIN_POINTS", "MAX_CONDITION",
           "MAX_TURN", "TURN_FACTOR", "RINGS"]

#: neighbours (of the two rings) a boundary fit needs: five unknowns and one to spare
MIN_POINTS = 6
#: largest condition number of the fit's 5 x 5 normal equations (coordinates scaled to O(1))
MAX_CONDITION = 1e6
#: largest angle (radians) a fit may turn a boundary normal from the angle-weighted one
MAX_TURN = np.radians(30.0)
#: a fit may turn the normal by at most this times the spread of the neighbours' normals
TURN_FACTOR = 2.0
#: the rings of neighbours a boundary fit uses
RINGS = 2


def angle_weighted(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals, the face normals weighted by the tip angles (libigl), ``(nv, 3)``."""
    import igl

    return igl.per_vertex_normals(np.ascontiguousarray(vertices, float), np.ascontiguousarray(faces, np.int64),
                                  igl.PerVertexNormalsWeightingType.PER_VERTEX_NORMALS_WEIGHTING_TYPE_ANGLE)


def boundary_vertices(faces: np.ndarray) -> np.ndarray:
    """The vertices on an edge of one face only, sorted (empty for a closed mesh)."""
    F = np.asarray(faces, np.int64)
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    n = int(F.max()) + 1
    keys, counts = np.unique(edges[:, 0] * n + edges[:, 1], return_counts=True)
    once = keys[counts == 1]
    return np.unique(np.concatenate([once // n, once % n]))


def _ring_pairs(faces: np.ndarray, n_vertices: int, centres: np.ndarray, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """``(row, neighbour)``: every vertex within ``rings`` edges of ``centres[row]``, itself excluded."""
    from scipy import sparse

    F = np.asarray(faces)
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2], F[:, 1], F[:, 2], F[:, 0]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0], F[:, 0], F[:, 1], F[:, 2]])
    A = sparse.csr_matrix((np.ones(len(i), bool), (i, j)), shape=(n_vertices, n_vertices))
    reach = sparse.csr_matrix((np.ones(len(centres), bool), (np.arange(len(centres)), centres)),
                              shape=(len(centres), n_vertices))
    for _ in range(rings):
        reach = reach + reach @ A
    reach = reach.tocoo()
    keep = reach.col != centres[reach.row]
    return reach.row[keep], reach.col[keep]


def fitted_boundary_normals(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray,
                            centres: np.ndarray, rings: int = RINGS) -> tuple[np.ndarray, np.ndarray]:
    """``(n (m, 3), fitted (m,) bool)``: the normals of quadratic height fields (module
    docstring) at the vertices ``centres`` (m,), in the frames of ``normals`` (nv, 3, unit);
    where ``fitted`` is false, the row is ``normals[centres]`` unchanged."""
    V, N0 = np.asarray(vertices, float), np.asarray(normals, float)
    centres = np.asarray(centres, np.int64)
    m = len(centres)
    n0 = N0[centres]
    if m == 0:
        return n0.copy(), np.zeros(0, bool)
    # a tangent frame (t1, t2, n0) per centre
    seed = np.where(np.abs(n0[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(n0, seed)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n0, t1)
    row, col = _ring_pairs(faces, len(V), centres, rings)
    count = np.bincount(row, minlength=m)
    d = V[col] - V[centres[row]]
    scale = np.sqrt(np.bincount(row, weights=np.einsum("ij,ij->i", d, d), minlength=m) / np.maximum(count, 1))
    scale = np.where(scale > 0, scale, 1.0)
    d = d / scale[row, None]
    u, v = np.einsum("ij,ij->i", d, t1[row]), np.einsum("ij,ij->i", d, t2[row])
    w = np.einsum("ij,ij->i", d, n0[row])
    phi = np.stack([u, v, u * u, u * v, v * v], axis=1)
    M = np.zeros((m, 5, 5))
    rhs = np.zeros((m, 5))
    np.add.at(M, row, phi[:, :, None] * phi[:, None, :])
    np.add.at(rhs, row, phi * w[:, None])
    eig = np.linalg.eigvalsh(M)
    ok = (count >= MIN_POINTS) & (eig[:, 0] > eig[:, -1] / MAX_CONDITION)
    coef = np.zeros((m, 5))
    if np.any(ok):
        coef[ok] = np.linalg.solve(M[ok], rhs[ok][:, :, None])[:, :, 0]
    n = n0 - coef[:, [0]] * t1 - coef[:, [1]] * t2
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", n, n0), -1.0, 1.0))
    cosines = np.clip(np.einsum("ij,ij->i", N0[col], n0[row]), -1.0, 1.0)
    spread = np.zeros(m)
    np.maximum.at(spread, row, np.arccos(cosines))
    ok &= (turn <= MAX_TURN) & (turn <= TURN_FACTOR * spread)
    return np.where(ok[:, None], n, n0), ok


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals ``(nv, 3)``: angle weighted inside, fitted at the boundary (module docstring)."""
    n = angle_weighted(vertices, faces)
    boundary = boundary_vertices(faces)
    if boundary.size:
        n[boundary] = fitted_boundary_normals(vertices, faces, n, boundary)[0]
    return n
