"""The trust-region Newton method and the load stepping of growshell.fem.solver on small
energies with known minima, through a model with exact derivatives (no finite elements).

``ToyModel`` is the interface the solver calls on a ``ShellModel`` (energy, gradient,
assemble_hessian, solve(g, shift) -> (d, d^T M d), mass_norm, free_norm, energy_noise,
new_vector, hold, set_growth, where) for an energy ``E(x; s)`` of a few dofs, ``s`` the path
parameter; its mass matrix is the identity over a unit volume.  Every test runs on a NumPy
stand-in for NGSolve's vectors and, where NGSolve is installed, on real ``ngsolve.BaseVector``s.
"""

from __future__ import annotations

import math
from collections import Counter
from types import SimpleNamespace

import numpy as np
import pytest

from growshell.errors import ConvergenceError
from growshell.fem.pipeline.plan import StepControl
from growshell.fem.solver import GrowthLog, Scales, grow, solve_state, trust_region_newton


# ------------------------------------------------------------------------------- vectors
def _values(v):
    return v.FV().NumPy() if isinstance(v, ArrayVector) else np.asarray(v, dtype=float)


class ArrayVector:
    """The part of ``ngsolve.BaseVector`` the solver uses, on a NumPy array: ``.data = ...``
    copies a value in (``.data += ...`` adds in place), arithmetic gives a value to be assigned
    (NGSolve's lazy expressions), ``CreateVector`` a new vector, ``FV().NumPy()`` the storage."""

    def __init__(self, values):
        self._array = np.array(values, dtype=float)

    @property
    def data(self):
        return self._array

    @data.setter
    def data(self, value):
        self._array[:] = _values(value)

    def FV(self):
        return SimpleNamespace(NumPy=lambda: self._array)

    def CreateVector(self, copy=False):
        return ArrayVector(self._array if copy else np.zeros_like(self._array))

    def __array__(self, dtype=None, copy=None):
        return self._array

    def __len__(self):
        return len(self._array)

    def __add__(self, other):
        return self._array + _values(other)

    __radd__ = __add__

    def __sub__(self, other):
        return self._array - _values(other)

    def __rsub__(self, other):
        return _values(other) - self._array

    def __mul__(self, factor):
        return float(factor) * self._array

    __rmul__ = __mul__


def _array_vectors():
    def inner(a, b):
        return float(np.dot(a.FV().NumPy(), b.FV().NumPy()))

    return SimpleNamespace(new=lambda n: ArrayVector(np.zeros(n)), ngs=SimpleNamespace(InnerProduct=inner))


def _ngsolve_vectors():
    import ngsolve

    def new(n):
        v = ngsolve.BaseVector(n)
        v.FV().NumPy()[:] = 0.0
        return v

    return SimpleNamespace(new=new, ngs=ngsolve)


@pytest.fixture(params=["numpy", pytest.param("ngsolve", marks=pytest.mark.needs_ngsolve)])
def vectors(request):
    return _array_vectors() if request.param == "numpy" else _ngsolve_vectors()


