"""VTU (ParaView) output of surfaces sampled on the design grid.

Each surface is a structured ``(n1, n2)`` grid of points, written as an unstructured
mesh of quadrilaterals with meshio's binary (zlib-compressed) VTU writer.  Point index
``i * n2 + j`` is the point at ``(theta1[i], theta2[j])``; quads run
``(i, j), (i+1, j), (i+1, j+1), (i, j+1)``, so their normals point along ``g1 x g2``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import meshio
import numpy as np

_RESERVED = ("surface_id", "theta1", "theta2")


def _quads(n1: int, n2: int, offset: int = 0) -> np.ndarray:
    """Quad connectivity ``(n_quads, 4)`` of an ``(n1, n2)`` point grid."""
    idx = np.arange(n1 * n2).reshape(n1, n2) + offset
    return np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)


def _flat_point_data(point_data: Mapping[str, np.ndarray] | None, n1: int, n2: int) -> dict[str, np.ndarray]:
    """Reshape ``(n1, n2)``, ``(n1, n2, 3)``, ``(n1, n2, 3, 3)`` arrays to VTK layout."""
    out = {}
    for name, value in (point_data or {}).items():
        if name in _RESERVED:
            raise ValueError(f"point data name {name!r} is reserved")
        arr = np.asarray(value)
        if arr.shape[:2] != (n1, n2) or arr.shape[2:] not in ((), (3,), (3, 3)):
            raise ValueError(f"point data {name!r}: expected shape ({n1}, {n2}) [+ (3,) or (3, 3)], got {arr.shape}")
        arr = arr.astype(np.int32 if arr.dtype.kind in "bi" else float, copy=False)
        npts = n1 * n2
        out[name] = arr.reshape(npts) if arr.ndim == 2 else arr.reshape(npts, -1)
    return out


def _theta_data(theta1, theta2, n1: int, n2: int) -> dict[str, np.ndarray]:
    if theta1 is None and theta2 is None:
        return {}
    if theta1 is None or theta2 is None:
        raise ValueError("give both theta1 and theta2 or neither")
    t1, t2 = np.asarray(theta1, dtype=float), np.asarray(theta2, dtype=float)
    if t1.shape != (n1,) or t2.shape != (n2,):
        raise ValueError(f"theta1, theta2 must have shapes ({n1},), ({n2},), got {t1.shape}, {t2.shape}")
    T1, T2 = np.meshgrid(t1, t2, indexing="ij")
    return {"theta1": T1.ravel(), "theta2": T2.ravel()}


def _points(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] < 2 or arr.shape[1] < 2:
        raise ValueError(f"surface {name!r}: expected points of shape (n1>=2, n2>=2, 3), got {arr.shape}")
    return arr


def write_surfaces_vtu(path, surfaces: Mapping[str, np.ndarray], point_data: Mapping[str, np.ndarray] | None = None,
                       *, theta1=None, theta2=None) -> Path:
    """Write several surfaces on the same grid into one VTU file.

    Parameters
    ----------
    path : path-like
        Output ``.vtu`` file.
    surfaces : dict of str -> ndarray, shape (n1, n2, 3)
        Point positions, e.g. ``{"reference": S, "target": X}``; all on the same grid.
    point_data : dict of str -> ndarray, shape (n1, n2), (n1, n2, 3) or (n1, n2, 3, 3)
        Fields on the grid, repeated for every surface.  Vectors become 3-component and
        tensors 9-component (row-major xx, xy, ..., zz: VTK tensors) arrays.  Integer
        and boolean arrays are written as int32, all others as float64.
    theta1 : ndarray, shape (n1,), optional
    theta2 : ndarray, shape (n2,), optional
        If given, the point data ``theta1`` and ``theta2`` hold each point's parameters.

    Returns
    -------
    pathlib.Path

    Notes
    -----
    The points of the surfaces are concatenated in the order of ``surfaces``
    (``n_surfaces * n1 * n2`` points, ``n_surfaces * (n1-1) * (n2-1)`` quads); the int32
    point data ``surface_id`` is the position of a point's surface in that order (use
    ParaView's Threshold filter on it to show one surface).  The names ``surface_id``,
    ``theta1`` and ``theta2`` are reserved.
    """
    if not surfaces:
        raise ValueError("no surfaces to write")
    arrays = [_points(name, value) for name, value in surfaces.items()]
    n1, n2 = arrays[0].shape[:2]
    for name, arr in zip(surfaces, arrays):
        if arr.shape[:2] != (n1, n2):
            raise ValueError(f"surface {name!r}: grid {arr.shape[:2]} differs from ({n1}, {n2})")
    count, npts = len(arrays), n1 * n2
    data = {"surface_id": np.repeat(np.arange(count, dtype=np.int32), npts)}
    for name, value in {**_theta_data(theta1, theta2, n1, n2), **_flat_point_data(point_data, n1, n2)}.items():
        data[name] = np.concatenate([value] * count)
    points = np.concatenate([arr.reshape(npts, 3) for arr in arrays])
    cells = np.concatenate([_quads(n1, n2, k * npts) for k in range(count)])
    path = Path(path)
    meshio.write(path, meshio.Mesh(points, [("quad", cells)], point_data=data), file_format="vtu")
    return path


def write_structured_surface_vtu(path, points, point_data: Mapping[str, np.ndarray] | None = None,
                                 *, theta1=None, theta2=None) -> Path:
    """Write one surface as a VTU quad mesh.

    Parameters
    ----------
    path : path-like
        Output ``.vtu`` file.
    points : ndarray, shape (n1, n2, 3)
    point_data : dict of str -> ndarray, shape (n1, n2), (n1, n2, 3) or (n1, n2, 3, 3)
        As in :func:`write_surfaces_vtu`.
    theta1 : ndarray, shape (n1,), optional
    theta2 : ndarray, shape (n2,), optional
        If given, written as point data ``theta1`` and ``theta2``.

    Returns
    -------
    pathlib.Path
    """
    pts = _points("points", points)
    n1, n2 = pts.shape[:2]
    data = {**_theta_data(theta1, theta2, n1, n2), **_flat_point_data(point_data, n1, n2)}
    path = Path(path)
    mesh = meshio.Mesh(pts.reshape(-1, 3), [("quad", _quads(n1, n2))], point_data=data)
    meshio.write(path, mesh, file_format="vtu")
    return path
