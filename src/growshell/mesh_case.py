"""Mesh cases: a target (and a reference) given as triangle meshes instead of formulas.

A case file whose ``[target]`` has a ``mesh`` is a mesh case (no ``[domain]``; the keys are
a contract with users):

.. code-block:: toml

    name = "face"
    [reference]                    # one of three:
    mesh = "plate.obj"             #   a mesh with the target's vertices (order) and faces
    # flatten = "lscm"             #   a flat plate made from the target ("lscm", "arap",
    # scale = 1.0                  #   "harmonic"); area scale**2 x the target's
    # position = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]   # a formula s(theta1, theta2)
    [target]
    mesh = "face.obj"              # OBJ, PLY, STL, OFF or VTU; paths relative to the case file
    # theta = "theta.csv"          # formula reference: (theta1, theta2) per vertex (default:
    #                              # the OBJ's texture coordinates vt)
    [shell]
    thickness = 0.02
    placement = "middle"           # optional: "base" (0 <= Z <= 2h, the default) or "middle"
    [simulation]                   # as for formula cases; layers = 1 (prisms through the
    layers = 1                     # thickness) instead of elements
    [design]                       # optional: the real-input checks' limits (and thickness_order)
    max_fold_angle = 120           # degrees between neighbouring faces' normals (0, 180)
    stretch_range = [0.1, 10]      # plausible principal growth stretches of G0
    [growth_path]                  # optional: intermediate targets of a growth history
    meshes = ["stage-1.obj", "stage-2.obj"]   # the target's vertices and faces
    s = [0.4, 0.7]                 # strictly increasing in (0, 1); selects path = "designed"

:meth:`MeshCase.meshes` reads and checks both meshes
(:class:`growshell.geometry.triangle_mesh.TriangleMesh`), every failure one line naming the
file and the first offending face or vertex (also a seam: boundary vertices at one position in
both shells, :data:`SEAM_TOLERANCE`); :meth:`MeshCase.stage_meshes` reads the
stages of a ``[growth_path]`` (:mod:`growshell.growth.mesh_history` makes the history).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from growshell.errors import CaseFileError, GrowshellError
from growshell.geometry.placement import DEFAULT_PLACEMENT, z_bottom
from growshell.geometry.triangle_mesh import MeshError, TriangleMesh, numbered, same_connectivity
from growshell.settings import DEFAULT_THICKNESS_ORDER, SimulationSettings

__all__ = ["MeshCase", "MeshGrowthPath", "is_mesh_case", "coincident_vertices", "REFERENCE_KINDS", "DEFAULT_STRETCH_RANGE",
           "DEFAULT_MAX_FOLD_ANGLE", "SEAM_TOLERANCE", "MESH_DESIGN_KEYS"]

#: ``[design] stretch_range``: the plausible principal growth stretches of ``G0`` (both kinds of
#: case).  A growth that multiplies lengths by more than 10 or less than 0.1 is no growth a
#: shell can do: mostly the two shells are in different units (1000: mm against m).
DEFAULT_STRETCH_RANGE = (0.1, 10.0)
#: ``[design] max_fold_angle``: the largest angle (degrees) between the normals of two faces
#: across their edge.  A scan's noise and a CAD crease (90 degrees) stay below 120; beyond it the
#: faces turn back onto each other (less than 60 degrees between them), the vertex normal there
#: is more than 60 degrees off both faces and the prisms of the shell overlap: a fold in the data.
DEFAULT_MAX_FOLD_ANGLE = 120.0
#: vertices closer than this times the bounding-box diagonal are at one position (a seam)
SEAM_TOLERANCE = 1e-9
#: the keys of a mesh case's ``[design]``
MESH_DESIGN_KEYS = ("thickness_order", "z_samples", "max_fold_angle", "stretch_range")

#: The ways of giving the reference of a mesh case.
REFERENCE_KINDS = ("mesh", "flatten", "position")
_REFERENCE_KEYS = ("mesh", "flatten", "scale", "position")
_TARGET_KEYS = ("mesh", "theta")
_GROWTH_PATH_KEYS = ("meshes", "s")
_TABLES = ("reference", "target", "shell", "design", "simulation", "growth_path", "fabrication")


def is_mesh_case(doc: dict) -> bool:
    """Whether a parsed case document describes a mesh case (``[target] mesh``)."""
    return isinstance(doc.get("target"), dict) and "mesh" in doc["target"]


@dataclass(frozen=True)
class MeshGrowthPath:
    """``[growth_path]`` of a mesh case: the stages ``x_{s_k}`` of a growth history.

    ``meshes`` (file names as written, relative to the case file) are the members at ``s``
    (strictly increasing in (0, 1)); the history is piecewise linear in s through the
    reference (s = 0), the stages and the target (s = 1).
    """

    meshes: tuple[str, ...]
    s: tuple[float, ...]


@dataclass(frozen=True)
class MeshCase:
    """One mesh case file.

    Attributes
    ----------
    name, source : str
    reference_kind : str
        ``"mesh"``, ``"flatten"`` or ``"position"`` (:data:`REFERENCE_KINDS`).
    reference_mesh : str or None
        The reference mesh file (as written, relative to ``base``).
    flatten : str or None
        ``"lscm"``, ``"arap"`` or ``"harmonic"``.
    scale : float
        Flattening: the plate's area is ``scale**2`` times the target's.
    reference : tuple of 3 sympy.Expr or None
        A formula reference ``s(theta1, theta2)``.
    target_mesh : str
    theta : str or None
        A CSV of (theta1, theta2) per target vertex for a formula reference (None: the OBJ's vt).
    thickness : float
    placement : str
        ``[shell] placement``: ``"base"`` (``0 <= Z <= 2h``, the default) or ``"middle"``
        (``-h <= Z <= h``, as shell FE models of scanned and CAD meshes place it).
    simulation : SimulationSettings or None
    thickness_order : str
        ``[design] thickness_order``: ``"exact"`` (default) or ``"first"`` (the FE's exact growth
        ``sqrt(C(Z))`` at each integration point; checked at the ``z_samples``).
    z_samples : int
    growth_path : MeshGrowthPath or None
        ``[growth_path]``: the stages of a growth history (with no ``path`` key in
        ``[simulation]`` it selects ``path = "designed"``).
    max_fold_angle : float
        ``[design] max_fold_angle`` (degrees, :data:`DEFAULT_MAX_FOLD_ANGLE`): the check ``folds``.
    stretch_range : tuple of 2 float
        ``[design] stretch_range`` (:data:`DEFAULT_STRETCH_RANGE`): the check ``stretch_range``.
    base : str
        The directory paths are relative to (the case file's).
    text : str
        The TOML source.
    """

    #: The kind of case (a formula case's is ``"formula"``).
    kind = "mesh"

    name: str
    source: str
    reference_kind: str
    target_mesh: str
    thickness: float
    reference_mesh: str | None = None
    flatten: str | None = None
    scale: float = 1.0
    reference: tuple | None = None
    theta: str | None = None
    simulation: SimulationSettings | None = None
    thickness_order: str = DEFAULT_THICKNESS_ORDER
    z_samples: int = 3
    growth_path: MeshGrowthPath | None = None
    max_fold_angle: float = DEFAULT_MAX_FOLD_ANGLE
    stretch_range: tuple[float, float] = DEFAULT_STRETCH_RANGE
    base: str = "."
    text: str = field(default="", compare=False, repr=False)
    placement: str = DEFAULT_PLACEMENT

    @property
    def z_bottom(self) -> float:
        """The Z of the shell's bottom face: 0 (``placement = "base"``) or ``-h`` (``"middle"``)."""
        return z_bottom(self.thickness, self.placement)

    def path(self, name: str) -> Path:
        return Path(self.base) / name

    def input_files(self) -> list[Path]:
        """The files the case reads (never to be replaced by an output directory)."""
        names = [self.target_mesh, self.reference_mesh, self.theta,
                 *(self.growth_path.meshes if self.growth_path is not None else ())]
        return [self.path(n) for n in names if n is not None]

    def shown(self, name: str) -> str:
        """A file of the case as messages name it."""
        return os.fspath(self.path(name)) if self.base not in ("", ".") else name

    def meshes(self) -> tuple[TriangleMesh, TriangleMesh]:
        """The checked ``(reference, target)`` meshes, with the same vertices and faces (and no
        seam, :func:`_check_duplicate_vertices`)."""
        from growshell.geometry.mesh_files import read_mesh_file

        data = read_mesh_file(self.path(self.target_mesh), self.shown(self.target_mesh))
        target = TriangleMesh(data.vertices, data.faces, source=data.path, uv=data.uv)
        if self.reference_kind == "mesh":
            rdata = read_mesh_file(self.path(self.reference_mesh), self.shown(self.reference_mesh))
            reference = TriangleMesh(rdata.vertices, rdata.faces, source=rdata.path)
        elif self.reference_kind == "flatten":
            from growshell.geometry.flatten import flatten

            reference = flatten(target, self.flatten, self.scale)
        else:
            reference = self._formula_reference(target, data)
        same_connectivity(reference, target)
        _check_orientation(reference, target)
        _check_duplicate_vertices(self, reference, target)
        return reference, target

    def stage_meshes(self, target: TriangleMesh) -> list[TriangleMesh]:
        """The checked stage meshes of ``[growth_path]`` (empty without one): each read like the
        target and with its vertex count and faces (in the same order), else one line naming
        ``growth_path.meshes[k]``."""
        from growshell.geometry.mesh_files import read_mesh_file

        if self.growth_path is None:
            return []
        stages = []
        for k, name in enumerate(self.growth_path.meshes):
            field_name, shown = f"growth_path.meshes[{k}]", self.shown(name)
            data = read_mesh_file(self.path(name), shown)
            if len(data.vertices) != target.n_vertices:
                raise MeshError(f"{self.source}: {field_name}: {shown} has {len(data.vertices)} vertices, the target "
                                f"{target.n_vertices}")
            if len(data.faces) != target.n_faces:
                raise MeshError(f"{self.source}: {field_name}: {shown} has {len(data.faces)} faces, the target "
                                f"{target.n_faces}")
            same = np.zeros(target.n_faces, bool)
            for shift in range(3):
                same |= np.all(np.roll(data.faces, shift, axis=1) == target.faces, axis=1)
            if not np.all(same):
                f = int(np.flatnonzero(~same)[0])
                raise MeshError(f"{self.source}: {field_name}: " + numbered(
                    f"{shown} has face {f} = {data.faces[f].tolist()}, the target {target.faces[f].tolist()} (a stage "
                    "has the target's faces in the same order)"))
            stages.append(TriangleMesh(data.vertices, data.faces, source=data.path))
        return stages

    def _theta(self, target: TriangleMesh, data) -> np.ndarray:
        if self.theta is not None:
            shown = self.shown(self.theta)
            try:
                values = np.loadtxt(self.path(self.theta), delimiter=",", ndmin=2,
                                    skiprows=_header_rows(self.path(self.theta)))
            except (OSError, ValueError) as exc:
                raise MeshError(f"{shown}: cannot read (theta1, theta2) per vertex: {str(exc).splitlines()[0]}") from None
            if values.shape != (target.n_vertices, 2):
                raise MeshError(f"{shown}: expected {target.n_vertices} rows of theta1,theta2 (one per vertex of "
                                f"{target.source}), found shape {values.shape}")
            return values
        if data.uv is None or np.any(~np.isfinite(data.uv)):
            raise MeshError(f"{target.source}: a formula reference needs (theta1, theta2) per vertex: the OBJ "
                            "texture coordinates (vt) or [target] theta = \"file.csv\"")
        return data.uv

    def _formula_reference(self, target: TriangleMesh, data) -> TriangleMesh:
        from growshell.geometry.surface import ParametricSurface

        theta = self._theta(target, data)
        bad = np.flatnonzero(~np.all(np.isfinite(theta), axis=1))
        if bad.size:
            raise MeshError(f"{target.source}: "
                            + numbered(f"vertex {bad[0]}: non-finite theta {theta[bad[0]].tolist()}"))
        sample = ParametricSurface(self.reference).evaluate(theta[:, 0], theta[:, 1])
        P, n = np.asarray(sample.r, float), np.asarray(sample.n, float)
        bad = np.flatnonzero(~(np.all(np.isfinite(P), axis=1) & np.all(np.isfinite(n), axis=1)))
        if bad.size:
            raise GrowshellError(f"{self.source}: reference.position: " + numbered(
                f"singular or undefined at vertex {bad[0]} (theta = {theta[bad[0]].tolist()})"))
        if data.uv_corners is not None and self.theta is None:
            _check_seams(self, P, data, target.source)
        return TriangleMesh(P, target.faces, normals=n, source=f"{self.source}: reference.position", uv=theta)


def _header_rows(path: Path) -> int:
    with open(path, encoding="utf-8", errors="replace") as stream:
        first = stream.readline()
    try:
        [float(v) for v in first.split(",")]
        return 0
    except ValueError:
        return 1


def _check_seams(case: MeshCase, P: np.ndarray, data, source: str) -> None:
    """Corners of one vertex with different texture coordinates (a seam) must map to the same point."""
    from growshell.geometry.surface import position_function

    corners = data.uv_corners.reshape(-1, 2)
    at = position_function(case.reference)(corners[:, 0], corners[:, 1]).reshape(-1, 3)
    gap = np.linalg.norm(at - P[data.faces.ravel()], axis=1)
    scale = np.linalg.norm(np.ptp(P, axis=0)) or 1.0
    worst = int(np.argmax(gap))
    if gap[worst] > 1e-6 * scale:
        raise MeshError(f"{source}: " + numbered(
            f"vertex {int(data.faces.ravel()[worst])}: its texture coordinates at face {worst // 3} give a "
            f"reference point {gap[worst]:.3g} away from the vertex's other corners (a seam the reference "
            "formula does not close)"))


def coincident_vertices(mesh: TriangleMesh) -> np.ndarray:
    """``(k, 2)`` pairs ``i < j`` of boundary vertices closer than :data:`SEAM_TOLERANCE` times the
    bounding-box diagonal (a k-d tree: fast for large meshes), sorted."""
    from scipy.spatial import cKDTree

    boundary = mesh.boundary_vertices
    if boundary.size < 2:
        return np.zeros((0, 2), np.int64)
    pairs = cKDTree(mesh.vertices[boundary]).query_pairs(SEAM_TOLERANCE * mesh.diagonal, output_type="ndarray")
    pairs = np.sort(boundary[pairs], axis=1) if len(pairs) else np.zeros((0, 2), np.int64)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _check_duplicate_vertices(case: MeshCase, reference: TriangleMesh, target: TriangleMesh) -> None:
    """Refuse a seam: boundary vertices at one position in the target and the reference (a cut
    the growth neither opens nor closes, so the shell would tear along it).  Vertices apart in the
    reference that meet in the target (a plate rolled into a tube, the sweet melon's mesh) are no
    seam.  A reference flattened from the target opens its seams: the target's alone count."""
    pairs = coincident_vertices(target)
    field_name = "target.mesh"
    if case.reference_kind != "flatten" and len(pairs):
        n = target.n_vertices
        keys = np.intersect1d(pairs[:, 0] * n + pairs[:, 1], (lambda p: p[:, 0] * n + p[:, 1])(
            coincident_vertices(reference)))
        pairs = np.column_stack([keys // n, keys % n])
        field_name = f"reference.{case.reference_kind}"
    if not len(pairs):
        return
    count = len(pairs)
    more = ", ..." if count > 1 else ""
    share = f"{count} pairs of vertices share a position" if count > 1 else "2 vertices share a position"
    raise MeshError(f"{field_name}: " + numbered(
        f"{share} (vertices {pairs[0, 0]} and {pairs[0, 1]}{more}): a seam the shell would tear along; merge "
        "them (the meshes' vertices are not welded, meshes with a seam are refused)"))


def _turned_over(mesh: TriangleMesh, face: int) -> bool:
    """Whether ``face`` is folded onto a neighbour (its far vertex on the same side of their shared
    edge as the neighbour's: a fold, which the check ``folds`` judges) rather than flipped (lying
    in the surface with its winding reversed)."""
    F, V = mesh.faces, mesh.vertices
    for a, b in ((F[face, 0], F[face, 1]), (F[face, 1], F[face, 2]), (F[face, 2], F[face, 0])):
        shared = np.flatnonzero(np.sum(np.isin(F, (a, b)), axis=1) == 2)
        for g in shared[shared != face]:
            v = next(int(w) for w in F[face] if w not in (a, b))
            w = next(int(u) for u in F[g] if u not in (a, b))
            e = (V[b] - V[a]) / np.linalg.norm(V[b] - V[a])
            pv, pw = V[v] - V[a], V[w] - V[a]
            pv, pw = pv - e * (e @ pv), pw - e * (e @ pw)
            if pv @ pw > 0:
                return True
    return False


def _check_orientation(reference: TriangleMesh, target: TriangleMesh) -> None:
    """Face normals that turn against their neighbours' in the target (a flipped face), or a
    reference whose vertex normals oppose its faces' winding.  A face folded onto its neighbour
    is left to the design's check ``folds`` (which names the angle and its limit)."""
    ref_dot = np.einsum("ij,ij->i", reference.face_normals, reference.normals[reference.faces].mean(axis=1))
    bad = [f for f in np.flatnonzero(ref_dot <= 0) if not _turned_over(reference, int(f))]
    if bad:
        raise MeshError(f"{reference.source}: " + numbered(f"face {bad[0]}: its winding disagrees with the normal of "
                                                            "the reference surface (the orientations disagree)"))
    for mesh in (reference, target):
        dot = np.einsum("ij,ij->i", mesh.face_normals, mesh.normals[mesh.faces].mean(axis=1))
        bad = [f for f in np.flatnonzero(dot <= 0) if not _turned_over(mesh, int(f))]
        if bad:
            raise MeshError(f"{mesh.source}: "
                            + numbered(f"face {bad[0]} is flipped (its normal opposes the normals of its vertices)"))


class _MeshReader:
    """Validates the document of a mesh case (the formula reader's helpers do the values)."""

    def __init__(self, reader, base: str):
        self.reader = reader
        self.base = base

    def file(self, value, field_name: str) -> str:
        from growshell.geometry.mesh_files import MESH_SUFFIXES

        if not isinstance(value, str) or not value.strip():
            self.reader.fail(f"{field_name}: expected a file name, found {value!r}")
        if field_name.endswith("mesh") and Path(value).suffix.lower() not in MESH_SUFFIXES:
            self.reader.fail(f"{field_name}: unknown mesh format {Path(value).suffix or '(no suffix)'!r} "
                             f"(supported: {', '.join(MESH_SUFFIXES)})")
        return value

    def keys(self, doc: dict, name: str, allowed) -> dict:
        table = doc.get(name)
        if not isinstance(table, dict):
            self.reader.fail(f"missing table [{name}]" if table is None else f"{name}: expected a table")
        for key in table:
            if key not in allowed:
                self.reader.fail(f"unknown key {key!r} in [{name}] of a mesh case (allowed: {', '.join(allowed)})")
        return table

    def reference(self, table: dict) -> dict:
        given = [k for k in REFERENCE_KINDS if k in table]
        if len(given) != 1:
            self.reader.fail("reference: a mesh case needs exactly one of mesh = \"file\", flatten = "
                             f"\"lscm\"|\"arap\"|\"harmonic\" or position = [x, y, z] (found {given or 'none'})")
        kind = given[0]
        out = {"reference_kind": kind}
        if "scale" in table and kind != "flatten":
            self.reader.fail("reference.scale: only with reference.flatten")
        if kind == "mesh":
            out["reference_mesh"] = self.file(table["mesh"], "reference.mesh")
        elif kind == "flatten":
            from growshell.geometry.flatten import FLATTENINGS

            if table["flatten"] not in FLATTENINGS:
                self.reader.fail(f"reference.flatten: expected one of {', '.join(map(repr, FLATTENINGS))}, "
                                 f"found {table['flatten']!r}")
            out["flatten"] = table["flatten"]
            if "scale" in table:
                out["scale"] = self.reader.positive(table["scale"], "reference.scale")
        else:
            out["reference"] = self.reader.position(table["position"], "reference.position")
        return out

    def case(self, doc: dict) -> MeshCase:
        for key in doc:
            if key != "name" and key not in _TABLES:
                self.reader.fail(f"unknown top-level {'table [' + key + ']' if isinstance(doc[key], dict) else repr(key)} "
                                 f"in a mesh case (allowed: name, {', '.join(f'[{t}]' for t in _TABLES)})")
        name = self.reader.name(doc)
        ref = self.reference(self.keys(doc, "reference", _REFERENCE_KEYS))
        target = self.keys(doc, "target", _TARGET_KEYS)
        theta = None
        if "theta" in target:
            if ref["reference_kind"] != "position":
                self.reader.fail("target.theta: only with a formula reference (reference.position)")
            theta = self.file(target["theta"], "target.theta")
        shell = self.keys(doc, "shell", ("thickness", "placement"))
        if "thickness" not in shell:
            self.reader.fail("missing key 'thickness' in [shell]")
        thickness, placement = self.reader.positive(shell["thickness"], "shell.thickness"), self.reader.placement(shell)
        sim = doc.get("simulation")
        if sim is not None:
            if not isinstance(sim, dict):
                self.reader.fail("simulation: expected a table [simulation]")
            for key in ("elements",):
                if key in sim:
                    self.reader.fail(f"simulation.{key}: not for a mesh case (the FE mesh is the prisms of the "
                                     "reference mesh; set layers = N through the thickness)")
            sim = self.reader.simulation(sim)
        growth_path, sim = self.growth_path(doc.get("growth_path"), sim)
        design = doc.get("design")
        if design is not None and not isinstance(design, dict):
            self.reader.fail("design: expected a table [design]")
        if design is not None:
            for key in design:
                if key not in MESH_DESIGN_KEYS:
                    self.reader.fail(f"unknown key {key!r} in [design] (allowed: {', '.join(MESH_DESIGN_KEYS)})")
        order, z_samples = self.reader.design_options(design)
        self.reader.later_table(doc, "fabrication")
        return MeshCase(name=name, source=self.reader.source, target_mesh=self.file(target["mesh"], "target.mesh"),
                        thickness=thickness, theta=theta, simulation=sim, base=self.base, thickness_order=order,
                        z_samples=z_samples, growth_path=growth_path, max_fold_angle=self.fold_angle(design),
                        stretch_range=self.reader.stretch_range(design), placement=placement, **ref)

    def fold_angle(self, design: dict | None) -> float:
        """``[design] max_fold_angle``: degrees in (0, 180)."""
        value = (design or {}).get("max_fold_angle", DEFAULT_MAX_FOLD_ANGLE)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value < 180.0:
            shown = "true" if value is True else "false" if value is False else repr(value)
            self.reader.fail(f"design.max_fold_angle: expected a number of degrees in (0, 180), found {shown}")
        return float(value)

    def growth_path(self, table, sim: SimulationSettings | None):
        """``[growth_path]`` (stage meshes and their s) and the settings with the path it selects,
        as for a formula case: a table and no ``path`` key select ``"designed"``."""
        path = None if sim is None or "path" not in sim.given else sim.path
        if table is None:
            if path == "designed":
                self.reader.fail("simulation.path: \"designed\" needs a [growth_path] table with meshes = "
                                 "[\"stage.obj\", ...] and s = [...]")
            return None, sim
        if not isinstance(table, dict):
            self.reader.fail("growth_path: expected a table [growth_path]")
        for key in table:
            if key not in _GROWTH_PATH_KEYS:
                self.reader.fail(f"unknown key {key!r} in [growth_path] of a mesh case (allowed: "
                                 f"{', '.join(_GROWTH_PATH_KEYS)})")
        for key in _GROWTH_PATH_KEYS:
            if key not in table:
                self.reader.fail(f"missing key {key!r} in [growth_path] (a mesh case's growth path is meshes = "
                                 "[\"stage.obj\", ...] at s = [...])")
        meshes, values = table["meshes"], table["s"]
        if not isinstance(meshes, list) or not meshes:
            self.reader.fail(f"growth_path.meshes: expected a non-empty list of mesh files, found {meshes!r} "
                             "(simulation.path = \"blend\" is the straight blend without stages)")
        names = []
        for k, name in enumerate(meshes):
            field_name = f"growth_path.meshes[{k}]"
            self.file(name, field_name)
            if Path(name).suffix.lower() not in _mesh_suffixes():
                self.reader.fail(f"{field_name}: unknown mesh format {Path(name).suffix or '(no suffix)'!r} "
                                 f"(supported: {', '.join(_mesh_suffixes())})")
            names.append(name)
        if not isinstance(values, list) or len(values) != len(names):
            found = f"{len(values)}" if isinstance(values, list) else repr(values)
            self.reader.fail(f"growth_path.s: expected {len(names)} numbers in a list (one per mesh), found {found}")
        s = []
        for k, v in enumerate(values):
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and 0.0 < v < 1.0
            if not ok:
                self.reader.fail(f"growth_path.s[{k}]: expected a number in (0, 1), found {v!r}")
            if s and not v > s[-1]:
                self.reader.fail(f"growth_path.s[{k}]: {v!r} is not above growth_path.s[{k - 1}] = {s[-1]!r} "
                                 "(expected strictly increasing values)")
            s.append(float(v))
        if path is None:
            sim = replace(sim or SimulationSettings(), path="designed")
        return MeshGrowthPath(tuple(names), tuple(s)), sim


def _mesh_suffixes() -> tuple[str, ...]:
    from growshell.geometry.mesh_files import MESH_SUFFIXES

    return MESH_SUFFIXES


def parse_mesh_case(doc: dict, reader, base: str) -> MeshCase:
    """The :class:`MeshCase` of a parsed TOML document (``reader``: the case reader of the file)."""
    try:
        return _MeshReader(reader, base).case(doc)
    except CaseFileError:
        raise
    except MeshError as exc:  # pragma: no cover - meshes are read later
        raise CaseFileError(str(exc)) from None

