"""Growth histories of mesh cases: a family of target meshes ``x_s``, ``0 <= s <= 1``.

Every member has the reference's faces; ``x_s`` is piecewise linear in s, vertex by vertex,
through the knots ``0 = s_0 < s_1 < ... < s_m = 1``: the reference mesh, the stages of
``[growth_path]`` (``meshes`` at ``s``, :class:`growshell.mesh_case.MeshGrowthPath`) and the
target.  ``path = "blend"`` has no stages: ``x_s = (1 - s) X + s x``.  The vertex normals
``n_s`` of a member are its angle-weighted normals (libigl, as for a mesh read from a file)
plus ``(1 - s)`` times the reference's departure from its own angle-weighted normals and ``s``
times the target's (zero for meshes read from files; the exact normals of a formula
reference), so that ``n_0`` and ``n_1`` are the normals of the design.

:func:`mesh_history_of` reads the history of a case and checks every member on a fine grid of
s (the samples of :func:`growshell.growth.history_checks.member_samples` and the knots):

- regular: every face of positive area (above the mesh's ``AREA_FLOOR``), its normal never
  turning over between two samples (the s where its area vector vanishes, found by bisection),
  and no face folded over (a vertex normal behind one of its faces: a face turned onto its
  neighbour without passing through zero area);
- thin: ``det(J0 + Z J1) / det J0 > 0`` at every face corner and both faces (the discrete ``1 - kappa Z > 0``
  of :func:`growshell.growth.mesh_checks.thin_shell_margin`);
- positive growth: the design of ``x_s`` (first order ``U0 + Z U1`` or exact ``sqrt(C(Z))``, as
  the case's ``thickness_order``) positive definite at Z = 0 and both faces of the shell on every face.

Every failure is one line naming the field (``growth_path.meshes`` or ``simulation.path =
"blend"``), the s and the face (numbered from 0 in file order).  :class:`MeshStepGrowth` is
the growth of each step at the model's points, from a callable the FE region provides (this
module imports neither :mod:`growshell.fem` nor :mod:`growshell.io`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable, NamedTuple

import numpy as np

from growshell.errors import DegenerateSurfaceError, GrowshellError, ShellTooThickError, with_source
from growshell.geometry.normals import vertex_normals
from growshell.geometry.placement import z_ends, z_interval, z_label
from growshell.geometry.triangle_mesh import AREA_FLOOR, TriangleMesh, bounding_box_diagonal, face_jacobians, numbered
from growshell.growth.history_checks import STRETCH_EVERY, member_samples
from growshell.growth.mesh_checks import CORNERS

__all__ = ["MeshHistory", "MeshStepGrowth", "mesh_history_of", "check_mesh_members"]

log = logging.getLogger(__name__)

#: The field a history's messages name, per path.
FIELDS = {"designed": "growth_path.meshes", "blend": "simulation.path = \"blend\""}


class _Shell(NamedTuple):
    """What :func:`growshell.geometry.triangle_mesh.face_jacobians` reads of a mesh."""

    vertices: np.ndarray
    normals: np.ndarray
    faces: np.ndarray


@dataclass(frozen=True, eq=False)
class MeshHistory:
    """A checked growth history of a mesh case (module docstring).

    Attributes
    ----------
    kind : "designed" or "blend"
    knots : (m + 1,) array
        ``0 = s_0 < ... < s_m = 1``.
    stages : (m + 1, nv, 3) array
        The members at the knots: the reference, the stages, the target.
    faces : (nf, 3) int array
    names : tuple of str
        The mesh of each knot, for the record.
    end_normals : (2, nv, 3) array
        The vertex normals of the reference and of the target (those of the design).
    exact : bool
        The growth of each step is ``sqrt(C(Z))`` (``thickness_order = "exact"``), else ``U0 + Z U1``.
    checks : dict
        JSON-ready margins of :func:`check_mesh_members`.
    """

    kind: str
    knots: np.ndarray
    stages: np.ndarray
    faces: np.ndarray
    names: tuple
    end_normals: np.ndarray
    exact: bool = True
    checks: dict = field(default_factory=dict)

    def positions(self, s: float) -> np.ndarray:
        """``x_s`` at the vertices, ``(nv, 3)``: linear in s between two knots (exact at a knot)."""
        s = min(max(float(s), 0.0), 1.0)
        k = min(int(np.searchsorted(self.knots, s, side="right")) - 1, len(self.knots) - 2)
        t = (s - self.knots[k]) / (self.knots[k + 1] - self.knots[k])
        if t == 0.0:
            return self.stages[k].copy()
        if t == 1.0:
            return self.stages[k + 1].copy()
        return (1.0 - t) * self.stages[k] + t * self.stages[k + 1]

    def normals(self, s: float, positions: np.ndarray | None = None) -> np.ndarray:
        """Unit vertex normals ``n_s`` of ``x_s`` (module docstring), ``(nv, 3)``."""
        s = float(s)
        if s <= 0.0:
            return self.end_normals[0].copy()
        if s >= 1.0:
            return self.end_normals[1].copy()
        x = self.positions(s) if positions is None else positions
        n = vertex_normals(x, self.faces) + (1.0 - s) * self._offsets[0] + s * self._offsets[1]
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    @cached_property
    def _offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """The end normals less the angle-weighted normals of the end meshes (zero for a file's mesh)."""
        ends = (self.stages[0], self.stages[-1])
        return tuple(n - vertex_normals(x, self.faces) for n, x in zip(self.end_normals, ends))

    def as_dict(self) -> dict:
        """The record of ``simulation.json`` (``growth_history``): the keys of a formula history
        that apply (``kind``, ``start_motion``, ``growth_per_step``, ``checks``) and the stages."""
        from growshell.growth.history import RigidMotion

        return {"kind": self.kind,
                "stages": [{"s": float(s), "mesh": name} for s, name in zip(self.knots, self.names)],
                "interpolation": "x_s piecewise linear in s, vertex by vertex, between the stages",
                "start_motion": RigidMotion(np.eye(3), np.zeros(3)).as_dict(),
                "growth_per_step": ("sqrt(C(Z)) (exact in Z)" if self.exact else "U0 + Z U1 (first order in Z)")
                + " from the Jacobians of the reference mesh and of x_s at each integration point",
                "checks": self.checks}


class MeshStepGrowth:
    """``G(s)`` ``(N, 3, 3)`` at a model's integration points: the design of the member ``x_s``.

    ``growth_of_member(vertices, normals) -> (N, 3, 3)`` is the design at the points for a
    target mesh with those vertices and vertex normals (the region's:
    :meth:`growshell.fem.discretisations.regions.PrismRegion.growth_of_member`).  The last ``G(s)`` is kept.
    """

    def __init__(self, history: MeshHistory, growth_of_member: Callable[[np.ndarray, np.ndarray], np.ndarray]):
        self.history, self._growth = history, growth_of_member
        self._last: tuple[float, np.ndarray] | None = None

    def __call__(self, s: float) -> np.ndarray:
        s = float(s)
        if self._last is None or self._last[0] != s:
            x = self.history.positions(s)
            self._last = (s, self._growth(x, self.history.normals(s, x)))
        return self._last[1].copy()


def mesh_history_of(case, path: str | None, reference: TriangleMesh, target: TriangleMesh) -> MeshHistory | None:
    """The checked growth history of the mesh case ``case`` for ``path`` (``"designed"``: its
    ``[growth_path]`` stages; ``"blend"``: none), or None for the other paths.  ``reference``
    and ``target``: the case's meshes.  Raises :class:`GrowshellError`, one line prefixed with
    the case file."""
    try:
        with np.errstate(all="ignore"):
            return _mesh_history_of(case, path, reference, target)
    except GrowshellError as error:
        message = with_source(str(error), case.source)
        if message == str(error):
            raise
        raise type(error)(message) from error


def _mesh_history_of(case, path, reference, target) -> MeshHistory | None:
    if path == "designed":
        if case.growth_path is None:
            raise GrowshellError("simulation.path: \"designed\" needs a [growth_path] table with meshes = "
                                 "[\"stage.obj\", ...] and s = [...]")
        stages = case.stage_meshes(target)
        knots = (0.0, *case.growth_path.s, 1.0)
        names = ("reference", *(case.shown(n) for n in case.growth_path.meshes), "target")
    elif path == "blend":
        stages, knots, names = [], (0.0, 1.0), ("reference", "target")
    else:
        return None
    vertices = np.stack([reference.vertices, *(m.vertices for m in stages), target.vertices])
    history = MeshHistory(kind=path, knots=np.asarray(knots, float), stages=vertices, faces=reference.faces,
                          names=names, end_normals=np.stack([reference.normals, target.normals]),
                          exact=getattr(case, "thickness_order", "exact") == "exact")
    checks = check_mesh_members(FIELDS[path], history, reference, float(case.thickness), case.z_bottom)
    object.__setattr__(history, "checks", checks)
    log.info("%s: mesh growth history (%s) through %d stage(s); every member regular on %d samples of s",
             case.name, path, len(stages), checks["s_samples"])
    return history


# ------------------------------------------------------------------ the checks
def _samples(knots: np.ndarray) -> np.ndarray:
    """The s of the checks: :func:`member_samples` and the inner knots (each stage itself)."""
    return np.unique(np.concatenate([member_samples(), knots[1:-1]]))


def _area_vectors(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c = (x[faces[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def _bisect_turn(history: MeshHistory, s_lo: float, s_hi: float, f: int, n_lo: np.ndarray) -> float:
    """The s in (s_lo, s_hi) where the normal of face ``f`` turns over (its area vector vanishes)."""
    face = history.faces[f:f + 1]
    for _ in range(40):
        mid = 0.5 * (s_lo + s_hi)
        if float(_area_vectors(history.positions(mid), face)[0] @ n_lo) > 0:
            s_lo = mid
        else:
            s_hi = mid
    return 0.5 * (s_lo + s_hi)


def _regular_members(name: str, history: MeshHistory, reference: TriangleMesh, samples) -> dict:
    F = history.faces
    smallest, turn = (np.inf, 0.0, 0), (np.inf, 0.0, 0)
    previous = None
    for s in samples:
        s = float(s)
        x = history.positions(s)
        a = _area_vectors(x, F)
        area = 0.5 * np.linalg.norm(a, axis=1)
        flat = ~(area > AREA_FLOOR * bounding_box_diagonal(x) ** 2)
        if flat.any():
            f = int(np.flatnonzero(flat)[0])
            raise DegenerateSurfaceError(f"{name}: " + numbered(
                f"the member x_s at s = {s:.6g} is singular at face {f} (zero area)"))
        n_face = a / (2.0 * area[:, None])
        if previous is not None:
            dots = np.einsum("ij,ij->i", previous[1], n_face)
            turned = ~(dots > 0)
            if turned.any():
                f = int(np.flatnonzero(turned)[0])
                s_star = _bisect_turn(history, previous[0], s, f, previous[1][f])
                raise DegenerateSurfaceError(f"{name}: " + numbered(
                    f"the member x_s at s = {s_star:.6g} is singular at face {f} (its normal turns over: zero area)"))
            f = int(np.argmin(dots))
            if dots[f] < turn[0]:
                turn = (float(dots[f]), s, f)
        normals = history.normals(s, x)
        folded = ~(np.einsum("ijk,ik->ij", normals[F], n_face) > 0)
        if folded.any():
            f, k = (int(i) for i in np.argwhere(folded)[0])
            raise DegenerateSurfaceError(f"{name}: " + numbered(
                f"the member x_s at s = {s:.6g} folds over at face {f} (the normal of its vertex {int(F[f, k])} "
                "lies behind it: the face is turned against its neighbours)"))
        ratio = area / reference.face_areas
        f = int(np.argmin(ratio))
        if ratio[f] < smallest[0]:
            smallest = (float(ratio[f]), s, f)
        previous = (s, n_face)
    return {"min_area_ratio": smallest[0], "min_area_ratio_at": f"s = {smallest[1]:.6g}, face {smallest[2]}",
            "min_normal_turn_cos": turn[0], "min_normal_turn_cos_at": f"s = {turn[1]:.6g}, face {turn[2]}"}


def _corner_ratios(x: np.ndarray, normals: np.ndarray, faces: np.ndarray, Zv: float) -> np.ndarray:
    """``det(J0 + Z J1) / det J0`` at the three corners of every face, ``(nf, 3)``: the ratio of
    :func:`growshell.growth.mesh_checks.thin_shell_margin` (``J`` of
    :func:`growshell.geometry.triangle_mesh.face_jacobians` at :data:`CORNERS`), as triple products."""
    p1, p2 = x[faces[:, 1]] - x[faces[:, 0]], x[faces[:, 2]] - x[faces[:, 0]]
    n1, n2 = normals[faces[:, 1]] - normals[faces[:, 0]], normals[faces[:, 2]] - normals[faces[:, 0]]
    top, bottom = np.cross(p1 + Zv * n1, p2 + Zv * n2), np.cross(p1, p2)
    corners = normals[faces]                                 # n(xi) at the corners: the vertex normals
    return np.einsum("ik,ijk->ij", top, corners) / np.einsum("ik,ijk->ij", bottom, corners)


def _thin_members(name: str, history: MeshHistory, samples, thickness: float, bottom: float = 0.0) -> dict:
    worst = (np.inf, 0.0, 0, 0, bottom)
    for s in samples:
        s = float(s)
        x = history.positions(s)
        normals = history.normals(s, x)
        for Zv in z_interval(thickness, bottom):
            ratios = _corner_ratios(x, normals, history.faces, Zv)
            for k in range(len(CORNERS)):
                ratio = np.where(np.isfinite(ratios[:, k]), ratios[:, k], -np.inf)
                f = int(np.argmin(ratio))
                if ratio[f] < worst[0]:
                    worst = (float(ratio[f]), s, f, int(history.faces[f, k]), Zv)
        if not worst[0] > 0:
            _, s_bad, f, v, Zw = worst
            raise ShellTooThickError("shell.thickness: " + numbered(
                f"2h = {thickness:.6g} is too thick for the member x_s at s = {s_bad:.6g} of {name} (1 - kappa Z = "
                f"{worst[0]:.3g} <= 0 at {z_label(Zw, thickness)}, face {f}, vertex {v})"))
    return {"thin_shell_min_ratio": worst[0], "thin_shell_min_ratio_at": f"s = {worst[1]:.6g}, face {worst[2]}"}


def _member_stretches(X: tuple, member: _Shell, Zvalues, exact: bool) -> list[np.ndarray]:
    """The principal stretches ``(nf, 3)`` of the design of ``member`` at the face centroids, at
    each Z: of ``sqrt(C(Z))`` (the roots of the eigenvalues of C) or of ``U0 + Z U1``.  ``X``: the
    reference's :func:`face_jacobians`."""
    from growshell.growth.exact_thickness import shell_metric
    from growshell.growth.metric_design import metric_of_jacobians, stretch_of_metric

    x0, x1 = face_jacobians(member)
    if exact:
        return [np.sqrt(np.clip(np.linalg.eigvalsh(shell_metric(*X, x0, x1, Zv)), 0.0, None)) for Zv in Zvalues]
    U0, U1 = stretch_of_metric(*metric_of_jacobians(*X, x0, x1))
    return [np.linalg.eigvalsh(U0 + Zv * U1) for Zv in Zvalues]


def _stretch_members(name: str, history: MeshHistory, reference: TriangleMesh, samples, thickness: float,
                     bottom: float = 0.0) -> dict:
    lowest, highest = (np.inf, 0.0, 0), -np.inf
    X = face_jacobians(reference)
    for s in samples:
        s = float(s)
        x = history.positions(s)
        member = _Shell(x, history.normals(s, x), history.faces)
        for w in _member_stretches(X, member, z_ends(thickness, bottom), history.exact):
            bad = ~np.all(np.isfinite(w), axis=1)
            if bad.any():
                raise GrowshellError(f"{name}: " + numbered(
                    f"the growth of the member x_s at s = {s:.6g} is not finite at face {int(np.flatnonzero(bad)[0])}"))
            low = w[:, 0]
            f = int(np.argmin(low))
            if low[f] < lowest[0]:
                lowest = (float(low[f]), s, f)
            highest = max(highest, float(w.max()))
        if not lowest[0] > 0:
            raise GrowshellError(f"{name}: " + numbered(
                f"the growth of the member x_s at s = {lowest[1]:.6g} has a principal stretch {lowest[0]:.3g} <= 0 "
                f"through the thickness at face {lowest[2]}"))
    return {"principal_growth_stretch_min": lowest[0],
            "principal_growth_stretch_min_at": f"s = {lowest[1]:.6g}, face {lowest[2]}",
            "principal_growth_stretch_max": highest}


def check_mesh_members(name: str, history: MeshHistory, reference: TriangleMesh, thickness: float,
                       bottom: float = 0.0) -> dict:
    """Check every sampled member of ``history`` (module docstring); the JSON-ready margins.

    ``name``: the field the messages name; ``thickness``: 2h; ``bottom``: the Z of the bottom face.  The end s = 1 is the target,
    checked by the design; the members checked are those of :func:`_samples`.
    """
    samples = _samples(history.knots)
    with np.errstate(all="ignore"):
        out = {"s_samples": int(samples.size), "knots": [float(s) for s in history.knots],
               "faces": int(len(history.faces))}
        out.update(_regular_members(name, history, reference, samples))
        out.update(_thin_members(name, history, samples, thickness, bottom))
        every = np.unique(np.concatenate([samples[::STRETCH_EVERY], history.knots[1:-1]]))
        out.update(_stretch_members(name, history, reference, every, thickness, bottom))
    return out