# ------------------------------------------------------------------------------- the model
class ToyModel:
    """An energy ``E(x; s)`` with its exact gradient and Hessian behind ShellModel's interface.

    ``solve`` factorises ``H + shift I`` as a symmetric direct solver without pivoting would:
    it fails (``(None, nan)``) only on a zero pivot, an indefinite matrix gives a step that
    need not descend, and the step carries a relative rounding error ``rounding`` (a sparse
    factorisation never lands exactly on a solution).  ``load`` maps the path parameter ``s``
    to the load factor.
    """

    Q = None            # the displacement formulation: solve_state is trust_region_newton
    lam_value = 1.0

    def __init__(self, vectors, energy, gradient, hessian, n, load=lambda s: s, singular=False, rounding=1e-15):
        self.vectors, self.ngs = vectors, vectors.ngs
        self._energy, self._gradient, self._hessian = energy, gradient, hessian
        self.n, self.load, self.singular, self.rounding = n, load, singular, rounding
        self.s, self.load_factor = 0.0, load(0.0)
        self.calls = Counter()
        self.evaluated = []                # (x, E) of every energy evaluation
        self.lowest_curvature = []         # the smallest eigenvalue of every assembled Hessian

    def vector(self, values):
        v = self.vectors.new(self.n)
        v.FV().NumPy()[:] = values
        return v

    @staticmethod
    def values(v) -> np.ndarray:
        return np.array(v.FV().NumPy())

    # --- the interface of growshell.fem.model.shell_model.ShellModel that the solver calls
    def new_vector(self):
        return self.vectors.new(self.n)

    def hold(self, x):
        self.calls["hold"] += 1

    def set_growth(self, s):
        self.s, self.load_factor = float(s), self.load(float(s))

    def where(self):
        return f"s = {self.s:.4g}, load factor {self.load_factor:.4g}"

    def energy(self, x):
        self.calls["energy"] += 1
        e = float(self._energy(self.values(x), self.load_factor))
        self.evaluated.append((self.values(x), e))
        return e if math.isfinite(e) else math.nan

    def gradient(self, x):
        self.calls["gradient"] += 1
        return self.vector(self._gradient(self.values(x), self.load_factor))

    def assemble_hessian(self, x):
        self.calls["hessian"] += 1
        self.H = np.atleast_2d(self._hessian(self.values(x), self.load_factor))
        self.lowest_curvature.append(float(np.linalg.eigvalsh(self.H).min()))
        self.factored_shift = None

    factored_shift = None

    @property
    def holds_tangent(self):
        return self.factored_shift == 0.0

    def solve(self, g, shift):
        if self.factored_shift != float(shift):
            self.calls["factor"] += 1
        self.factored_shift = float(shift)
        A = self.H + float(shift) * np.eye(self.n)
        if self.singular or abs(np.linalg.det(A)) < 1e-300:
            return None, math.nan
        d = np.linalg.solve(A, -self.values(g)) * (1 + self.rounding)
        return self.vector(d), float(d @ d)

    def mass_norm(self, d):
        return float(np.linalg.norm(self.values(d)))

    def free_norm(self, g):
        return float(np.linalg.norm(self.values(g)))

    def energy_noise(self):
        return 1e-19


# ------------------------------------------------------------------------------- energies
A = np.array([[4.0, 1.0, 0.5], [1.0, 3.0, -0.5], [0.5, -0.5, 2.0]])
X_MIN = np.array([1.0, -2.0, 0.5])


def quadratic(vectors):
    """``E = (x - x*)^T A (x - x*) / 2``, A positive definite: the minimum x*, E = 0."""
    return ToyModel(vectors, lambda x, f: 0.5 * (x - X_MIN) @ A @ (x - X_MIN), lambda x, f: A @ (x - X_MIN),
                    lambda x, f: A, 3)


def rosenbrock(vectors):
    """``E = (1 - x)^2 + 100 (y - x^2)^2``: the minimum (1, 1) at the end of a curved valley,
    the Hessian indefinite off the valley."""
    def energy(p, f):
        x, y = p
        return (1 - x) ** 2 + 100 * (y - x * x) ** 2

    def gradient(p, f):
        x, y = p
        return np.array([-2 * (1 - x) - 400 * x * (y - x * x), 200 * (y - x * x)])

    def hessian(p, f):
        x, y = p
        return np.array([[2 - 400 * (y - 3 * x * x), -400 * x], [-400 * x, 200.0]])

    return ToyModel(vectors, energy, gradient, hessian, 2)


