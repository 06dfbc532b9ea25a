"""Growth-tensor tables (CSV, NPZ), per-component grid tables and JSON.

All numbers are written with ``%.17g``, which reads back to the identical double.
Arrays are on the design grid ``theta1 (n1,)`` x ``theta2 (n2,)`` with "ij" indexing,
tensors ``(n1, n2, 3, 3)`` with Cartesian components, first index the row.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from growshell.errors import GrowshellError

AXES = "xyz"
#: Names of the tensor columns of the growth table, G0_xx ... G1_zz (row-major).
TENSOR_COLUMNS = tuple(f"{g}_{a}{b}" for g in ("G0", "G1") for a in AXES for b in AXES)
#: The fixed leading columns of the growth table.
GROWTH_COLUMNS = ("theta1", "theta2") + TENSOR_COLUMNS
_FORBIDDEN = set(',"\'\r\n\t/\\')


class TableFormatError(GrowshellError):
    """A growth table read back from disk is not in the format growshell writes."""


def _grid(theta1, theta2) -> tuple[np.ndarray, np.ndarray]:
    t1 = np.asarray(theta1, dtype=float)
    t2 = np.asarray(theta2, dtype=float)
    if t1.ndim != 1 or t2.ndim != 1 or t1.size == 0 or t2.size == 0:
        raise ValueError(f"theta1, theta2 must be non-empty vectors, got shapes {t1.shape}, {t2.shape}")
    return t1, t2


def _shaped(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value)
    if np.iscomplexobj(arr):
        raise ValueError(f"{name}: complex values cannot be written")
    arr = arr.astype(float, copy=False)
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    return arr


def _check_name(name: str, reserved) -> None:
    if not isinstance(name, str) or not name or name != name.strip():
        raise ValueError(f"field name {name!r}: must be a non-empty string without outer blanks")
    if _FORBIDDEN & set(name):
        raise ValueError(f"field name {name!r}: must not contain any of , \" ' / \\ tab newline")
    if name in reserved:
        raise ValueError(f"field name {name!r}: clashes with a fixed column")


def write_growth_table(path_csv, path_npz, theta1, theta2, G0, G1, fields: Mapping[str, np.ndarray] | None = None):
    """Write the growth tensors on the design grid as CSV and NPZ.

    Parameters
    ----------
    path_csv, path_npz : path-like
        Output files.  ``path_npz`` is written as given (no ``.npz`` is appended).
    theta1 : ndarray, shape (n1,)
    theta2 : ndarray, shape (n2,)
    G0, G1 : ndarray, shape (n1, n2, 3, 3)
        ``G = G0 + Z G1``; ``G0[i, j, a, b]`` is component ``ab`` at
        ``(theta1[i], theta2[j])``.
    fields : dict of str -> ndarray, shape (n1, n2)
        Extra columns, written after the tensor columns in insertion order.  Names must
        not contain ``, " ' / \\``, tabs or newlines, nor repeat a fixed column.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        ``path_csv`` and ``path_npz``.

    Notes
    -----
    CSV: one header row ``theta1,theta2,G0_xx,G0_xy,G0_xz,G0_yx,...,G0_zz,G1_xx,...,G1_zz``
    followed by the field names, then ``n1 * n2`` rows, one per grid point, theta1
    varying slowest (``meshgrid(theta1, theta2, indexing="ij")`` flattened); numbers as
    ``%.17g`` (exact round trip), non-finite values as ``nan``/``inf``.
    NPZ (compressed): ``theta1 (n1,)``, ``theta2 (n2,)``, ``G0``, ``G1 (n1, n2, 3, 3)`` and
    each field ``(n1, n2)`` under its own name.
    """
    t1, t2 = _grid(theta1, theta2)
    n1, n2 = t1.size, t2.size
    g0 = _shaped("G0", G0, (n1, n2, 3, 3))
    g1 = _shaped("G1", G1, (n1, n2, 3, 3))
    fields = dict(fields or {})
    reserved = set(GROWTH_COLUMNS) | {"G0", "G1"}
    arrays = {}
    for name, value in fields.items():
        _check_name(name, reserved)
        arrays[name] = _shaped(f"field {name!r}", value, (n1, n2))

    T1, T2 = np.meshgrid(t1, t2, indexing="ij")
    npts = n1 * n2
    columns = [T1.reshape(npts, 1), T2.reshape(npts, 1), g0.reshape(npts, 9), g1.reshape(npts, 9)]
    columns += [a.reshape(npts, 1) for a in arrays.values()]
    table = np.hstack(columns)
    header = ",".join(GROWTH_COLUMNS + tuple(arrays))
    path_csv, path_npz = Path(path_csv), Path(path_npz)
    with open(path_csv, "w", encoding="utf-8", newline="\n") as fh:
        np.savetxt(fh, table, fmt="%.17g", delimiter=",", header=header, comments="")
    with open(path_npz, "wb") as fh:
        np.savez_compressed(fh, theta1=t1, theta2=t2, G0=g0, G1=g1, **arrays)
    return path_csv, path_npz


def read_growth_table(path_csv) -> dict:
    """Read a growth table written by :func:`write_growth_table`.

    Parameters
    ----------
    path_csv : path-like

    Returns
    -------
    dict
        ``theta1 (n1,)``, ``theta2 (n2,)``, ``G0``, ``G1 (n1, n2, 3, 3)`` and ``fields``,
        a dict of the extra columns ``(n1, n2)`` in file order.  Values are bit-identical
        to what was written.

    Raises
    ------
    TableFormatError
        The header does not start with the fixed columns, rows have the wrong number of
        values, or the points do not form an "ij"-ordered tensor grid.
    """
    path_csv = Path(path_csv)
    with open(path_csv, encoding="utf-8") as fh:
        header = fh.readline().rstrip("\r\n").split(",")
        if tuple(header[: len(GROWTH_COLUMNS)]) != GROWTH_COLUMNS:
            raise TableFormatError(
                f"{path_csv}: header must start with {','.join(GROWTH_COLUMNS[:3])},..., got {','.join(header[:3])},...")
        try:
            table = np.loadtxt(fh, delimiter=",", dtype=float, ndmin=2)
        except ValueError as exc:
            raise TableFormatError(f"{path_csv}: unreadable table: {exc}") from None
    if table.size == 0:
        raise TableFormatError(f"{path_csv}: no data rows")
    if table.shape[1] != len(header):
        raise TableFormatError(f"{path_csv}: {table.shape[1]} values per row, header names {len(header)}")
    col1, col2 = table[:, 0], table[:, 1]
    changes = np.flatnonzero(col1 != col1[0])
    n2 = int(changes[0]) if changes.size else col1.size
    n1 = col1.size // n2
    T1 = col1.reshape(n1, n2) if n1 * n2 == col1.size else None
    if T1 is None or not (np.all(T1 == T1[:, :1])
                          and np.all(col2.reshape(n1, n2) == col2[:n2])):
        raise TableFormatError(f"{path_csv}: points are not an ij-ordered theta1 x theta2 grid")
    return {
        "theta1": T1[:, 0].copy(),
        "theta2": col2[:n2].copy(),
        "G0": table[:, 2:11].reshape(n1, n2, 3, 3).copy(),
        "G1": table[:, 11:20].reshape(n1, n2, 3, 3).copy(),
        "fields": {name: table[:, len(GROWTH_COLUMNS) + k].reshape(n1, n2).copy()
                   for k, name in enumerate(header[len(GROWTH_COLUMNS):])},
    }


def write_grid_tables(directory, theta1, theta2, tensors: Mapping[str, np.ndarray], frame_name: str) -> list[Path]:
    """Write one matrix-layout CSV table per tensor component (e.g. for Abaqus users).

    Parameters
    ----------
    directory : path-like
        Created if missing.
    theta1 : ndarray, shape (n1,)
    theta2 : ndarray, shape (n2,)
    tensors : dict of str -> ndarray, shape (n1, n2, 3, 3)
        E.g. ``{"G0": G0, "G1": G1}``.
    frame_name : str
        The basis the components refer to (e.g. ``"cartesian"``); recorded in
        ``README.txt``.  Use one directory per frame.

    Returns
    -------
    list of pathlib.Path
        The CSV files, in tensor order and component order 11, 12, ..., 33.

    Notes
    -----
    File ``{name}_{a}{b}.csv`` (a, b = 1, 2, 3; component ``T[..., a-1, b-1]``) is an
    ``(n1 + 1) x (n2 + 1)`` matrix::

        theta1\\theta2, theta2[0], theta2[1], ..., theta2[n2-1]
        theta1[0],      T[0,0],    T[0,1],    ..., T[0,n2-1]
        ...
        theta1[n1-1],   T[n1-1,0], ...,            T[n1-1,n2-1]

    i.e. rows are theta1 values, columns theta2 values, the top-left cell is the literal
    text ``theta1\\theta2``; numbers as ``%.17g``.  ``README.txt`` names the frame and
    repeats this layout.
    """
    t1, t2 = _grid(theta1, theta2)
    n1, n2 = t1.size, t2.size
    if not isinstance(frame_name, str) or "\n" in frame_name:
        raise ValueError(f"frame_name must be a one-line string, got {frame_name!r}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, value in tensors.items():
        _check_name(name, ())
        arr = _shaped(f"tensor {name!r}", value, (n1, n2, 3, 3))
        for a in range(3):
            for b in range(3):
                body = np.column_stack([t1, arr[:, :, a, b]])
                header = "theta1\\theta2," + ",".join("%.17g" % v for v in t2)
                path = directory / f"{name}_{a + 1}{b + 1}.csv"
                with open(path, "w", encoding="utf-8", newline="\n") as fh:
                    np.savetxt(fh, body, fmt="%.17g", delimiter=",", header=header, comments="")
                written.append(path)
    readme = (
        f"Growth tensor components in the {frame_name} frame, one file per component.\n"
        "File NAME_ab.csv holds component (a, b) (a = row, b = column, 1..3) of tensor NAME.\n"
        "Layout: first row 'theta1\\theta2' then the theta2 grid values; each further row\n"
        "a theta1 value followed by the component at (theta1, theta2_1 ... theta2_n2).\n"
        f"Grid: n1 = {n1} theta1 values, n2 = {n2} theta2 values. Numbers are %.17g.\n"
        "Files: " + ", ".join(p.name for p in written) + "\n"
    )
    (directory / "README.txt").write_text(readme, encoding="utf-8")
    return written


def _jsonable(obj):
    """Convert numpy values, paths and non-finite floats (-> None) for strict JSON."""
    if isinstance(obj, Mapping):
        return {_json_key(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, complex):
        raise TypeError(f"complex value {obj!r} is not JSON serialisable")
    return obj


def _json_key(key) -> str:
    if isinstance(key, np.generic):
        key = key.item()
    if isinstance(key, str):
        return key
    if isinstance(key, (bool, int, float)) or key is None:
        return json.dumps(key)
    raise TypeError(f"JSON object key {key!r} must be a string or a number")


def write_json(path, data) -> Path:
    """Write ``data`` as pretty, strict JSON (UTF-8, two-space indent, final newline).

    Parameters
    ----------
    path : path-like
    data : object
        Nested dicts/lists/tuples of str, int, float, bool, None, numpy scalars and
        arrays (arrays become nested lists) and paths (strings).  NaN and +-inf become
        ``null``; numeric dict keys become strings.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    TypeError
        For values JSON cannot represent (complex numbers, arbitrary objects).
    """
    path = Path(path)
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False, ensure_ascii=False)
    path.write_text(text + "\n", encoding="utf-8")
    return path
