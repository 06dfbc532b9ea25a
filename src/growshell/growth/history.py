"""Growth histories: a one-parameter family of target base surfaces ``x_s``, ``0 <= s <= 1``.

The paper designs only the end of the growth, the growth tensor of the target.  A history
``x_s(theta1, theta2)`` designs the whole process: at every load step s the shell is grown
by the design of ``x_s`` (``Eq:GT1`` kept symbolic in s where every member is an orthogonal
net of curvature lines, else the stretch of :mod:`growshell.growth.metric_design`), so each
step is a known stress-free state ``x_s + Z n_s``.

:func:`history_of` reads it from a case (``[growth_path] position``, or the straight blend
``(1 - s) s(theta) + s x(theta)`` for ``path = "blend"``) and checks it:

- ``x_0`` is the reference up to a rigid motion (found by a least-squares fit and
  reported), after taking the limit s -> 0 where the formulas have a removable singularity
  there (``sin(s t)/s``);
- ``x_1`` is the target (symbolically where SymPy can tell, else on a fine grid);
- every member on a fine grid of s is regular, does not flip its normal between two samples
  (a member with a vanishing tangent lies between them: found by bisection), and admits the
  shell (``1 - kappa Z > 0`` for Z in [0, 2h]) with positive growth stretches.

Every failure is one line naming ``growth_path.position`` (or ``simulation.path``), the
s and the theta where it happens.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy

from growshell.errors import DegenerateSurfaceError, GrowshellError, with_source
from growshell.expressions import S, THETA1, THETA2, numeric_function
from growshell.geometry import ParametricSurface, SurfaceSample
from growshell.geometry.rigid_motion import kabsch
from growshell.geometry.simplification import simplify_within
from growshell.geometry.validation import numeric_failures_as
from growshell.growth.metric_design import stretch_growth

__all__ = ["GrowthHistory", "RigidMotion", "SurfaceFamily", "history_of", "blend_position"]

log = logging.getLogger(__name__)

#: Largest misfit (of the reference's bounding-box diagonal) of x_0 to the moved reference
#: and of x_1 to the target on the check grid.
ENDPOINT_TOLERANCE = 1e-9


def blend_position(reference, target) -> tuple[sympy.Expr, ...]:
    """The straight blend ``(1 - s) s(theta) + s x(theta)`` of the two base surfaces."""
    return tuple((1 - S) * r + S * x for r, x in zip(reference, target))


@dataclass(frozen=True)
class RigidMotion:
    """``x = R y + c`` (R a rotation)."""

    rotation: np.ndarray
    translation: np.ndarray

    @property
    def angle_degrees(self) -> float:
        return math.degrees(math.acos(max(-1.0, min(1.0, (float(np.trace(self.rotation)) - 1) / 2))))

    @property
    def is_identity(self) -> bool:
        return bool(np.allclose(self.rotation, np.eye(3), atol=1e-12, rtol=0)
                    and np.allclose(self.translation, 0.0, atol=1e-12, rtol=0))

    def describe(self) -> str:
        if self.is_identity:
            return "the identity"
        c = ", ".join(f"{v:.6g}" for v in self.translation)
        return f"a rotation by {self.angle_degrees:.6g} degrees and a translation by ({c})"

    def as_dict(self) -> dict:
        return {"rotation": self.rotation.tolist(), "translation": self.translation.tolist(),
                "angle_degrees": self.angle_degrees, "description": self.describe()}


class SurfaceFamily:
    """``x_s(theta1, theta2)`` and its theta-derivatives, lambdified once in (theta1, theta2, s).

    ``start`` (the limit s -> 0) is used at s = 0 exactly, and ``end`` (the limit s -> 1, the
    target) at s = 1 exactly, where the formulas may be 0/0 (``sin(s t)/s``; a circular arc
    ``sin(k t)/k`` whose curvature ``k = (1 - s)/4`` vanishes at the end).
    """

    def __init__(self, position, start, end=None):
        self.position = sympy.Matrix(position)
        self.start = tuple(start)
        self.end = None if end is None else tuple(end)
        r = self.position
        d1, d2 = r.diff(THETA1), r.diff(THETA2)
        parts = [r, d1, d2, d1.diff(THETA1), d1.diff(THETA2), d2.diff(THETA2)]
        self._numeric = numeric_function((THETA1, THETA2, S), [c for p in parts for c in p])
        self._start = ParametricSurface(self.start)
        self._end = None if end is None else ParametricSurface(self.end)

    def sample(self, s: float, theta1, theta2) -> SurfaceSample:
        """The member ``x_s`` at parameter arrays of one shape."""
        if s == 0.0:
            return self._start.evaluate(theta1, theta2)
        if s == 1.0 and self._end is not None:
            return self._end.evaluate(theta1, theta2)
        t1, t2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        with np.errstate(all="ignore"):
            values = [np.broadcast_to(np.asarray(v, dtype=complex if np.iscomplexobj(v) else float), t1.shape)
                      for v in self._numeric(t1, t2, float(s))]
        arrays = []
        for k in range(6):
            a = np.stack(values[3 * k:3 * k + 3], axis=-1)
            if np.iscomplexobj(a):
                a = np.where(np.abs(a.imag) > 0, np.nan, a.real)
            arrays.append(a.astype(float))
        return SurfaceSample(t1, t2, *arrays)

    def positions(self, s: float):
        """``f(theta1, theta2) -> (..., 3)``: the base surface of the member ``x_s``."""
        return lambda t1, t2: self.sample(s, t1, t2).r


def _limit_at(expr: sympy.Expr, end: int, field: str) -> sympy.Expr:
    """``lim expr`` as s -> ``end`` (0 from above or 1 from below; the value there where that is finite)."""
    value = expr.subs(S, end)
    if value.has(sympy.nan, sympy.zoo, sympy.oo, -sympy.oo):
        value = simplify_within(expr, lambda e: sympy.limit(e, S, end, "+" if end == 0 else "-"))
        if value is expr or value.has(S) or value.has(sympy.nan, sympy.zoo, sympy.oo, -sympy.oo,
                                                      sympy.AccumBounds, sympy.Limit):
            must = "start at the reference" if end == 0 else "end at the target"
            raise GrowshellError(f"{field}: no finite limit as s -> {end} (the history must {must})")
    return value


def _same_symbolically(a: sympy.Expr, b: sympy.Expr) -> bool:
    diff = simplify_within(a - b, lambda e: sympy.simplify(e), calls=12_000_000)
    return diff == 0


@dataclass(frozen=True)
class GrowthHistory:
    """A checked growth history (see the module docstring).

    Attributes
    ----------
    kind : "designed" or "blend"
    position : tuple of 3 sympy.Expr
        ``x_s`` in THETA1, THETA2, S as given.
    start : tuple of 3 sympy.Expr
        ``x_0`` (the limit s -> 0) in THETA1, THETA2.
    end : tuple of 3 sympy.Expr
        ``x_1`` (the limit s -> 1: the target) in THETA1, THETA2.
    motion : RigidMotion
        ``x_0 = R s(theta) + c``.
    special : bool
        Every sampled member (and the reference) is an orthogonal net of curvature lines:
        the growth of each step is ``Eq:GT1``, symbolic in s.
    checks : dict
        JSON-ready: the end points, the worst member (s, theta) of each margin.
    """

    kind: str
    position: tuple
    start: tuple
    motion: RigidMotion
    special: bool
    checks: dict = field(default_factory=dict)
    end: tuple | None = None

    @cached_property
    def family(self) -> SurfaceFamily:
        return SurfaceFamily(self.position, self.start, self.end)

    @cached_property
    def aligned_position(self) -> tuple:
        """``R^T (x_s - c)``: the family moved so that ``x_0`` is the reference itself."""
        if self.motion.is_identity:
            return tuple(self.position)
        R, c = self.motion.rotation, self.motion.translation
        x = sympy.Matrix(self.position) - sympy.Matrix([sympy.Float(v) for v in c])
        return tuple(sympy.Matrix(R.T.tolist()).applyfunc(sympy.Float) * x)

    def as_dict(self) -> dict:
        return {"kind": self.kind, "position": [str(c) for c in self.position],
                "start": [str(c) for c in self.start], "start_motion": self.motion.as_dict(),
                "growth_per_step": "Eq:GT1, symbolic in s" if self.special else
                "U0 + Z U1 from the fundamental forms of x_s (the G^T G of Eq:GT2)",
                "checks": self.checks}


def _theta_grid(domain, n: int = 41):
    (a1, b1), (a2, b2) = domain
    return np.meshgrid(np.linspace(a1, b1, n), np.linspace(a2, b2, n), indexing="ij")


def _where(T1, T2, index) -> str:
    return f"theta = ({T1[index]:.6g}, {T2[index]:.6g})"


def _check_start(field, start, reference, domain) -> tuple[RigidMotion, dict]:
    T1, T2 = _theta_grid(domain)
    y = ParametricSurface(tuple(reference)).evaluate(T1, T2).r.reshape(-1, 3)
    with numeric_failures_as(field):
        x = ParametricSurface(tuple(start)).evaluate(T1, T2).r.reshape(-1, 3)
    if not np.all(np.isfinite(x)):
        raise DegenerateSurfaceError(f"{field}: x_s at s = 0 is not finite on the domain")
    motion = RigidMotion(*kabsch(y, x))
    scale = float(np.linalg.norm(y.max(axis=0) - y.min(axis=0))) or 1.0
    miss = np.linalg.norm(x - (y @ motion.rotation.T + motion.translation), axis=-1) / scale
    if miss.max() > ENDPOINT_TOLERANCE:
        k = int(np.argmax(miss))
        raise GrowshellError(f"{field}: at s = 0 the history is not the reference up to a rigid motion "
                             f"(off by {miss[k]:.3g} of its size at {_where(T1.ravel(), T2.ravel(), k)})")
    return motion, {"max_misfit": float(miss.max()), "motion": motion.describe()}


def _check_end(field, end, target, domain) -> dict:
    if all(_same_symbolically(e, t) for e, t in zip(end, target)):
        return {"equal": "symbolically"}
    T1, T2 = np.meshgrid(*(np.linspace(a, b, 101) for a, b in domain), indexing="ij")
    tx = ParametricSurface(tuple(target)).evaluate(T1, T2).r
    with numeric_failures_as(field):
        ex = ParametricSurface(tuple(end)).evaluate(T1, T2).r
    scale = float(np.linalg.norm(np.nanmax(tx, axis=(0, 1)) - np.nanmin(tx, axis=(0, 1)))) or 1.0
    for k in range(3):
        miss = np.abs(ex[..., k] - tx[..., k]) / scale
        miss = np.where(np.isfinite(miss), miss, np.inf)
        if miss.max() > ENDPOINT_TOLERANCE:
            i = np.unravel_index(np.argmax(miss), miss.shape)
            raise GrowshellError(f"{field}[{k}]: at s = 1 the history differs from target.position[{k}] "
                                 f"by {miss[i]:.3g} of the target's size at {_where(T1, T2, i)}")
    return {"equal": "on a 101 x 101 grid", "max_misfit": 0.0}


def history_of(case, path: str | None = None) -> GrowthHistory | None:
    """The checked growth history of ``case`` for ``path`` (default: its simulation path), or None.

    ``"designed"``: the case's ``[growth_path]``; ``"blend"``: the straight blend of the
    reference and the target.  Raises :class:`GrowshellError` (one line) when the history
    is not admissible.
    """
    try:
        with np.errstate(all="ignore"):
            return _history_of(case, path or (case.simulation.path if case.simulation is not None else None))
    except GrowshellError as error:
        message = with_source(str(error), case.source)
        if message == str(error):
            raise
        raise type(error)(message) from error


def _history_of(case, path: str | None) -> GrowthHistory | None:
    if path == "designed":
        if case.growth_path is None:
            raise GrowshellError("simulation.path: \"designed\" needs a [growth_path] table")
        field_name, position = "growth_path.position", tuple(case.growth_path)
    elif path == "blend":
        field_name, position = "simulation.path = \"blend\"", blend_position(case.reference, case.target)
    else:
        return None
    domain = (tuple(case.domain.theta1), tuple(case.domain.theta2))
    start = tuple(_limit_at(c, 0, f"{field_name}[{k}]") for k, c in enumerate(position))
    end = tuple(_limit_at(c, 1, f"{field_name}[{k}]") for k, c in enumerate(position))
    motion, start_info = _check_start(field_name, start, case.reference, domain)
    end_info = _check_end(field_name, end, case.target, domain)
    family = SurfaceFamily(position, start, end)
    from growshell.growth.history_checks import check_members

    members = check_members(field_name, family, ParametricSurface(tuple(case.reference)), domain, case.thickness,
                            case.z_bottom)
    checks = {"start": start_info, "end": end_info, **members}
    history = GrowthHistory(kind=path, position=position, start=start, motion=motion,
                            special=members["curvature_line_nets"], checks=checks, end=end)
    log.info("%s: growth history (%s) starts at the reference moved by %s; %s", case.name, path,
             motion.describe(), "Eq:GT1 per step" if history.special else "stretch design per step")
    return history


def _raw_forms(r: sympy.Matrix):
    """``E, G, L, N``, the tangents and the unit normal of ``r(theta1, theta2)``, unsimplified."""
    g1, g2 = r.diff(THETA1), r.diff(THETA2)
    a = g1.cross(g2)
    norm = sympy.sqrt(a.dot(a))
    n = a / norm
    return (g1.dot(g1), g2.dot(g2), r.diff(THETA1, 2).dot(a) / norm, r.diff(THETA2, 2).dot(a) / norm, g1, g2, n)


def shell_map(position) -> sympy.Matrix:
    """``x(theta) + Z n(theta)`` of a base surface (possibly holding s), unsimplified."""
    from growshell.expressions import Z

    r = sympy.Matrix(position)
    return r + Z * _raw_forms(r)[-1]


def stretch_at(family: SurfaceFamily, reference: SurfaceSample, s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(G0, G1)`` of the member ``x_s`` at the points of ``reference``
    (:func:`growshell.growth.metric_design.stretch_growth`)."""
    return stretch_growth(reference, family.sample(s, reference.theta1, reference.theta2))


