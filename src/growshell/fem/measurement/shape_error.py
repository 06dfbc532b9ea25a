"""Shape error of a grown surface: best rigid motion (Kabsch) and distances."""

from __future__ import annotations

import numpy as np

from growshell.geometry.rigid_motion import kabsch

__all__ = ["kabsch", "shape_error", "mirror_error", "bounding_box_diagonal", "self_contact", "mesh_self_contact",
           "simulation_verdict"]


def bounding_box_diagonal(points) -> float:
    P = np.asarray(points, float).reshape(-1, 3)
    return float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))


def shape_error(simulated, target, weights=None, align: bool = True) -> dict:
    """Align ``simulated`` to ``target`` (same parameters, row by row) and measure them.

    ``align=False``: no motion (a held shell is where its supports put it).

    Returns
    -------
    dict with ``rms``, ``max`` (distances divided by the target's bounding-box diagonal),
    ``rms_abs``, ``max_abs``, ``diagonal``, ``rotation``, ``translation``, ``aligned``
    (the moved simulated points) and ``distance`` (per point).
    """
    P = np.asarray(simulated, float).reshape(-1, 3)
    Q = np.asarray(target, float).reshape(-1, 3)
    R, t = kabsch(P, Q, weights) if align else (np.eye(3), np.zeros(3))
    aligned = P @ R.T + t
    dist = np.linalg.norm(aligned - Q, axis=1)
    diag = bounding_box_diagonal(Q)
    if weights is None:
        rms = float(np.sqrt(np.mean(dist ** 2)))
    else:
        w = np.asarray(weights, float).ravel()
        rms = float(np.sqrt(np.sum(w * dist ** 2) / np.sum(w)))
    return {"rms": rms / diag, "max": float(dist.max()) / diag, "rms_abs": rms,
            "max_abs": float(dist.max()), "diagonal": diag, "rotation": R, "translation": t,
            "aligned": aligned, "distance": dist}


def mirror_error(simulated, target) -> dict:
    """:func:`shape_error` after the best *improper* orthogonal motion (a reflection included).

    A grown shell that has the target's metric but the opposite handedness (a right-handed
    coil grown left-handed) is far from the target and close to its mirror image: this
    error is then much smaller than the proper one.
    """
    P = np.asarray(simulated, float).reshape(-1, 3) * np.array([1.0, 1.0, -1.0])
    return shape_error(P, target)


def _local_spacing(points, shape) -> np.ndarray:
    """Per sample of an (n1, n2) grid: the largest distance to its grid neighbours."""
    P = np.asarray(points, float).reshape(tuple(shape) + (3,))
    h = np.zeros(tuple(shape))
    for axis in (0, 1):
        d = np.linalg.norm(np.diff(P, axis=axis), axis=-1)
        lo = [slice(None)] * 2
        hi = [slice(None)] * 2
        lo[axis] = slice(None, -1)
        hi[axis] = slice(1, None)
        h[tuple(lo)] = np.maximum(h[tuple(lo)], d)
        h[tuple(hi)] = np.maximum(h[tuple(hi)], d)
    return h.ravel()


def self_contact(simulated, target, shape, far: float = 4.0) -> dict:
    """Parts of the grown surface that meet although they lie apart in the target.

    ``simulated`` and ``target`` are the same (n1, n2) grid of base-surface samples.  A pair
    of samples counts when their grown distance is below their mean local grid spacing
    (grown) while in the target they are more than ``far`` target spacings apart: the grown
    sheet crosses or touches another part of itself.  The model has no contact, so such a
    state passes through itself and is not physical.  A state close to the target finds
    none (close pairs there are close in the target too, seams and poles included).

    Returns
    -------
    dict with ``pairs`` (count), ``fraction`` (of the samples involved), ``closest``
    (smallest grown distance among them, or None) and ``target_distance`` (largest target
    distance among them, or None).
    """
    P = np.asarray(simulated, float).reshape(-1, 3)
    Q = np.asarray(target, float).reshape(-1, 3)
    if P.shape != Q.shape or P.shape[0] != int(np.prod(shape)):
        raise ValueError(f"samples {P.shape}, {Q.shape} do not match the grid {tuple(shape)}")
    return _contact(P, Q, _local_spacing(P, shape), _local_spacing(Q, shape), far)


def _edge_spacing(points, faces) -> np.ndarray:
    """Per vertex of a triangle mesh: the longest of its edges."""
    F = np.asarray(faces, dtype=np.int64)
    edges = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    length = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
    h = np.zeros(len(points))
    np.maximum.at(h, edges[:, 0], length)
    np.maximum.at(h, edges[:, 1], length)
    return h


def mesh_self_contact(simulated, target, faces, far: float = 4.0) -> dict:
    """:func:`self_contact` of the vertices of a triangle mesh: the local spacing of a vertex is
    its longest edge, grown and in the target."""
    P = np.asarray(simulated, float).reshape(-1, 3)
    Q = np.asarray(target, float).reshape(-1, 3)
    if P.shape != Q.shape:
        raise ValueError(f"vertices {P.shape} and {Q.shape} differ")
    return _contact(P, Q, _edge_spacing(P, faces), _edge_spacing(Q, faces), far)


def _contact(P, Q, hp, hq, far: float) -> dict:
    from scipy.spatial import cKDTree

    pairs = cKDTree(P).query_pairs(r=float(hp.max()), output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        dp = np.linalg.norm(P[i] - P[j], axis=1)
        dq = np.linalg.norm(Q[i] - Q[j], axis=1)
        hit = (dp < 0.5 * (hp[i] + hp[j])) & (dq > far * np.maximum(hq[i], hq[j]))
        i, j, dp, dq = i[hit], j[hit], dp[hit], dq[hit]
    else:
        i = j = dp = dq = np.zeros(0)
    involved = np.unique(np.concatenate([i, j])).size
    return {"pairs": int(len(dp)), "fraction": involved / P.shape[0],
            "closest": float(dp.min()) if len(dp) else None,
            "target_distance": float(dq.max()) if len(dq) else None}


def simulation_verdict(summary: dict) -> str:
    """The verdict of a simulation in one line, from its ``simulation.json`` record:
    ``"PASSED: shape error RMS 9.5e-06 <= tolerance 5e-04 (max 2.4e-05)"``, or ``"FAILED: ..."``
    with the error and the tolerance, or the final solve that did not converge."""
    err, tol = summary["shape_error"], summary["tolerance"]
    measured = f"shape error RMS {err['rms']:.2e} {'<=' if err['rms'] <= tol else '>'} tolerance {tol:.0e} (max {err['max']:.2e})"
    if not summary["converged"]:
        return f"FAILED: the final solve did not converge; {measured}"
    return ("PASSED: " if summary["passed"] else "FAILED: ") + measured
