"""What holds a shell and what loads it: ``[simulation.supports]`` and ``[simulation.loads]``
(no NGSolve here).

.. code-block:: toml

    [simulation.supports]
    clamped = ["theta2 = 0"]         # formula cases: edges of the parameter box, "theta1 = a1",
                                     # "theta2 = b2" or the names "theta2_start", "theta1_end"...
                                     # mesh cases: "boundary" (every boundary loop), "loop K"
                                     # (the K-th boundary loop, longest first) or vertex numbers
    [simulation.loads]
    gravity = [0.0, 0.0, -9.81]      # m/s^2, the acceleration of gravity
    density = 1100.0                 # kg/m^3, of the reference shell
    pressure = 0.0                   # Pa, a follower pressure on pressure_face
    pressure_face = "base"           # "base" (Z = 0) or "top" (Z = 2h)
    load_after_growth = false        # true: grow unloaded, then ramp the loads

Units are SI and consistent with ``youngs_modulus`` (Pa): lengths of the case in metres,
forces in newtons.  A clamped face (the whole thickness over the named edge) is held at the
**target** shell ``x + Z n_t``: the support has the designed shape, so that a stress-free
design is also an equilibrium of the held shell; along the growth path the face moves from
the reference shell to the target with the growth parameter ``s``.  A positive pressure
pushes its face into the shell (on the base face, along +n: a tube whose normal points out
is inflated).  The pressure is the work of the enclosed volume, ``-p V`` with
``V = 1/3 int phi . (phi,1 x phi,2)`` over the face: a follower load exactly where the
face's boundary is clamped or closed (:func:`free_edges_of_face`).
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from growshell.errors import GrowshellError, SettingError

__all__ = ["Supports", "Loads", "LoadSettingError", "SUPPORT_KEYS", "LOAD_KEYS", "PRESSURE_FACES", "clamped_edges",
           "free_edges_of_face", "check_formula_supports", "mesh_clamped_vertices", "free_boundary_vertices", "EDGE_NAMES"]

SUPPORT_KEYS = ("clamped",)
LOAD_KEYS = ("gravity", "density", "pressure", "pressure_face", "load_after_growth")
PRESSURE_FACES = ("base", "top")
#: The lateral faces of the parameter box (``growshell.fem.discretisations.box.BOUNDARIES`` less base and top).
EDGE_NAMES = ("theta1_start", "theta1_end", "theta2_start", "theta2_end")


#: A bad value in ``[simulation.supports]`` or ``[simulation.loads]`` (key e.g. ``"loads.density"``).
LoadSettingError = SettingError


def _real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _table(table, name: str, keys) -> dict:
    if not isinstance(table, Mapping):
        raise LoadSettingError(name, f"a table [simulation.{name}]", table)
    unknown = [k for k in table if k not in keys]
    if unknown:
        raise GrowshellError(f"simulation.{name}: unknown key {unknown[0]!r} (allowed: {', '.join(keys)})")
    return dict(table)


@dataclass(frozen=True)
class Supports:
    """What holds the shell: ``clamped`` entries (strings, or vertex numbers for mesh cases).

    Empty: nothing holds it, and three base vertices remove the rigid motions only.
    """

    clamped: tuple = ()

    def __post_init__(self):
        value = self.clamped
        if isinstance(value, (str, int)) or not isinstance(value, (list, tuple)):
            raise LoadSettingError("supports.clamped", "a list of edges (e.g. [\"theta2 = 0\"])", value)
        for i, entry in enumerate(value):
            ok = (isinstance(entry, str) and entry.strip()) or (isinstance(entry, int) and not isinstance(entry, bool)
                                                                and entry >= 0)
            if not ok:
                raise LoadSettingError(f"supports.clamped[{i}]",
                                       "an edge such as \"theta2 = 0\" or a vertex number (from 0)", entry)
        object.__setattr__(self, "clamped", tuple(value))

    @classmethod
    def from_table(cls, table) -> "Supports":
        return cls(**_table(table, "supports", SUPPORT_KEYS))

    @property
    def held(self) -> bool:
        return bool(self.clamped)

    def as_dict(self) -> dict:
        return {"clamped": list(self.clamped)}


@dataclass(frozen=True)
class Loads:
    """Body force ``density * gravity`` per reference volume and a follower ``pressure`` on
    ``pressure_face``, ramped with the growth or, with ``load_after_growth``, after it."""

    gravity: tuple = (0.0, 0.0, 0.0)
    density: float = 0.0
    pressure: float = 0.0
    pressure_face: str = "base"
    load_after_growth: bool = False

    def __post_init__(self):
        g = self.gravity
        if not isinstance(g, (list, tuple)) or len(g) != 3:
            raise LoadSettingError("loads.gravity", "a list of 3 numbers (m/s^2)", g)
        for i, c in enumerate(g):
            if not _real(c):
                raise LoadSettingError(f"loads.gravity[{i}]", "a finite number (m/s^2)", c)
        object.__setattr__(self, "gravity", tuple(float(c) for c in g))
        if not (_real(self.density) and self.density >= 0):
            raise LoadSettingError("loads.density", "a number >= 0 (kg/m^3)", self.density)
        if not _real(self.pressure):
            raise LoadSettingError("loads.pressure", "a finite number (Pa)", self.pressure)
        if self.pressure_face not in PRESSURE_FACES:
            raise LoadSettingError("loads.pressure_face", f"one of {', '.join(map(repr, PRESSURE_FACES))}",
                                   self.pressure_face)
        if not isinstance(self.load_after_growth, bool):
            raise LoadSettingError("loads.load_after_growth", "true or false", self.load_after_growth)
        if any(self.gravity) and self.density == 0:
            raise LoadSettingError("loads.density", "a positive number (kg/m^3) with gravity", self.density)
        object.__setattr__(self, "density", float(self.density))
        object.__setattr__(self, "pressure", float(self.pressure))

    @classmethod
    def from_table(cls, table) -> "Loads":
        return cls(**_table(table, "loads", LOAD_KEYS))

    @property
    def body_force(self) -> tuple:
        """``density * gravity`` (N/m^3)."""
        return tuple(self.density * g for g in self.gravity)

    @property
    def any(self) -> bool:
        return any(self.body_force) or self.pressure != 0.0

    def as_dict(self) -> dict:
        return {"gravity": list(self.gravity), "density": self.density, "pressure": self.pressure,
                "pressure_face": self.pressure_face, "load_after_growth": self.load_after_growth}


_EDGE = re.compile(r"^\s*(theta[12])\s*=\s*(.+?)\s*$")


def clamped_edges(supports: Supports, domain, periodic_theta1: bool = False) -> tuple[str, ...]:
    """The box faces (:data:`EDGE_NAMES`) of a formula case's ``clamped`` entries.

    ``domain``: ``((a1, b1), (a2, b2))``.  An entry ``"theta2 = 0"`` must name a bound of the
    domain (to 1e-9 of its length); a periodic theta1 has no theta1 edges.
    """
    from growshell.expressions import parse_constant

    faces = []
    for i, entry in enumerate(supports.clamped):
        key = f"supports.clamped[{i}]"
        if not isinstance(entry, str):
            raise LoadSettingError(key, "an edge \"theta1 = a\" or \"theta2 = b\" (vertex numbers: mesh cases)",
                                   entry)
        name = entry.strip()
        if name not in EDGE_NAMES:
            m = _EDGE.match(entry)
            if not m:
                raise LoadSettingError(key, f"\"theta1 = <bound>\", \"theta2 = <bound>\" or one of "
                                            f"{', '.join(EDGE_NAMES)}", entry)
            k = int(m.group(1)[-1]) - 1
            lo, hi = domain[k]
            try:
                value = parse_constant(m.group(2), f"simulation.{key}")[0]
            except GrowshellError as exc:
                raise LoadSettingError(key, "a number or a constant formula as the edge's value", entry) from exc
            tol = 1e-9 * (hi - lo)
            if abs(value - lo) <= tol:
                name = f"theta{k + 1}_start"
            elif abs(value - hi) <= tol:
                name = f"theta{k + 1}_end"
            else:
                raise LoadSettingError(key, f"an edge of the domain (theta{k + 1} = {lo:g} or {hi:g})", entry)
        if periodic_theta1 and name.startswith("theta1"):
            raise LoadSettingError(key, "a theta2 edge: the reference closes in theta1, which has no edges", entry)
        if name not in faces:
            faces.append(name)
    return tuple(faces)


def free_edges_of_face(clamped: tuple[str, ...], periodic_theta1: bool) -> list[str]:
    """The edges of the base or top face that are neither clamped nor closed up."""
    edges = [e for e in EDGE_NAMES if not (periodic_theta1 and e.startswith("theta1"))]
    return [e for e in edges if e not in clamped]


def check_formula_supports(supports: Supports, loads: Loads, domain, periodic_theta1: bool) -> tuple[str, ...]:
    """The clamped faces of a formula case, after the checks that need its domain:

    - every entry names an edge (:func:`clamped_edges`);
    - a loaded shell is held (else the three points that remove the rigid motions would
      carry the load);
    - the pressure face has no free edge (:func:`free_edges_of_face`).
    """
    faces = clamped_edges(supports, domain, periodic_theta1)
    if loads.any and not faces:
        raise GrowshellError("simulation.loads: a loaded shell needs clamped edges in [simulation.supports] "
                             "(clamped = [\"theta2 = 0\"], say): nothing else would carry the load")
    if loads.pressure:
        free = free_edges_of_face(faces, periodic_theta1)
        if free:
            raise GrowshellError(f"simulation.loads.pressure: the {loads.pressure_face} face has free edges "
                                 f"({', '.join(free)}): a follower pressure is a potential load (the work of the "
                                 f"enclosed volume) only where the face's boundary is clamped or closed")
    return faces


def mesh_clamped_vertices(supports: Supports, faces, n_vertices: int) -> tuple[np.ndarray, list[str]]:
    """The reference vertices a mesh case's ``clamped`` entries name, and each entry in words.

    ``"boundary"``: every boundary vertex; ``"loop K"``: the K-th boundary loop (libigl's
    ``boundary_loop_all``, longest first, K from 0); an integer: that vertex.
    """
    import igl

    from growshell.geometry.triangle_mesh import NUMBERING

    loops = sorted((np.asarray(loop, dtype=np.int64) for loop in igl.boundary_loop_all(np.ascontiguousarray(faces, dtype=np.int64))),
                   key=len, reverse=True)
    held, words = [], []
    for i, entry in enumerate(supports.clamped):
        key = f"supports.clamped[{i}]"
        if isinstance(entry, int):
            if entry >= n_vertices:
                raise LoadSettingError(key, f"a vertex number below {n_vertices} ({NUMBERING})", entry)
            held.append(np.array([entry]))
            words.append(f"vertex {entry}")
            continue
        m = re.fullmatch(r"\s*loop\s+(\d+)\s*", entry)
        if entry.strip() == "boundary":
            if not loops:
                raise LoadSettingError(key, "a boundary: the mesh is closed", entry)
            held += loops
            words.append(f"every boundary loop ({len(loops)})")
        elif m:
            k = int(m.group(1))
            if k >= len(loops):
                raise LoadSettingError(key, f"a loop number below {len(loops)} (the mesh's boundary loops)", entry)
            held.append(loops[k])
            words.append(f"boundary loop {k} ({len(loops[k])} vertices)")
        else:
            raise LoadSettingError(key, "\"boundary\", \"loop K\" or a vertex number (from 0; mesh cases)", entry)
    return (np.unique(np.concatenate(held)) if held else np.zeros(0, dtype=np.int64)), words


def free_boundary_vertices(held: np.ndarray, faces) -> np.ndarray:
    """The boundary vertices of a mesh that are not held (a pressure face's free edges)."""
    import igl

    boundary = np.unique(np.concatenate([np.asarray(b) for b in igl.boundary_loop_all(np.ascontiguousarray(faces, dtype=np.int64))] or
                                        [np.zeros(0, dtype=np.int64)]))
    return np.setdiff1d(boundary, held)
