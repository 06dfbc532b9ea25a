"""Regular parametric surfaces: fundamental forms and curvatures, symbolic and numeric.

A surface is given by its position vector ``r(theta1, theta2)`` (paper ``Eq:ParaEqu``).
With the tangent vectors ``g_alpha = r_{,alpha}`` and the unit normal
``n = g1 x g2 / |g1 x g2|`` (section 2.1) the fundamental quantities are (``Eq:01``)

    E = g1.g1,  F = g1.g2,  G = g2.g2,
    L = r_{,11}.n,  M = r_{,12}.n,  N = r_{,22}.n,

and the curvature tensor ``K = -n_{,alpha} (x) g^alpha`` (``Eq:4``) has mean and Gaussian
curvature (``Eq:5``)

    H = (E N - 2 F M + G L) / (2 (E G - F^2)),   K = (L N - M^2) / (E G - F^2).

The principal curvatures ``kappa1, kappa2`` are its eigenvalues.  On an orthogonal net of
curvature lines (F = M = 0, ``Eq:GeoS``) ``kappa1 = L/E`` and ``kappa2 = N/G``.

:class:`ParametricSurface` keeps the exact SymPy expressions and lambdifies them once into
vectorised NumPy functions; :meth:`ParametricSurface.evaluate` returns a
:class:`SurfaceSample` of arrays on any grid of parameter values.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy

from growshell.expressions import THETA, numeric_function
from growshell.geometry.simplification import simplify_within

__all__ = ["ParametricSurface", "SurfaceSample", "inverse_2x2", "closed_directions", "is_closed_in_theta1"]


def _lambdify_vector(components, symbols):
    """Vectorised NumPy function of ``(t1, t2)`` returning an array ``(..., len(components))``."""
    functions = [numeric_function(symbols, c) for c in components]

    def evaluate(t1, t2):
        t1, t2 = np.broadcast_arrays(np.asarray(t1, dtype=float), np.asarray(t2, dtype=float))
        with np.errstate(all="ignore"):
            values = [np.broadcast_to(np.asarray(f(t1, t2)), t1.shape) for f in functions]
        out = np.stack(values, axis=-1)
        if np.iscomplexobj(out):
            # a formula evaluated to complex numbers: mark them as not a real surface
            out = np.where(np.abs(out.imag) > 0, np.nan, out.real)
        return out.astype(float)

    return evaluate


@dataclass(frozen=True)
class SurfaceSample:
    """A parametric surface evaluated on an array of parameter values.

    All arrays share the leading shape ``S`` of the parameter arrays.

    Attributes
    ----------
    theta1, theta2 : ndarray, shape S
    r : ndarray, shape S + (3,)          position
    g1, g2 : ndarray, shape S + (3,)     tangent vectors r_{,1}, r_{,2}
    r11, r12, r22 : ndarray, shape S + (3,)   second derivatives
    """

    theta1: np.ndarray
    theta2: np.ndarray
    r: np.ndarray
    g1: np.ndarray
    g2: np.ndarray
    r11: np.ndarray
    r12: np.ndarray
    r22: np.ndarray

    @cached_property
    def area_vector(self) -> np.ndarray:
        """``g1 x g2``, shape S + (3,)."""
        return np.cross(self.g1, self.g2)

    @cached_property
    def area_element(self) -> np.ndarray:
        """``|g1 x g2| = sqrt(E G - F^2)`` (``Eq:7``), shape S."""
        return np.linalg.norm(self.area_vector, axis=-1)

    @cached_property
    def regularity(self) -> np.ndarray:
        """``|g1 x g2| / (|g1| |g2|)``: 1 for orthogonal tangents, 0 where singular, shape S."""
        with np.errstate(all="ignore"):
            return self.area_element / (
                np.linalg.norm(self.g1, axis=-1) * np.linalg.norm(self.g2, axis=-1)
            )

    @cached_property
    def n(self) -> np.ndarray:
        """Unit normal ``n = g1 x g2 / |g1 x g2|``, shape S + (3,)."""
        with np.errstate(all="ignore"):
            return self.area_vector / self.area_element[..., None]

    @cached_property
    def first_fundamental_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(E, F, G)``, each shape S."""
        dot = _dot
        return dot(self.g1, self.g1), dot(self.g1, self.g2), dot(self.g2, self.g2)

    @cached_property
    def second_fundamental_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(L, M, N) = (r_{,11}.n, r_{,12}.n, r_{,22}.n)``, each shape S."""
        return _dot(self.r11, self.n), _dot(self.r12, self.n), _dot(self.r22, self.n)

    @cached_property
    def metric(self) -> np.ndarray:
        """``g_{alpha beta}``, shape S + (2, 2)."""
        E, F, G = self.first_fundamental_form
        return np.stack([np.stack([E, F], -1), np.stack([F, G], -1)], -2)

    @cached_property
    def inverse_metric(self) -> np.ndarray:
        """``g^{alpha beta}``, shape S + (2, 2); not finite where the surface is singular.

        The closed-form inverse of the 2x2 metric, so a singular point (a pole, an apex)
        gives inf or NaN there instead of stopping the whole evaluation.
        """
        return inverse_2x2(self.metric)

    @cached_property
    def shape_operator(self) -> np.ndarray:
        """Mixed curvature components ``b_alpha^beta = b_{alpha gamma} g^{gamma beta}``, S + (2, 2).

        Weingarten (``Eq:4``): ``n_{,alpha} = -b_alpha^beta g_beta``.
        """
        L, M, N = self.second_fundamental_form
        b = np.stack([np.stack([L, M], -1), np.stack([M, N], -1)], -2)
        return b @ self.inverse_metric

    @cached_property
    def normal_derivatives(self) -> tuple[np.ndarray, np.ndarray]:
        """``(n_{,1}, n_{,2})`` from the Weingarten equation, each S + (3,)."""
        b = self.shape_operator
        n1 = -(b[..., 0, 0, None] * self.g1 + b[..., 0, 1, None] * self.g2)
        n2 = -(b[..., 1, 0, None] * self.g1 + b[..., 1, 1, None] * self.g2)
        return n1, n2

    @cached_property
    def mean_curvature(self) -> np.ndarray:
        """``H = tr(K) / 2`` (``Eq:5``), shape S."""
        b = self.shape_operator
        return 0.5 * (b[..., 0, 0] + b[..., 1, 1])

    @cached_property
    def gaussian_curvature(self) -> np.ndarray:
        """``K = det(K)`` (``Eq:5``), shape S."""
        return np.linalg.det(self.shape_operator)

    @cached_property
    def principal_curvatures(self) -> tuple[np.ndarray, np.ndarray]:
        """``(kappa_max, kappa_min) = H +- sqrt(H^2 - K)``, each shape S."""
        H, K = self.mean_curvature, self.gaussian_curvature
        root = np.sqrt(np.maximum(H * H - K, 0.0))
        return H + root, H - root

    @cached_property
    def principal_directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit principal directions ``(d_max, d_min)`` in space, each S + (3,).

        ``d_max`` belongs to ``kappa_max``; ``(d_max, d_min, n)`` is right-handed.  Undefined
        (arbitrary) at umbilic points; callers check :attr:`principal_curvatures` first.
        """
        # Eigenvectors of the symmetric operator in an orthonormal tangent frame (e1, e2).
        e1 = self.g1 / np.linalg.norm(self.g1, axis=-1)[..., None]
        e2 = np.cross(self.n, e1)
        n1, n2 = self.normal_derivatives
        frame = np.stack([self.g1, self.g2], -2)  # rows g_alpha
        # K e = -(n_{,alpha} g^alpha . e); express via dual basis
        ginv = self.inverse_metric
        dual = np.einsum("...ab,...bi->...ai", ginv, frame)  # rows g^alpha
        dn = np.stack([n1, n2], -2)
        K = -np.einsum("...ai,...aj->...ij", dn, dual)  # K = -n_{,a} (x) g^a
        a = _dot(e1, np.einsum("...ij,...j->...i", K, e1))
        b = 0.5 * (_dot(e1, np.einsum("...ij,...j->...i", K, e2))
                   + _dot(e2, np.einsum("...ij,...j->...i", K, e1)))
        c = _dot(e2, np.einsum("...ij,...j->...i", K, e2))
        phi = 0.5 * np.arctan2(2 * b, a - c)  # angle of the kappa_max direction from e1
        d_max = np.cos(phi)[..., None] * e1 + np.sin(phi)[..., None] * e2
        d_min = np.cross(self.n, d_max)
        return d_max, d_min


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def inverse_2x2(a: np.ndarray) -> np.ndarray:
    """Inverse of each 2x2 matrix of a stack S + (2, 2), in closed form.

    Unlike ``np.linalg.inv`` it never raises: a singular matrix gives inf or NaN entries
    at its point only, for the caller's checks to report.
    """
    with np.errstate(all="ignore"):
        det = a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]
        adjugate = np.stack([np.stack([a[..., 1, 1], -a[..., 0, 1]], -1),
                             np.stack([-a[..., 1, 0], a[..., 0, 0]], -1)], -2)
        return adjugate / det[..., None, None]


