"""Lines of curvature of a parametric surface, numerically.

Principal directions in parameter-plane components (:func:`principal_frame`), umbilic
detection (:func:`umbilic_cells`), a fused evaluator of the derivatives
(:func:`derivative_evaluator`), Chebyshev and Fourier bases, the fan of leaves
``s = phi(t, xi)`` of one principal family as a spectral interpolant with its exact inverse
(:class:`LeafFan`), and the vectorised DOP853 integration of leaves (:class:`LeafSystem`).
How these build the curvature-line coordinates eta of the paper's section 3.2 is described
in :mod:`growshell.growth.change_of_variables`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from growshell.errors import ChangeOfVariablesError, UmbilicPointError
from growshell.tolerances import TOL

__all__ = ["fundamentals", "principal_frame", "umbilic_cells", "transversality", "derivative_evaluator",
           "Chebyshev", "Fourier", "predict_modes", "LeafFan", "FanSpec", "LeafSystem", "Watch",
           "TRANSVERSAL", "TAIL", "MAX_NODES"]

log = logging.getLogger(__name__)

TRANSVERSAL = 1e-3  #: smallest sine of the angle between a leaf and the lines t = const
TAIL = 1e-13  #: Chebyshev/Fourier tail of phi, relative to the seed extent, to stop refining
MAX_EVALUATIONS = 20000  #: direction-field evaluations of one integration (step-size collapse)
MAX_NODES = 257


def fundamentals(g1, g2, r11, r12, r22):
    """``(E, F, G, L, M, N, W)`` from the derivative vectors, each of the leading shape.

    ``W = |g1 x g2|``; ``L, M, N`` use ``n = g1 x g2 / W`` (``Eq:01``).
    """
    (a1, a2, a3), (b1, b2, b3) = np.moveaxis(g1, -1, 0), np.moveaxis(g2, -1, 0)
    n1, n2, n3 = a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1
    W = np.sqrt(n1 * n1 + n2 * n2 + n3 * n3)
    dot = lambda u: u[..., 0] * n1 + u[..., 1] * n2 + u[..., 2] * n3  # noqa: E731
    with np.errstate(all="ignore"):
        return (a1 * a1 + a2 * a2 + a3 * a3, a1 * b1 + a2 * b2 + a3 * b3, b1 * b1 + b2 * b2 + b3 * b3,
                dot(r11) / W, dot(r12) / W, dot(r22) / W, W)


def principal_frame(E, F, G, L, M, N, W):
    """Principal directions in parameter-plane components and principal curvatures.

    Returns
    -------
    v_max, v_min : ndarray, shape S + (2,)
        ``v^alpha`` with ``v^alpha x_{,alpha}`` the unit principal direction of ``kappa_max``
        (``kappa_min``); ``(d_max, d_min, n)`` is right-handed.
    kappa_max, kappa_min : ndarray, shape S
    """
    with np.errstate(all="ignore"):
        # the shape operator in the orthonormal frame e1 = x_1/sqrt(E), e2 = n x e1
        A = L / E
        B = (M * E - L * F) / (E * W)
        C = (L * F * F - 2 * M * F * E + N * E * E) / (E * W * W)
        gap = np.hypot(A - C, 2 * B)
        phi = 0.5 * np.arctan2(2 * B, A - C)
        c, s, root = np.cos(phi), np.sin(phi), np.sqrt(E)
        # e1 = (1/root, 0), e2 = (-F/(root W), root/W) in parameter components
        v_max = np.stack([c / root - s * F / (root * W), s * root / W], -1)
        v_min = np.stack([-s / root - c * F / (root * W), c * root / W], -1)
    mean = 0.5 * (A + C)
    return v_max, v_min, mean + 0.5 * gap, mean - 0.5 * gap


def umbilic_cells(E, F, G, L, M, N, W) -> np.ndarray:
    """Grid cells, (n1-1, n2-1) bool, around which the principal line field turns.

    The doubled angle ``2 phi = atan2(2B, A - C)`` of the ``kappa_max`` direction (in the
    frame of :func:`principal_frame`) winds by a multiple of 2 pi around a cell that holds an
    umbilic point (index +-1/2), and by 0 around any other small cell.
    """
    with np.errstate(all="ignore"):
        A = L / E
        B = (M * E - L * F) / (E * W)
        C = (L * F * F - 2 * M * F * E + N * E * E) / (E * W * W)
        psi = np.arctan2(2 * B, A - C)
    wrap = lambda d: (d + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    corners = (psi[:-1, :-1], psi[1:, :-1], psi[1:, 1:], psi[:-1, 1:], psi[:-1, :-1])
    winding = sum(wrap(b - a) for a, b in zip(corners[:-1], corners[1:]))
    return np.abs(winding) > np.pi


def transversality(v, E, G, W, tau: int):
    """Sine of the angle between ``v`` and the lines ``theta_(tau+1) = const``, shape S."""
    with np.errstate(all="ignore"):
        return np.abs(v[..., tau]) * W / np.sqrt(G if tau == 0 else E)


def derivative_evaluator(surface):
    """Fused vectorised ``(t1, t2) -> (g1, g2, r11, r12, r22)``, each S + (3,), of a
    :class:`~growshell.geometry.ParametricSurface` (one common-subexpression lambdify)."""
    from growshell.expressions import numeric_function

    derivs = (*surface.tangents, *surface.second_derivatives)
    function = numeric_function(surface.symbols, [c for d in derivs for c in d], cse=True)

    def evaluate(t1, t2):
        t1, t2 = np.broadcast_arrays(np.asarray(t1, float), np.asarray(t2, float))
        with np.errstate(all="ignore"):
            values = function(t1, t2)
        if any(np.iscomplexobj(v) for v in values):
            values = [np.where(np.abs(np.imag(v)) > 0, np.nan, np.real(v)) for v in values]
        out = np.empty(t1.shape + (15,))
        for k, v in enumerate(values):
            out[..., k] = v
        out = out.reshape(t1.shape + (5, 3))
        return tuple(out[..., k, :] for k in range(5))

    return evaluate


@dataclass(frozen=True)
class Chebyshev:
    """Chebyshev polynomials on ``range``; nodes are Chebyshev-Lobatto (nested for 2^k + 1)."""

    range: tuple[float, float]

    @property
    def span(self) -> float:
        return self.range[1] - self.range[0]

    def nodes(self, n: int) -> np.ndarray:
        """``cos(pi j/(n-1))`` mapped to the range, j = 0..n-1 (descending)."""
        lo, hi = self.range
        return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos(np.pi * np.arange(n) / (n - 1))

    def coefficients(self, values: np.ndarray, axis: int) -> np.ndarray:
        """Interpolation coefficients of values at :meth:`nodes` along ``axis`` (DCT-I)."""
        n = values.shape[axis]
        v = np.moveaxis(values, axis, -1)
        c = np.moveaxis(np.fft.rfft(np.concatenate([v, v[..., -2:0:-1]], -1), axis=-1).real, -1, axis) / (n - 1)
        index = [slice(None)] * values.ndim
        for k in (0, n - 1):
            index[axis] = k
            c[tuple(index)] *= 0.5
        return c

    def vander(self, x, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``T_k(x)`` and ``dT_k/dx`` for k < n, each x.shape + (n,)."""
        lo, hi = self.range
        w = (2 * np.asarray(x, float) - (lo + hi)) / (hi - lo)
        T, dT = np.empty(w.shape + (n,)), np.empty(w.shape + (n,))
        T[..., 0], dT[..., 0] = 1.0, 0.0
        if n > 1:
            T[..., 1], dT[..., 1] = w, 1.0
        for k in range(2, n):
            T[..., k] = 2 * w * T[..., k - 1] - T[..., k - 2]
            dT[..., k] = 2 * T[..., k - 1] + 2 * w * dT[..., k - 1] - dT[..., k - 2]
        return T, dT * (2 / (hi - lo))

    def series(self, coef: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``sum_k coef[k] T_k(x)`` and its x-derivative, coef (n, P) and x (P,)."""
        lo, hi = self.range
        w = (2 * x - (lo + hi)) / (hi - lo)
        T0, T1, d0, d1 = np.ones_like(w), w, np.zeros_like(w), np.ones_like(w)
        value, slope = coef[0] * T0, np.zeros_like(w)
        if coef.shape[0] > 1:
            value, slope = value + coef[1] * T1, slope + coef[1]
        for k in range(2, coef.shape[0]):
            T0, T1, d0, d1 = T1, 2 * w * T1 - T0, d1, 2 * T1 + 2 * w * d1 - d0
            value += coef[k] * T1
            slope += coef[k] * d1
        return value, slope * (2 / (hi - lo))

    @staticmethod
    def modes(envelope: np.ndarray) -> np.ndarray:
        """Coefficient sizes by degree (identity)."""
        return envelope

    @staticmethod
    def size(modes: int) -> int:
        """Smallest nested node count (2^k + 1) that resolves ``modes`` degrees."""
        n = 17
        while n < modes:
            n = 2 * n - 1
        return n


@dataclass(frozen=True)
class Fourier:
    """Real trigonometric series of period ``period``; nodes equispaced from ``origin``."""

    origin: float
    period: float

    @property
    def range(self) -> tuple[float, float]:
        return self.origin, self.origin + self.period

    @property
    def span(self) -> float:
        return self.period

    def nodes(self, n: int) -> np.ndarray:
        return self.origin + self.period * np.arange(n) / n

    def coefficients(self, values: np.ndarray, axis: int) -> np.ndarray:
        """Coefficients of ``[1, cos 1, sin 1, ..., cos(n/2)]`` from values at the nodes."""
        values = np.moveaxis(values, axis, -1)
        n = values.shape[-1]
        c = np.fft.rfft(values, axis=-1) / n
        out = np.empty(values.shape)
        out[..., 0] = c[..., 0].real
        out[..., 1:-1:2] = 2 * c[..., 1:n // 2].real
        out[..., 2:-1:2] = -2 * c[..., 1:n // 2].imag
        out[..., -1] = c[..., n // 2].real
        return np.moveaxis(out, -1, axis)

    def vander(self, x, n: int) -> tuple[np.ndarray, np.ndarray]:
        omega = 2 * np.pi / self.period
        arg = omega * (np.asarray(x, float) - self.origin)
        k = np.arange(1, n // 2 + 1)
        c, s = np.empty(arg.shape + (n // 2,)), np.empty(arg.shape + (n // 2,))
        c[..., 0], s[..., 0] = np.cos(arg), np.sin(arg)
        for j in range(1, n // 2):  # angle addition, exact to round-off for these sizes
            c[..., j] = c[..., j - 1] * c[..., 0] - s[..., j - 1] * s[..., 0]
            s[..., j] = s[..., j - 1] * c[..., 0] + c[..., j - 1] * s[..., 0]
        B, dB = np.empty(arg.shape + (n,)), np.empty(arg.shape + (n,))
        B[..., 0], dB[..., 0] = 1.0, 0.0
        B[..., 1::2], B[..., 2::2] = c, s[..., :-1]
        dB[..., 1::2], dB[..., 2::2] = -omega * k * s, omega * k[:-1] * c[..., :-1]
        return B, dB

    def series(self, coef: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``sum_k coef[k] B_k(x)`` and its x-derivative, coef (n, P) and x (P,)."""
        omega = 2 * np.pi / self.period
        arg = omega * (x - self.origin)
        c1, s1 = np.cos(arg), np.sin(arg)
        c, s = c1, s1
        n = coef.shape[0]
        value, slope = coef[0].copy(), np.zeros_like(arg)
        for k in range(1, n // 2 + 1):
            value += coef[2 * k - 1] * c
            slope -= (k * omega) * coef[2 * k - 1] * s
            if 2 * k < n:
                value += coef[2 * k] * s
                slope += (k * omega) * coef[2 * k] * c
            c, s = c * c1 - s * s1, s * c1 + c * s1
        return value, slope

    @staticmethod
    def modes(envelope: np.ndarray) -> np.ndarray:
        """Coefficient sizes by wave number from the ``[1, cos, sin, ...]`` layout."""
        out = np.zeros(envelope.size // 2 + 1)
        out[0] = envelope[0]
        out[1:] = np.maximum(envelope[1::2], np.append(envelope[2::2], 0.0))
        return out

    @staticmethod
    def size(modes: int) -> int:
        n = 16
        while n // 2 < modes:
            n *= 2
        return n


def predict_modes(modes: np.ndarray, tol: float, floor: float = 0.0) -> float:
    """Number of modes needed for ``modes[k] <= tol``, from the decay of those above ``floor``.

    ``floor`` is the noise level of the coefficients (of a pilot run at loose tolerance):
    the geometric decay seen above it is extrapolated down to ``tol``.
    """
    visible = np.nonzero(modes > max(floor, tol))[0]
    if visible.size == 0:
        return 1.0
    last = int(visible[-1])
    if last < modes.size - 2 and floor <= tol:
        return float(last + 2)  # resolved within the pilot
    use = visible[visible >= last // 2]
    if use.size < 3:  # a polynomial of low degree in this direction
        return float(last + 3)
    slope, offset = np.polyfit(use, np.log(modes[use]), 1)
    if slope >= -1e-3:
        return 2.0 * modes.size
    return float((np.log(tol) - offset) / slope)


@dataclass(frozen=True)
class LeafFan:
    """The leaves of one principal family through a seed line, ``s = phi(t, xi)``.

    ``phi(t, xi) = xi * periodic + sum_kl coef_kl T_k(t) B_l(xi)`` with Chebyshev ``T_k`` on
    ``t_range`` and ``B_l`` the basis ``xi_basis`` (Chebyshev on the xi range, or Fourier of
    the seed period when the seed direction is periodic).

    Attributes
    ----------
    tau : int
        Index (0 or 1) of the parameter ``t = theta_(tau+1)`` along the leaves.
    t_basis, xi_basis : Chebyshev or Fourier
    coef : ndarray, shape (n_t, n_xi)
    """

    tau: int
    t_basis: Chebyshev
    xi_basis: Chebyshev | Fourier
    coef: np.ndarray

    @property
    def periodic(self) -> bool:
        return isinstance(self.xi_basis, Fourier)

    def phi(self, t, xi):
        """``(phi, phi_t, phi_xi)`` at points of equal shape."""
        Tt, dTt = self.t_basis.vander(t, self.coef.shape[0])
        B, dB = self.xi_basis.vander(xi, self.coef.shape[1])
        C, lin = self.coef, float(self.periodic)
        rows, drows = Tt @ C, dTt @ C
        return (np.sum(rows * B, -1) + lin * np.asarray(xi, float), np.sum(drows * B, -1),
                np.sum(rows * dB, -1) + lin)

    def xi_of(self, theta1, theta2, iterations: int = 40):
        """Seed parameter ``xi`` of the leaf through each point and ``(d xi/d theta1, d xi/d theta2)``.

        Exact inverse of the interpolant by safeguarded Newton (``phi`` increases with
        ``xi``).  Points the fan does not cover give NaN.
        """
        theta = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        shape = theta[0].shape
        t, s = theta[self.tau].ravel(), theta[1 - self.tau].ravel()
        t_unique, inverse = np.unique(t, return_inverse=True)  # a grid has few distinct t
        Tt, dTt = self.t_basis.vander(t_unique, self.coef.shape[0])
        rows = np.ascontiguousarray((Tt @ self.coef).T[:, inverse])  # (n_xi, P): series in xi per point
        drows = np.ascontiguousarray((dTt @ self.coef).T[:, inverse])
        lin, span = float(self.periodic), self.xi_basis.span
        bound = np.sum(np.abs(rows), 0) * 1.5 + 1e-12 * span

        def f(xi, derivative=True):
            value, slope = self.xi_basis.series(rows, xi)
            return (value + lin * xi - s, slope + lin) if derivative else value + lin * xi - s

        if self.periodic:
            lo, hi = s - bound, s + bound
            f_lo, f_hi = -bound, bound
            covered = np.ones(s.shape, bool)
        else:
            lo, hi = (np.full(s.shape, v) for v in self.xi_basis.range)
            f_lo, f_hi = f(lo, False), f(hi, False)
            covered = (f_lo <= 1e-12 * span) & (f_hi >= -1e-12 * span)
        with np.errstate(all="ignore"):
            xi = np.clip(np.nan_to_num(lo - f_lo * (hi - lo) / (f_hi - f_lo), nan=0.0), lo, hi)
        for _ in range(iterations):
            value, slope = f(xi)
            lo, hi = np.where(value < 0, xi, lo), np.where(value > 0, xi, hi)
            with np.errstate(all="ignore"):
                new = xi - value / slope
            new = np.where((new >= lo) & (new <= hi), new, 0.5 * (lo + hi))
            change = np.max(np.abs(new - xi)[covered], initial=0.0)
            xi = new
            if change <= 1e-14 * span:
                break
        _, phi_xi = f(xi)
        phi_t = self.xi_basis.series(drows, xi)[0]
        with np.errstate(all="ignore"):
            grad = np.empty((t.size, 2))
            grad[:, 1 - self.tau] = 1.0 / phi_xi
            grad[:, self.tau] = -phi_t / phi_xi
        xi = np.where(covered, xi, np.nan)
        grad[~covered] = np.nan
        return xi.reshape(shape), grad.reshape(shape + (2,))

    def excursion(self, xi: np.ndarray, t: np.ndarray, s_range: tuple[float, float]) -> float:
        """How far the leaves ``xi`` go beyond ``s_range`` between ``t`` and the seed line.

        Evaluated at the t nodes; relative to the extent of ``s_range``; 0 inside.
        """
        keep = np.isfinite(xi)
        step = max(1, int(keep.sum()) // 2500)  # a report, not a check: a subsample suffices
        xi, t = xi[keep][::step], t[keep][::step]
        nodes = self.t_basis.nodes(self.coef.shape[0])
        seed, (lo, hi) = 0.5 * sum(self.t_basis.range), s_range
        T = self.t_basis.vander(nodes, self.coef.shape[0])[0] @ self.coef  # (n_t, n_xi)
        phi = T @ self.xi_basis.vander(xi, self.coef.shape[1])[0].T + xi * float(self.periodic)  # (n_t, P)
        between = (nodes[:, None] - seed) * (t[None, :] - nodes[:, None]) >= 0  # node between seed and t
        out = np.where(between, np.maximum(phi - hi, lo - phi), 0.0)
        return max(float(out.max(initial=0.0)), 0.0) / (hi - lo)

    @property
    def tail(self) -> tuple[float, float]:
        """Largest of the last coefficients along t and along xi, relative to the xi span."""
        C, span = np.abs(self.coef), self.xi_basis.span
        return float(C[-2:].max() / span), float(C[:, -3:].max() / span)


@dataclass
class Watch:
    """Worst values met by the integrator along the leaves (for messages and reports)."""

    gap: float = np.inf
    gap_at: tuple = (np.nan, np.nan)
    kappa: float = 0.0
    transversal: float = np.inf
    transversal_at: tuple = (np.nan, np.nan, "")
    bad_at: tuple | None = None
    lo: tuple = (np.inf, np.inf)
    hi: tuple = (-np.inf, -np.inf)
    evaluations: int = 0


class _Stalled(Exception):
    """Raised from the right-hand side when an integration exceeds its evaluation budget."""


def _where(p) -> str:
    return f"theta = ({p[0]:.6g}, {p[1]:.6g})"


@dataclass(frozen=True)
class FanSpec:
    """One family of leaves to integrate: ``family``, parameter index ``tau``, seed values ``xi``."""

    family: str
    tau: int
    xi: np.ndarray


class LeafSystem:
    """Leaves of several fans integrated together, from their seed lines to both domain edges.

    Each leaf and direction is one component ``s(u)`` in the normalised parameter ``u`` in
    [0, 1], ``t = c + u (e - c)`` from the seed ``c`` to the edge ``e``, so that one DOP853
    run (one step size, vectorised right-hand side) serves all of them; dense output gives
    ``phi`` at any node.
    """

    def __init__(self, evaluate, bounds, kappa_scale: float, rtol: float, watch: Watch):
        self.evaluate, self.bounds, self.scale, self.rtol, self.watch = evaluate, bounds, kappa_scale, rtol, watch

    def integrate(self, specs: list[FanSpec]) -> list:
        """Integrate; return per spec a function ``t_nodes -> phi (n_t, n_xi)``."""
        tau, fam, start, edge, y0 = [], [], [], [], []
        for spec in specs:
            (a, b), c = self.bounds[spec.tau], 0.5 * sum(self.bounds[spec.tau])
            for e in (b, a):
                n = spec.xi.size
                tau += [spec.tau] * n
                fam += [spec.family == "kappa_max"] * n
                start += [c] * n
                edge += [e] * n
                y0.append(spec.xi)
        self.tau, self.is_max = np.array(tau), np.array(fam)
        self.c, self.length = np.array(start), np.array(edge) - np.array(start)
        self.families = np.where(self.is_max, "kappa_max", "kappa_min")
        from scipy.integrate import solve_ivp  # imported here: only the numeric path needs it

        span = max(hi - lo for lo, hi in self.bounds)
        self.budget = self.watch.evaluations + MAX_EVALUATIONS
        try:
            sol = solve_ivp(self._rhs, (0.0, 1.0), np.concatenate(y0), method="DOP853", rtol=self.rtol,
                            atol=self.rtol * span, dense_output=True)
        except _Stalled:
            w = self.watch
            raise ChangeOfVariablesError(
                "target.position: the lines of curvature could not be followed (the integrator's step size "
                f"collapsed); the smallest (kappa1 - kappa2)/kappa met is {w.gap:.3g} at {_where(w.gap_at)}, "
                "probably an umbilic point near the domain") from None
        self._check(sol)
        out, offset = [], 0
        for spec in specs:
            out.append(self._values(sol.sol, spec, offset))
            offset += 2 * spec.xi.size
        return out

    def _values(self, dense, spec: FanSpec, offset: int):
        (a, b), c, n = self.bounds[spec.tau], 0.5 * sum(self.bounds[spec.tau]), spec.xi.size

        def values(t: np.ndarray) -> np.ndarray:
            phi = np.empty((t.size, n))
            for k, (mask, e) in enumerate(((t > c, b), (t < c, a))):
                if mask.any():
                    phi[mask] = dense((t[mask] - c) / (e - c))[offset + k * n: offset + (k + 1) * n].T
            phi[t == c] = spec.xi
            return phi

        return values

    def _rhs(self, u, y):
        w = self.watch
        w.evaluations += 1
        if w.evaluations > self.budget:
            raise _Stalled()
        t = self.c + u * self.length
        first = self.tau == 0
        theta1, theta2 = np.where(first, t, y), np.where(first, y, t)
        E, F, G, L, M, N, W = fundamentals(*self.evaluate(theta1, theta2))
        v_max, v_min, k_max, k_min = principal_frame(E, F, G, L, M, N, W)
        v = np.where(self.is_max[:, None], v_max, v_min)
        vt, vs = np.where(first, v[:, 0], v[:, 1]), np.where(first, v[:, 1], v[:, 0])
        with np.errstate(all="ignore"):
            out = self.length * vs / vt
            sine = np.abs(vt) * W / np.sqrt(np.where(first, G, E))
            gap = (k_max - k_min) / self.scale
        bad = ~(np.isfinite(out) & np.isfinite(gap))
        if bad.any():
            k = int(np.argmax(bad))
            w.bad_at = w.bad_at or (theta1[k], theta2[k])
            return np.zeros_like(out)  # reported after the integration
        k = int(np.argmin(gap))
        if gap[k] < w.gap:
            w.gap, w.gap_at, w.kappa = float(gap[k]), (theta1[k], theta2[k]), float(k_max[k])
        k = int(np.argmin(sine))
        if sine[k] < w.transversal:
            w.transversal = float(sine[k])
            w.transversal_at = (theta1[k], theta2[k], self.families[k], int(self.tau[k]))
        w.lo = (min(w.lo[0], theta1.min()), min(w.lo[1], theta2.min()))
        w.hi = (max(w.hi[0], theta1.max()), max(w.hi[1], theta2.max()))
        return out

    def _check(self, sol) -> None:
        w = self.watch
        if w.bad_at is not None:
            raise ChangeOfVariablesError(
                "target.position: the lines of curvature through the domain, continued beyond it towards their "
                "seed lines, reach points where the target formula is not a finite regular surface "
                f"({_where(w.bad_at)}): Omega_r* cannot be formed; shrink the domain or give [change_of_variables]")
        if w.gap < TOL.umbilic:
            raise UmbilicPointError(
                f"target.position: umbilic point near the domain (kappa1 = kappa2 = {w.kappa:.6g}) on a line of "
                f"curvature through the domain, at {_where(w.gap_at)}: the principal directions are undefined there")
        if w.transversal < TRANSVERSAL:
            t1, t2, family, tau = w.transversal_at
            raise ChangeOfVariablesError(
                f"target.position: the {family} lines of curvature turn parallel to the lines theta{tau + 1} = const "
                f"at {_where((t1, t2))} and cannot be followed to their seed line through the domain centre: "
                "Omega_r* is ill-formed; split the domain or give [change_of_variables]")
        if sol.status != 0:
            raise ChangeOfVariablesError(f"target.position: integrating the lines of curvature failed: {sol.message}")