def double_well(vectors, force=0.0, load=lambda s: s):
    """``E = x^4/4 - x^2/2 - F f x`` (1 dof), F = ``force``, f the load factor: wells at x = +-1
    and a maximum at 0 for f = 0; equilibria ``x^3 - x = F f``, the left one ending at the
    limit point ``F f = 2 / sqrt(27)``, x = -1/sqrt(3)."""
    return ToyModel(vectors, lambda x, f: x[0] ** 4 / 4 - x[0] ** 2 / 2 - force * f * x[0],
                    lambda x, f: np.array([x[0] ** 3 - x[0] - force * f]),
                    lambda x, f: np.array([[3 * x[0] ** 2 - 1]]), 1, load=load)


def saddle_valley(vectors):
    """``E = (x^2 - 1)^2 + (y - 1/2)^2``: minima (+-1, 1/2), a saddle (0, 1/2)."""
    return ToyModel(vectors, lambda p, f: (p[0] ** 2 - 1) ** 2 + (p[1] - 0.5) ** 2,
                    lambda p, f: np.array([4 * p[0] ** 3 - 4 * p[0], 2 * (p[1] - 0.5)]),
                    lambda p, f: np.diag([12 * p[0] ** 2 - 4, 2.0]), 2)


def barrier(vectors):
    """``E = x - ln x``, undefined (NaN) for x <= 0: the minimum x = 1, E = 1; from x = 3 the
    full Newton step lands at x = -3."""
    return ToyModel(vectors, lambda x, f: x[0] - math.log(x[0]) if x[0] > 0 else math.nan,
                    lambda x, f: np.array([1 - 1 / x[0]]), lambda x, f: np.array([[1 / x[0] ** 2]]), 1)


def newton(model, start, tol=1e-12, **kwargs):
    x = model.vector(start)
    steps = []
    res = trust_region_newton(model, x, tol, on_iteration=lambda k, c, dE: steps.append((k, c, dE)), **kwargs)
    return res, model.values(x), steps


# ------------------------------------------------------------------------------- Newton
def test_a_quadratic_is_minimised_by_one_newton_step(vectors):
    """One full step reaches x* (ratio 1, shift 0); the second Hessian confirms it (the pure
    Newton correction below tol), with no further factorisation."""
    res, x, steps = newton(quadratic(vectors), [0.0, 0.0, 0.0])
    assert res.converged and res.reason == "converged"
    np.testing.assert_allclose(x, X_MIN, rtol=0, atol=1e-14)
    assert (res.iterations, res.factorizations, res.shift) == (2, 2, 0.0)
    assert res.correction < 1e-12 and res.residual < 1e-13 and abs(res.energy) < 1e-25
    assert steps[0][1] == pytest.approx(np.linalg.norm(X_MIN))  # the whole way in the first step
    assert steps[0][2] == pytest.approx(-0.5 * X_MIN @ A @ X_MIN)  # the energy change: E(x*) - E(0)


def test_a_step_landing_exactly_on_the_minimum_is_converged(vectors):
    """``E = (x - 1)^2 + 2 (y + 1/2)^2`` from 0: the Newton step (1, -1/2) is exact in binary
    arithmetic and lands on the minimum, where the gradient is exactly 0."""
    model = ToyModel(vectors, lambda p, f: (p[0] - 1) ** 2 + 2 * (p[1] + 0.5) ** 2,
                     lambda p, f: np.array([2 * (p[0] - 1), 4 * (p[1] + 0.5)]), lambda p, f: np.diag([2.0, 4.0]), 2,
                     rounding=0.0)
    res, x, _ = newton(model, [0.0, 0.0])
    assert np.array_equal(x, [1.0, -0.5]) and model.free_norm(model.gradient(model.vector(x))) == 0.0
    assert res.converged, res


def test_an_exact_equilibrium_takes_no_iteration(vectors):
    model = quadratic(vectors)
    res, x, steps = newton(model, X_MIN)
    assert res.converged and (res.iterations, res.factorizations) == (0, 0) and not steps
    assert model.calls["hessian"] == 0 and np.array_equal(x, X_MIN)