class StepGrowth:
    """The growth tensor of every step of a history at fixed points ``(theta1, theta2, Z)``.

    ``G(s)`` (N, 3, 3) is the design of the member ``x_s``: ``Eq:GT1`` with the target's E,
    G, L, N those of ``x_s`` (symbolic in s, lambdified once) where the history is
    ``special``, else the symmetric stretch ``U0 + Z U1`` of
    :func:`growshell.growth.metric_design.stretch_growth` (the reference sampled once).
    At s = 0 (``x_0`` a rigid motion of the reference) it is the identity.
    """

    def __init__(self, history: GrowthHistory, reference, theta1, theta2, Zv):
        self.history = history
        self.t1, self.t2, self.Z = (np.asarray(a, float).ravel() for a in (theta1, theta2, Zv))
        self.reference = ParametricSurface(tuple(reference))
        self._symbolic = self._compile_special(history.position) if history.special else None
        # at s = 1 the end (the limit s -> 1, where the formulas may be 0/0)
        self._symbolic_end = (self._compile_special(history.end)
                              if history.special and history.end is not None else None)
        self._ref_sample = None if history.special else self.reference.evaluate(self.t1, self.t2)

    def _compile_special(self, position):
        """``Eq:GT1`` of the member x_s (``Eq:GF1``, ``Eq:GF3`` with its E, G, L, N), one compiled
        function of (theta1, theta2, Z, s); the expressions are left unsimplified (common
        subexpressions shared), so that compiling takes no symbolic simplification."""
        from growshell.expressions import Z

        E_r, G_r, L_r, N_r, g1, g2, n = _raw_forms(self.reference.r)
        E, G, L, N, *_ = _raw_forms(sympy.Matrix(position))
        lam1 = (sympy.sqrt(E) + Z * (L_r / E_r - L / E) * sympy.sqrt(E)) / sympy.sqrt(E_r)
        lam2 = (sympy.sqrt(G) + Z * (N_r / G_r - N / G) * sympy.sqrt(G)) / sympy.sqrt(G_r)
        tensor = lam1 * g1 * g1.T / E_r + lam2 * g2 * g2.T / G_r + n * n.T
        return numeric_function((THETA1, THETA2, Z, S), [tensor[i, j] for i in range(3) for j in range(3)], cse=True)

    def at_points(self, theta1, theta2, Zv) -> "StepGrowth":
        """The same growth at other points (the compiled functions shared)."""
        other = object.__new__(StepGrowth)
        other.history, other.reference, other._symbolic = self.history, self.reference, self._symbolic
        other._symbolic_end = self._symbolic_end
        other.t1, other.t2, other.Z = (np.asarray(a, float).ravel() for a in (theta1, theta2, Zv))
        other._ref_sample = None if self._symbolic is not None else self.reference.evaluate(other.t1, other.t2)
        return other

    def __call__(self, s: float) -> np.ndarray:
        s = float(s)
        n = self.t1.size
        if s == 0.0:
            return np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        with np.errstate(all="ignore"):
            if self._symbolic is not None:
                function = self._symbolic_end if s == 1.0 and self._symbolic_end is not None else self._symbolic
                values = function(self.t1, self.t2, self.Z, s)
                return np.stack([np.broadcast_to(np.asarray(v, float), (n,)) for v in values], -1).reshape(n, 3, 3)
            G0, G1 = stretch_at(self.history.family, self._ref_sample, s)
        return G0 + self.Z[:, None, None] * G1