@dataclass(frozen=True)
class ParametricSurface:
    """A parametric surface ``r(theta1, theta2)`` given by three SymPy expressions.

    Parameters
    ----------
    position : tuple of three sympy.Expr
        Cartesian components of ``r`` in the symbols ``symbols``.
    symbols : tuple of two sympy.Symbol
        The parameters, by default ``(theta1, theta2)``.
    """

    position: tuple[sympy.Expr, sympy.Expr, sympy.Expr]
    symbols: tuple[sympy.Symbol, sympy.Symbol] = THETA

    # -- symbolic --------------------------------------------------------------------
    @cached_property
    def r(self) -> sympy.Matrix:
        """Position vector, a 3x1 Matrix."""
        return sympy.Matrix(self.position)

    @cached_property
    def tangents(self) -> tuple[sympy.Matrix, sympy.Matrix]:
        """``(g1, g2) = (r_{,1}, r_{,2})``."""
        t1, t2 = self.symbols
        return self.r.diff(t1), self.r.diff(t2)

    @cached_property
    def second_derivatives(self) -> tuple[sympy.Matrix, sympy.Matrix, sympy.Matrix]:
        """``(r_{,11}, r_{,12}, r_{,22})``."""
        t1, t2 = self.symbols
        g1, g2 = self.tangents
        return g1.diff(t1), g1.diff(t2), g2.diff(t2)

    @cached_property
    def first_fundamental_form(self) -> tuple[sympy.Expr, sympy.Expr, sympy.Expr]:
        """``(E, F, G)`` (``Eq:01``), each simplified."""
        g1, g2 = self.tangents
        return tuple(_cheap_simplify(e) for e in (g1.dot(g1), g1.dot(g2), g2.dot(g2)))

    @cached_property
    def area_vector(self) -> sympy.Matrix:
        """``g1 x g2``."""
        g1, g2 = self.tangents
        return g1.cross(g2).applyfunc(_cheap_simplify)

    @cached_property
    def area_element(self) -> sympy.Expr:
        """``|g1 x g2| = sqrt(E G - F^2)``."""
        E, F, G = self.first_fundamental_form
        return sympy.sqrt(_cheap_simplify(E * G - F**2))

    @cached_property
    def normal(self) -> sympy.Matrix:
        """Unit normal ``n = g1 x g2 / |g1 x g2|``."""
        return self.area_vector / self.area_element

    @cached_property
    def second_fundamental_form(self) -> tuple[sympy.Expr, sympy.Expr, sympy.Expr]:
        """``(L, M, N) = r_{,alpha beta} . n`` (``Eq:01``)."""
        a = self.area_vector
        return tuple(_cheap_simplify(d.dot(a)) / self.area_element for d in self.second_derivatives)

    @cached_property
    def mean_curvature(self) -> sympy.Expr:
        """``H = (E N - 2 F M + G L) / (2 (E G - F^2))`` (``Eq:5``)."""
        E, F, G = self.first_fundamental_form
        L, M, N = self.second_fundamental_form
        return _cheap_simplify((E * N - 2 * F * M + G * L) / (2 * (E * G - F**2)))

    @cached_property
    def gaussian_curvature(self) -> sympy.Expr:
        """``K = (L N - M^2) / (E G - F^2)`` (``Eq:5``)."""
        E, F, G = self.first_fundamental_form
        L, M, N = self.second_fundamental_form
        return _cheap_simplify((L * N - M**2) / (E * G - F**2))

    @cached_property
    def principal_curvatures(self) -> tuple[sympy.Expr, sympy.Expr]:
        """``(kappa1, kappa2)``.

        On an orthogonal net of curvature lines (F = M = 0) these are the curvatures of
        the theta1- and theta2-curves, ``L/E`` and ``N/G`` (``Eq:GeoS``); otherwise the
        ordered pair ``H +- sqrt(H^2 - K)``.
        """
        E, F, G = self.first_fundamental_form
        L, M, N = self.second_fundamental_form
        if F == 0 and M == 0:
            return _cheap_simplify(L / E), _cheap_simplify(N / G)
        H, K = self.mean_curvature, self.gaussian_curvature
        root = sympy.sqrt(_cheap_simplify(H**2 - K))
        return H + root, H - root

    # -- numeric ---------------------------------------------------------------------
    @cached_property
    def _numeric(self):
        derivs = (self.r, *self.tangents, *self.second_derivatives)
        return [_lambdify_vector(list(d), self.symbols) for d in derivs]

    def evaluate(self, theta1, theta2) -> SurfaceSample:
        """Evaluate the surface and its derivatives at parameter arrays of equal shape."""
        theta1, theta2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        values = [f(theta1, theta2) for f in self._numeric]
        return SurfaceSample(theta1, theta2, *values)