def test_the_rosenbrock_valley_is_followed_to_its_minimum(vectors):
    """From the classic start (-1.2, 1) along the curved valley to (1, 1): each accepted
    iteration lowers the energy, the last ones converge quadratically."""
    model = rosenbrock(vectors)
    res, x, steps = newton(model, [-1.2, 1.0], tol=1e-8)
    assert res.converged and res.shift == 0.0
    np.testing.assert_allclose(x, [1.0, 1.0], rtol=0, atol=1e-12)  # the last correction < 1e-8: error ~ its square
    assert res.energy < 1e-24 and res.iterations < 40
    assert all(dE < 0 for _, _, dE in steps[:-1])  # the last one: the converged correction, dE ~ round-off
    corrections = [c for _, c, _ in steps]
    assert corrections[-1] < 1e-8 and corrections[-2] < 1e-3 and corrections[-1] < 100 * corrections[-2] ** 2


def test_beside_a_maximum_the_shift_turns_the_step_downhill(vectors):
    """At x = 0.1 the Hessian 3 x^2 - 1 < 0: the pure Newton step points at the maximum x = 0
    (pure Newton iterations converge there); the shifted step goes down into the well x = 1."""
    model = double_well(vectors)
    x = 0.1
    for _ in range(20):  # pure Newton, for contrast
        x -= (x ** 3 - x) / (3 * x ** 2 - 1)
    assert abs(x) < 1e-12
    res, x, steps = newton(model, [0.1])
    assert model.lowest_curvature[0] == pytest.approx(3 * 0.1 ** 2 - 1)
    assert res.converged and x[0] == pytest.approx(1.0, abs=1e-13)
    assert res.factorizations > res.iterations  # the rejected ascent direction cost a factorisation
    assert all(dE < 0 for _, _, dE in steps[:-1])


def test_from_the_ridge_of_a_saddle_to_a_minimum(vectors):
    """At (0.05, 0) the Hessian diag(12 x^2 - 4, 2) is indefinite and Newton's step leads to
    the saddle (0, 1/2); the trust region leaves it along the negative curvature for a minimum."""
    model = saddle_valley(vectors)
    res, x, _ = newton(model, [0.05, 0.0])
    assert res.converged
    np.testing.assert_allclose(np.abs(x), [1.0, 0.5], rtol=0, atol=1e-12)
    assert res.energy < 1e-24 and res.factorizations > res.iterations
    indefinite = [c < 0 for c in model.lowest_curvature]
    assert indefinite[:5] == [True] * 5 and not indefinite[-1]  # escaped the saddle, then pure Newton


def test_a_step_into_the_undefined_region_is_backtracked(vectors):
    """From x = 3 the full step (to x = -3) gives a NaN energy: the step is shortened (alpha 0.3,
    to x = 1.2) and accepted, without a new factorisation; then Newton converges to x = 1."""
    model = barrier(vectors)
    res, x, steps = newton(model, [3.0], tol=1e-8)
    assert res.converged and x[0] == pytest.approx(1.0, abs=1e-13) and res.energy == pytest.approx(1.0)
    nan_at = [p[0] for p, e in model.evaluated if math.isnan(e)]
    assert nan_at == [pytest.approx(-3.0)]
    assert steps[0][1] == pytest.approx(0.3 * 6.0)  # alpha * |d|, d = -g / H = -6
    assert model.evaluated[2][0][0] == pytest.approx(1.2)  # E(3), E(-3), then E(1.2)
    assert res.factorizations == res.iterations


def test_a_non_finite_start_and_a_failing_factorisation_are_reported(vectors):
    res, x, _ = newton(barrier(vectors), [-1.0])
    assert not res.converged and res.reason == "non-finite initial energy" and res.iterations == 0
    assert x[0] == -1.0
    model = quadratic(vectors)
    model.singular = True  # every factorisation fails: the shift grows tenfold up to 1e14
    res, x, _ = newton(model, [0.0, 0.0, 0.0])
    assert not res.converged and res.reason == "singular Hessian" and res.shift > 1e14
    assert res.iterations == 1 and res.factorizations == model.calls["factor"] >= 19
    np.testing.assert_array_equal(x, 0.0)  # no step was taken


