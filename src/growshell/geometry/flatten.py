"""Flat reference plates from a target mesh: low-distortion parametrisations (libigl).

``[reference] flatten = "lscm" | "arap" | "harmonic"`` makes the reference shell a flat plate
with the target's vertices and faces: least-squares conformal maps (LSCM, two boundary
vertices pinned), as-rigid-as-possible (ARAP, started from the harmonic map) or the harmonic
map with the boundary on a circle.  The plate is scaled so that its area is ``scale**2``
times the target's (``scale = 1``: the total area preserved) and oriented so that its normal
``+z`` agrees with the target's winding.  The choice decides how much the plate has to grow
where; the design reports the resulting growth range.
"""

from __future__ import annotations

import numpy as np

from growshell.geometry.triangle_mesh import MeshError, TriangleMesh, numbered

__all__ = ["FLATTENINGS", "flatten"]

FLATTENINGS = ("lscm", "arap", "harmonic")


def _boundary(mesh: TriangleMesh) -> np.ndarray:
    import igl

    if mesh.boundary_vertices.size == 0:
        raise MeshError(f"{mesh.source}: reference.flatten: the target mesh is closed (no boundary); "
                        "a closed surface cannot be flattened into one plate")
    return igl.boundary_loop(mesh.faces)


def _harmonic(mesh: TriangleMesh) -> np.ndarray:
    import igl

    loop = _boundary(mesh)
    circle = igl.map_vertices_to_circle(mesh.vertices, loop.astype(np.int32))
    return igl.harmonic(mesh.vertices, mesh.faces, loop, circle, 1)


def _lscm(mesh: TriangleMesh) -> np.ndarray:
    import igl

    loop = _boundary(mesh)
    P = mesh.vertices[loop]
    d = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=-1) if len(loop) <= 2000 else None
    if d is None:  # a long boundary: the farthest vertex from the first, then from that one
        a = int(np.argmax(np.linalg.norm(P - P[0], axis=1)))
        b = int(np.argmax(np.linalg.norm(P - P[a], axis=1)))
    else:
        a, b = np.unravel_index(int(np.argmax(d)), d.shape)
    pins = np.array([loop[a], loop[b]], dtype=np.int64)
    uv, _ = igl.lscm(mesh.vertices, mesh.faces, pins, np.array([[0.0, 0.0], [1.0, 0.0]]))
    return uv


def _arap(mesh: TriangleMesh) -> np.ndarray:
    import igl

    start = _harmonic(mesh)
    data = igl.ARAPData()
    data.max_iter = 100
    pin = np.array([int(_boundary(mesh)[0])], dtype=np.int32)
    igl.arap_precomputation(mesh.vertices, mesh.faces, 2, pin, data)
    return igl.arap_solve(start[pin], data, start)


def flatten(target: TriangleMesh, method: str, scale: float = 1.0) -> TriangleMesh:
    """The flat plate ``(u, v, 0)`` of ``target``'s vertices by ``method`` (:data:`FLATTENINGS`).

    Raises :class:`MeshError` for a closed target or a map that folds a face over.
    """
    if method not in FLATTENINGS:
        raise MeshError(f"reference.flatten: unknown method {method!r} (one of {', '.join(FLATTENINGS)})")
    uv = {"lscm": _lscm, "arap": _arap, "harmonic": _harmonic}[method](target)
    if not np.all(np.isfinite(uv)):
        raise MeshError(f"{target.source}: reference.flatten = {method!r}: the parametrisation failed "
                        "(non-finite coordinates)")
    F = target.faces
    a, b, c = (uv[F[:, k]] for k in range(3))
    signed = 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    if np.sum(signed) < 0:  # orient the plate like the target's winding (normal +z)
        uv[:, 0] *= -1
        signed = -signed
    folded = np.flatnonzero(signed <= 0)
    if folded.size:
        raise MeshError(numbered(f"{target.source}: reference.flatten = {method!r}: face {folded[0]} is folded "
                                 f"over in the plate ({folded.size} faces); try another method"))
    factor = float(scale) * np.sqrt(np.sum(target.face_areas) / np.sum(signed))
    plate = np.column_stack([factor * (uv - uv.mean(axis=0)), np.zeros(len(uv))])
    normals = np.tile([0.0, 0.0, 1.0], (len(uv), 1))
    return TriangleMesh(plate, F, normals=normals, source=f"{target.source} (flattened: {method})")
