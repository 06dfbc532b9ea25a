"""Prisms extruded from a triangle mesh along its vertex normals: the layers of a shell
``X = p + Z n``, ``0 <= Z <= 2h`` (the points and the cells, in one numbering)."""

from __future__ import annotations

import numpy as np

__all__ = ["prism_points", "prism_cells"]


def prism_points(vertices: np.ndarray, normals: np.ndarray, thickness: float, layers: int,
                 bottom: float = 0.0) -> np.ndarray:
    """``(layers + 1) * nv`` points: layer k at ``X = p + Z_k n``, ``Z_k = bottom + k 2h / layers``
    (``bottom``: 0 on the base, ``-h`` on the mid-surface)."""
    Z = np.linspace(bottom, bottom + thickness, layers + 1)
    return np.concatenate([vertices + z * normals for z in Z])


def prism_cells(faces: np.ndarray, n_vertices: int, layers: int) -> np.ndarray:
    """``(layers * nf, 6)`` prisms, layer-major: base triangle (counter-clockwise seen along the
    normal) then the triangle above it."""
    return np.concatenate([np.hstack([faces + k * n_vertices, faces + (k + 1) * n_vertices])
                           for k in range(layers)])