B_LINEAR = np.array([1.0, 0.0, -2.0])


def linear_term(vectors):
    """The quadratic with a linear term ``- f b^T x`` (f the load factor): the Hessian A does not
    depend on f, as the augmented Lagrangian's Hessian does not on its multiplier."""
    return ToyModel(vectors, lambda x, f: 0.5 * (x - X_MIN) @ A @ (x - X_MIN) - f * B_LINEAR @ x,
                    lambda x, f: A @ (x - X_MIN) - f * B_LINEAR, lambda x, f: A, 3)


def test_a_chord_start_reuses_the_held_tangent_of_the_same_hessian(vectors):
    """After a solve, the linear term changes a little (f = 1e-14): the chord step with the
    held tangent is the exact correction; below tol it is applied and converges with no
    assembly and no factorisation.  A larger change (f = 1): the chord step is above tol and
    not taken (taken, one assembly would confirm it): Newton starts afresh, one step and one
    more to confirm, as without a held tangent."""
    model = linear_term(vectors)
    res, x, _ = newton(model, [0.0, 0.0, 0.0])
    assert res.converged and model.holds_tangent
    counted = (model.calls["hessian"], model.calls["factor"])
    for f, assemblies in ((1e-14, 0), (1.0, 2)):
        model.set_growth(f)
        xv = model.vector(x)
        res = trust_region_newton(model, xv, 1e-12, chord_start=True)
        assert res.converged and (res.iterations, res.factorizations) == (assemblies, assemblies)
        np.testing.assert_allclose(model.values(xv), X_MIN + f * np.linalg.solve(A, B_LINEAR), rtol=0, atol=1e-14)
        x = model.values(xv)
    assert (model.calls["hessian"], model.calls["factor"]) == (counted[0] + 2, counted[1] + 2)


def test_a_held_tangent_that_does_not_fit_is_replaced(vectors):
    """The tangent held from x = 0.1 (3 x^2 - 1 < 0) gives an ascent direction at x = 1.2: the
    chord step is dropped and Newton starts afresh there, as without the chord start."""
    model = double_well(vectors)
    model.assemble_hessian(model.vector([0.1]))
    model.solve(model.gradient(model.vector([0.1])), 0.0)
    assert model.holds_tangent
    res, x, _ = newton(model, [1.2], chord_start=True)
    fresh, x_fresh, _ = newton(double_well(vectors), [1.2])
    assert res.converged and x[0] == pytest.approx(1.0, abs=1e-13) and x[0] == x_fresh[0]
    assert (res.iterations, res.factorizations) == (fresh.iterations, fresh.factorizations)


def test_solve_state_holds_the_supports_and_counts_into_the_log(vectors):
    model, glog = quadratic(vectors), GrowthLog()
    x = model.vector([0.0, 0.0, 0.0])
    res = solve_state(model, x, 1e-12, 10, 1.0, 1.0, glog=glog)
    assert res.converged and model.calls["hold"] == 1
    assert (glog.newton, glog.factorizations) == (res.iterations, res.factorizations) == (2, 2)
    np.testing.assert_allclose(model.values(x), X_MIN, atol=1e-14)


# ------------------------------------------------------------------------------- load stepping
def control(**kw):
    settings = dict(step_tolerance=1e-10, final_tolerance=1e-12, max_steps=200, max_newton=8, initial_step=0.05,
                    max_step=0.25, min_step=1e-3, predictor_order=1)
    return StepControl(**{**settings, **kw})


UNITS = Scales(shift_unit=1.0, length=1.0)


