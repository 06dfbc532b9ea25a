"""Reading and writing triangle-mesh files: OBJ (with texture coordinates), PLY, STL, OFF, VTU.

OBJ files are read by libigl (``readOBJ``: positions, texture coordinates and the corners'
texture indices), the other formats by meshio.  Every failure is one line naming the file:
not found, empty, not a mesh of that format (binary garbage), non-triangle faces, too large.
The checks of the mesh itself (manifold, degenerate faces, ...) are
:func:`growshell.geometry.triangle_mesh.check_triangle_mesh`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from growshell.geometry.triangle_mesh import MeshError

__all__ = ["MeshFile", "read_mesh_file", "obj_text", "MESH_SUFFIXES", "MAX_MESH_BYTES", "MAX_FACES"]

log = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".vtu")
MAX_MESH_BYTES = 1 << 30        #: largest mesh file read (1 GiB)
MAX_FACES = 4_000_000           #: largest face count accepted


@dataclass(frozen=True)
class MeshFile:
    """What a mesh file holds: ``vertices (nv, 3)``, ``faces (nf, 3)`` and, for an OBJ with
    texture coordinates, ``uv (nv, 2)`` per vertex (the texture coordinate of each vertex's
    first corner) and ``uv_corners (nf, 3, 2)`` (those of every corner: they differ at seams)."""

    path: str
    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray | None = None
    uv_corners: np.ndarray | None = None


def _fail(path: str, message: str):
    raise MeshError(f"{path}: {message}")


@contextlib.contextmanager
def _captured_output():
    """Route the readers' messages into the debug log: meshio's Python prints and libigl's C++
    output, which goes to file descriptors 1 and 2 (e.g. "Failed to cast F to matrix" on stdout)."""
    import io

    chatter = io.StringIO()
    with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
        with _captured_fd(1), _captured_fd(2):
            yield
    if chatter.getvalue().strip():
        log.debug("mesh reader: %s", chatter.getvalue().strip().splitlines()[0])


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (C++ ``std::cout`` writes through them, fully buffered
    when stdout is a pipe or a file), so that nothing the reader wrote leaks out later."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # pragma: no cover - no C library to flush
        pass


@contextlib.contextmanager
def _captured_fd(fd: int):
    """Send what is written to file descriptor ``fd`` (1 or 2) to a temporary file, then log it."""
    try:
        saved = os.dup(fd)
    except OSError:  # pragma: no cover - no such descriptor
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        for stream in (sys.__stdout__, sys.__stderr__, sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        _flush_c_stdio()
        os.dup2(tmp.fileno(), fd)
        try:
            yield
        finally:
            _flush_c_stdio()
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read(4000).decode("utf-8", "replace").strip()
            if text:
                log.debug("mesh reader (fd %d): %s", fd, text.splitlines()[0])


def _read_obj(path: Path, shown: str) -> MeshFile:
    import igl

    with open(path, "rb") as stream:
        head = stream.read(1 << 16)
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not a cut multi-byte character at the end
            _fail(shown, f"not a text OBJ file (invalid byte at offset {exc.start})")
    try:
        with _captured_output():
            V, TC, _N, F, FTC, _FN = igl.readOBJ(str(path))
    except RuntimeError:  # libigl refuses the file: meshio's reader tells what is in it (e.g. nan)
        return _read_meshio(path, shown)
    if F.size and F.shape[1] != 3:
        _fail(shown, f"faces with {F.shape[1]} vertices: only triangle meshes are supported (triangulate it)")
    if V.size == 0 or F.size == 0:
        _fail(shown, "no vertices or no triangle faces (empty or not an OBJ mesh)")
    uv = corners = None
    if TC.size and FTC.shape == F.shape:
        if np.any((FTC < 0) | (FTC >= len(TC))):
            _fail(shown, "texture-coordinate index out of range")
        corners = TC[FTC][..., :2]
        uv = np.full((len(V), 2), np.nan)
        order = np.argsort(F.ravel(), kind="stable")[::-1]  # first corner of each vertex wins
        uv[F.ravel()[order]] = corners.reshape(-1, 2)[order]
    return MeshFile(shown, V, F, uv, corners)


def _read_meshio(path: Path, shown: str) -> MeshFile:
    import meshio

    fmt = {".ply": "ply", ".stl": "stl", ".off": "off", ".vtu": "vtu", ".obj": "obj"}[path.suffix.lower()]
    try:
        with _captured_output(), np.errstate(all="ignore"):
            m = meshio.read(str(path), file_format=fmt)
    except (Exception, SystemExit) as exc:  # meshio raises many kinds (and exits) for a corrupt file
        detail = "" if isinstance(exc, SystemExit) else f" ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})" \
            if str(exc) else f" ({type(exc).__name__})"
        _fail(shown, f"not a readable {fmt.upper()} mesh{detail}")
    blocks = [c for c in m.cells if len(c.data)]
    other = sorted({c.type for c in blocks if c.type not in ("triangle", "vertex", "line")})
    if other:
        _fail(shown, f"cells of type {', '.join(other)}: only triangle surface meshes are supported")
    tri = [c.data for c in blocks if c.type == "triangle"]
    if not len(m.points) or not tri:
        _fail(shown, "no vertices or no triangle faces (empty mesh)")
    V = np.asarray(m.points, float)
    if V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    return MeshFile(shown, V, np.concatenate(tri).astype(np.int64))


def read_mesh_file(path: str | os.PathLike, shown: str | None = None) -> MeshFile:
    """Read a triangle mesh (suffixes :data:`MESH_SUFFIXES`); ``shown``: its name in messages."""
    path = Path(path)
    shown = shown or str(path)
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        _fail(shown, f"unknown mesh format {path.suffix or '(no suffix)'!r} (supported: {', '.join(MESH_SUFFIXES)})")
    try:
        size = path.stat().st_size
    except OSError as exc:
        _fail(shown, f"cannot read mesh file: {exc.strerror or exc}")
    if not path.is_file():
        _fail(shown, "not a file")
    if size == 0:
        _fail(shown, "empty file")
    if size > MAX_MESH_BYTES:
        _fail(shown, f"mesh file too large ({size} bytes, at most {MAX_MESH_BYTES})")
    data = _read_obj(path, shown) if suffix == ".obj" else _read_meshio(path, shown)
    if len(data.faces) > MAX_FACES:
        _fail(shown, f"{len(data.faces)} faces, more than the {MAX_FACES} supported")
    return data


def obj_text(vertices, faces, uv=None, header: str = "") -> str:
    """The text of an OBJ file (``uv``: per-vertex texture coordinates, written as ``vt`` with the
    vertex indices); numbers with 17 significant digits (exact round trip)."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(vertices, float)]
    F = np.asarray(faces, np.int64) + 1
    if uv is not None:
        lines += [f"vt {u:.17g} {v:.17g}" for u, v in np.asarray(uv, float)]
        lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in F]
    else:
        lines += [f"f {a} {b} {c}" for a, b, c in F]
    return "\n".join(lines) + "\n"
