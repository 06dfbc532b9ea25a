"""The best rigid motion between two point sets (Kabsch), used by the shape error of a grown
surface and by growth histories (the motion that takes the reference to x_0)."""

from __future__ import annotations

import numpy as np

__all__ = ["kabsch"]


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