def test_a_linear_load_path_is_followed_to_the_end(vectors):
    """``E = (x - s x*)^T A (x - s x*) / 2``: the equilibrium s x*.  The secant predictor is
    exact on a straight path, so the steps lengthen to max_step; s ends at 1, the load applied."""
    model = ToyModel(vectors, lambda x, f: 0.5 * (x - f * X_MIN) @ A @ (x - f * X_MIN),
                     lambda x, f: A @ (x - f * X_MIN), lambda x, f: A, 3)
    x = model.vector([0.0, 0.0, 0.0])
    seen = []
    glog = grow(model, x, control(), UNITS, on_step=lambda s, x, its: seen.append((s, model.values(x))))
    np.testing.assert_allclose(model.values(x), X_MIN, atol=1e-13)
    assert model.s == 1.0 and glog.s_history[-1] == 1.0 and glog.cutbacks == glog.snaps == 0
    assert glog.steps == glog.tried == len(seen) and [s for s, _ in seen] == glog.s_history
    for s, state in seen:
        np.testing.assert_allclose(state, s * X_MIN, atol=1e-12)
    steps = np.diff([0.0] + glog.s_history)  # 1.6 times longer after a step of few iterations, up to max_step;
    np.testing.assert_allclose(steps[:5], [0.05, 0.08, 0.128, 0.2048, 0.25])  # the last one takes the rest
    assert len(steps) == 6 and 0.25 < steps[-1] < 1.2 * 0.25
    assert all(its <= 2 for its in glog.its_history[2:])  # predicted exactly: one step and its check


def test_a_snap_through_past_the_limit_point_is_jumped(vectors):
    """The double well under a growing load F s, F = 0.6, from the left well x = -1: the left
    branch ends at s* = 2 / (sqrt(27) F) = 0.6415; beyond it the state must jump to the right
    branch.  Near s* the steps need max_newton iterations and more, are cut back below 1e-3,
    and the jump (4 x 1e-3 in s, up to 4 max_newton iterations) over s* is recorded; the path
    ends on the right branch, every accepted state an equilibrium x^3 - x = F s."""
    F = 0.6
    s_star = 2 / (math.sqrt(27) * F)
    model = double_well(vectors, force=F)
    x = model.vector([-1.0])
    seen = []
    glog = grow(model, x, control(max_newton=4), UNITS,
                on_step=lambda s, x, its: seen.append((s, model.values(x)[0], its)))
    assert glog.snaps == 1 and glog.cutbacks > 0 and model.s == 1.0
    (snap,) = glog.snapped
    assert snap["phase"] == "growth" and snap["from"] < s_star < snap["to"] == pytest.approx(snap["from"] + 4e-3)
    assert snap["load_factor"] == pytest.approx(snap["to"])
    s, x_s, its = (np.array(column) for column in zip(*seen))
    np.testing.assert_allclose(x_s ** 3 - x_s, F * s, atol=1e-9)
    before, after = s <= snap["from"], s >= snap["to"]
    assert np.all(before | after) and before.sum() > 5 and s[after][0] == snap["to"] and s[-1] == 1.0
    assert np.all(x_s[before] < -1 / math.sqrt(3)) and np.all(x_s[after] > 1)
    assert its[after][0] > 4  # the jump took more than max_newton iterations
    right = max(r.real for r in np.roots([1.0, 0.0, -1.0, -F]) if abs(r.imag) < 1e-12)
    assert model.values(x)[0] == pytest.approx(right, abs=1e-12)


def test_a_path_that_cannot_finish_names_where_it_stopped(vectors):
    model = double_well(vectors, force=0.6)
    x = model.vector([-1.0])
    with pytest.raises(ConvergenceError, match=r"^growth did not finish within max_steps = 3 load steps: "
                                               r"reached s = 0\.\d+, load factor 0\.\d+"):
        grow(model, x, control(max_steps=3), UNITS)
