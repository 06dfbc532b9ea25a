"""Shape error of a grown surface: best rigid motion (Kabsch) and distances."""

from __future__ import annotations

import numpy as np

__all__ = ["kabsch", "shape_error", "bounding_box_diagonal"]


def kabsch(points, targets, weights=None) -> tuple[np.ndarray, np.ndarray]:
    """The proper rotation R and translation t minimising ``sum w |R p + t - q|^2``.

    Parameters
    ----------
    points, targets : (N, 3) arrays
    weights : (N,) array or None

    Returns
    -------
    R : (3, 3) array, det R = +1
    t : (3,) array
    """
    P = np.asarray(points, float).reshape(-1, 3)
    Q = np.asarray(targets, float).reshape(-1, 3)
    if P.shape != Q.shape:
        raise ValueError(f"point sets differ in shape: {P.shape} vs {Q.shape}")
    w = np.ones(len(P)) if weights is None else np.asarray(weights, float).ravel()
    w = w / w.sum()
    pc = w @ P
    qc = w @ Q
    H = (P - pc).T @ ((Q - qc) * w[:, None])
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    t = qc - R @ pc
    return R, t


def bounding_box_diagonal(points) -> float:
    P = np.asarray(points, float).reshape(-1, 3)
    return float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))


def shape_error(simulated, target, weights=None) -> dict:
    """Align ``simulated`` to ``target`` (same parameters, row by row) and measure them.

    Returns
    -------
    dict with ``rms``, ``max`` (distances divided by the target's bounding-box diagonal),
    ``rms_abs``, ``max_abs``, ``diagonal``, ``rotation``, ``translation``, ``aligned``
    (the moved simulated points) and ``distance`` (per point).
    """
    P = np.asarray(simulated, float).reshape(-1, 3)
    Q = np.asarray(target, float).reshape(-1, 3)
    R, t = kabsch(P, Q, weights)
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