def position_function(position, symbols=THETA):
    """The vectorised position ``r(theta1, theta2) -> (..., 3)`` of three SymPy expressions
    in ``symbols`` (lambdified once)."""
    return _lambdify_vector([sympy.sympify(c) for c in position], symbols)


def closed_directions(*samples: SurfaceSample, rtol: float = 1e-9) -> tuple[bool, bool]:
    """Whether each theta direction closes up on every sample grid (shape ``(n1, n2)``):
    position and tangents equal at both ends, to ``rtol`` of the surface's extent (position)
    or of the largest tangent (tangents)."""
    out = []
    for axis in (0, 1):
        closed = True
        for s in samples:
            size = float(np.ptp(s.r.reshape(-1, 3), axis=0).max()) or 1.0
            for name in ("r", "g1", "g2"):
                a, b = np.take(getattr(s, name), 0, axis), np.take(getattr(s, name), -1, axis)
                scale = size if name == "r" else max(float(np.abs(getattr(s, name)).max()), 1e-300)
                closed &= bool(np.all(np.abs(a - b) <= rtol * scale))
        out.append(closed)
    return tuple(out)


def _cheap_simplify(expr: sympy.Expr, max_ops: int = 400) -> sympy.Expr:
    """Simplify ``expr`` where that is cheap: full ``simplify`` for small expressions only."""
    expr = sympy.sympify(expr)
    if expr.count_ops() > max_ops:
        return simplify_within(expr, sympy.cancel) if expr.is_rational_function() else expr
    return simplify_within(expr)


def is_closed_in_theta1(reference, domain, samples: int = 41) -> bool:
    """Whether the surface ``reference`` (three expressions in theta) closes up in theta1 over
    ``domain`` (position and tangents equal at theta1 = a1 and b1, :func:`closed_directions`)."""
    (a1, b1), (a2, b2) = domain
    T1, T2 = np.meshgrid(np.linspace(a1, b1, samples), np.linspace(a2, b2, samples), indexing="ij")
    return closed_directions(ParametricSurface(tuple(reference)).evaluate(T1, T2))[0]
