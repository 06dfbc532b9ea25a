"""Trust-region Newton and adaptive load stepping for the growth problem.

Newton's method with a mass-matrix shift, ``(K + lambda M) d = -g``: a step is accepted on
the ratio of the actual to the predicted energy decrease, non-finite energies are
rejected, ``lambda`` adapts to the ratio and is floored to exactly 0, so that the last
iterations are pure Newton steps and convergence is judged on the pure Newton correction.
The growth is applied in load steps ``G_s = I + s (G - I)`` with a secant predictor,
adaptive step sizes and cut-backs.  For the mixed formulation the pressure is a true
unknown, found by an augmented Lagrangian (proximal point) outer iteration: the inner
problems carry the proximal term ``-(p - p_k)^2 / (2 rho)``, which vanishes on convergence;
the multiplier update leaves the Hessian as it was, so once an inner problem has converged at
its first correction the next one starts with a chord step of the held factor.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from growshell.errors import ConvergenceError

__all__ = ["NewtonResult", "trust_region_newton", "forcing_term", "FORCING_MAX", "FORCING_FINAL", "solve_state", "grow", "thickness_continuation", "GrowthLog",
           "Scales"]

log = logging.getLogger(__name__)

#: The loosest relative residual of an inexact Newton step (the first steps of a solve).  Thin
#: shells want it tight: their bending modes carry little of the (preconditioned) residual, and a
#: loose solve leaves them out (the uniform growth of a cylinder, 4 x 2 x 1 hexahedra of order 3,
#: nu = 0.3: 55 Newton steps at 0.1, 36 at 1e-2, 26 at 1e-3, 9 at 1e-4, 11 at 1e-6; direct 11).
FORCING_MAX = 1e-4
#: The relative residual of the steps whose correction decides convergence: the correction
#: of a step solved to it is the pure Newton correction to about this fraction.
FORCING_FINAL = 1e-6


def forcing_term(gnorm: float, gnorm0: float) -> float:
    """The relative residual an iterative solve of a Newton step is asked for (an inexact
    Newton method, Eisenstat-Walker style): ``min(FORCING_MAX, sqrt(|g| / |g_0|))`` with
    ``|g_0|`` the gradient norm where the solve started, floored at :data:`FORCING_FINAL`
    (superlinear convergence: the tolerance falls with the residual)."""
    if not (gnorm0 > 0 and math.isfinite(gnorm)):
        return FORCING_MAX
    return max(FORCING_FINAL, min(FORCING_MAX, math.sqrt(gnorm / gnorm0)))


@dataclass
class NewtonResult:
    converged: bool
    iterations: int           # Hessian assemblies
    factorizations: int
    energy: float
    correction: float         # last pure Newton correction (RMS, relative)
    residual: float           # gradient norm on the free dofs
    shift: float              # final trust-region shift (0 on convergence)
    reason: str = ""
    chord_steps: int = 0      # converged steps of a held tangent (not assembled, not factorised)


def _backtrack(model, x, d, trial, E, gd, dKd, gnorm, eps_floor):
    """Backtracking along the Newton direction ``d`` from ``x``: up to four trials
    ``trial = x + alpha d``, accepted on the ratio of the actual to the predicted energy
    decrease (> 0.1), or, where the decrease is at the level of the energy's rounding errors,
    on a smaller residual.  Returns ``(accepted, alpha, ratio, energy, gradient or None)``."""
    alpha, ratio, Et, gt = 1.0, -math.inf, math.nan, None
    for _ in range(4):
        trial.data = x + alpha * d
        Et = model.energy(trial)
        if not math.isfinite(Et):
            alpha *= 0.3
            continue
        pred = -(alpha * gd + 0.5 * alpha * alpha * dKd)
        ared = E - Et
        eps = 1e-13 * max(abs(E), abs(Et)) + eps_floor
        if pred <= 100 * eps:
            gt = model.gradient(trial)
            ratio = 1.0 if (model.free_norm(gt) < gnorm or ared >= -eps) else -1.0
        else:
            gt = None
            ratio = ared / pred
        log.debug("  alpha %.2f pred %.3e ared %.3e ratio %.3f", alpha, pred, ared, ratio)
        if ratio > 0.1:
            return True, alpha, ratio, Et, gt
        if ratio < -50 or alpha < 0.2:
            break
        alpha *= 0.5
    return False, alpha, ratio, Et, gt


def _shift_after_accepted(shift: float, alpha: float, ratio: float, floor: float) -> float:
    """The trust-region shift after an accepted step: raised after a backtracked or poorly
    predicted one, lowered after a well predicted one; below ``floor`` exactly 0."""
    if alpha < 1.0 or ratio < 0.25:
        shift = max(2 * shift, floor)
    elif ratio > 0.9:
        shift = shift / 10
    elif ratio > 0.75:
        shift = shift / 4
    return 0.0 if 0 < shift < floor else shift


def _shift_after_rejected(shift: float, gd: float, dDd: float, ratio: float, floor: float, unit: float) -> float:
    """The trust-region shift after a rejected step: one that would shorten it several times."""
    stiff = -gd / dDd if dDd > 0 else unit
    return max(8 * shift, stiff * (1.0 if ratio > -1 else 4.0), floor)


def _converged(model, x, d, E, step_rms, its, facts, on_iteration, chord_steps=0) -> NewtonResult:
    """Apply the pure Newton correction ``d`` (RMS ``step_rms`` below tol) and report convergence."""
    x.data += d
    Et = model.energy(x)
    g = model.gradient(x)
    if on_iteration is not None:
        on_iteration(its + chord_steps, step_rms, Et - E if math.isfinite(Et) else None)
    return NewtonResult(True, its, facts, Et if math.isfinite(Et) else E, step_rms, model.free_norm(g), 0.0,
                        "converged", chord_steps=chord_steps)


def _chord_step(model, x, g, E, tol, length, on_iteration) -> NewtonResult | None:
    """The chord step of :func:`trust_region_newton`'s ``chord_start``: the correction of the held
    tangent (an iterative solve to :data:`FORCING_FINAL`), applied where it is a descent below
    ``tol`` (converged, no assembly, no factorisation); None where it is not taken (``x`` as it was)."""
    d, _ = model.solve(g, 0.0, rtol=FORCING_FINAL) if getattr(model, "inexact", False) else model.solve(g, 0.0)
    if d is None:
        return None
    gd = float(model.ngs.InnerProduct(g, d))
    step_rms = model.mass_norm(d) / length
    log.debug(" chord step: %.2e", step_rms)
    if not (math.isfinite(gd) and gd < 0 and step_rms < tol):
        return None
    return _converged(model, x, d, E, step_rms, 0, 0, on_iteration, chord_steps=1)


def trust_region_newton(model, x, tol: float, maxit: int = 40, shift0: float = 0.0,
                        shift_unit: float = 1.0, length: float = 1.0, on_iteration=None,
                        chord_start: bool = False) -> NewtonResult:
    """Minimise the model's energy from ``x`` (updated in place).

    Parameters
    ----------
    tol : float
        Converged when a pure Newton correction (shift 0) has RMS below ``tol * length``;
        that correction is applied.
    shift_unit : float
        Scale of the shift ``lambda`` (stiffness per mass, e.g. ``mu / L^2``).
    on_iteration : callable, optional
        ``on_iteration(k, correction, energy_change)`` after each accepted iteration (``k``
        Newton steps so far: Hessian assemblies and chord steps; ``correction`` the RMS step
        over ``length``).
    chord_start : bool
        The tangent the model holds (:attr:`ShellModel.holds_tangent`) is that of a state
        next to ``x`` with the same Hessian (the outer iterations of the augmented
        Lagrangian change only the linear term of the energy): the first step is a chord
        step with it, neither assembled nor factorised (nor counted).  Its correction stands
        for the pure Newton correction: below ``tol`` it is applied and converges; else it is
        not taken and Newton starts afresh at ``x``.  (A step of a stale tangent is not taken
        as an ordinary step: in a shell with a soft mode, such as the apple's closing neck, its
        error along that mode costs many Newton iterations to take back.)

    Notes
    -----
    A rejected full step is first backtracked along the same direction (energy
    evaluations are cheap, factorisations are not); only if that fails is the shift
    raised and the system refactored.  Where the predicted decrease is at the level of the
    rounding errors of the energy, a step is accepted when it lowers the residual norm.

    A model with ``inexact = True`` (the iterative linear solver) is asked for each step to
    the relative residual :func:`forcing_term`; a pure Newton correction that would decide
    convergence is solved again to :data:`FORCING_FINAL` first, so the convergence test reads
    the same correction as with the direct solver.
    """
    ngs = model.ngs
    E = model.energy(x)
    if not math.isfinite(E):
        return NewtonResult(False, 0, 0, E, math.inf, math.inf, shift0, "non-finite initial energy")
    g = model.gradient(x)
    gnorm = model.free_norm(g)
    if gnorm == 0.0:       # an exact equilibrium (e.g. no growth and no load yet): nothing to do
        return NewtonResult(True, 0, 0, E, 0.0, 0.0, 0.0, "converged")
    floor = 1e-7 * shift_unit
    shift = shift0 if shift0 >= floor else 0.0
    if chord_start and shift == 0.0 and model.holds_tangent:
        res = _chord_step(model, x, g, E, tol, length, on_iteration)
        if res is not None:
            return res
    its = facts = 0
    corr = math.inf
    trial = model.new_vector()
    assembled = False
    eps_floor = model.energy_noise()
    newton_failed_here = False
    inexact = bool(getattr(model, "inexact", False))
    gnorm0, tight = gnorm, False
    while its < maxit and facts < 4 * maxit:
        if not assembled:
            model.assemble_hessian(x)
            its += 1
            assembled = True
            newton_failed_here = False
        if inexact:
            eta = FORCING_FINAL if tight else forcing_term(gnorm, gnorm0)
            d, dDd = model.solve(g, shift, rtol=eta)
        else:
            d, dDd = model.solve(g, shift)
        facts += 1
        if d is None:
            shift = max(10 * shift, 1e-4 * shift_unit)
            if shift > 1e14 * shift_unit:
                return NewtonResult(False, its, facts, E, corr, gnorm, shift, "singular Hessian")
            continue
        gd = float(ngs.InnerProduct(g, d))
        if not math.isfinite(gd) or gd >= 0:  # not a descent direction: Hessian indefinite
            stiff = abs(gd) / dDd if dDd > 0 and math.isfinite(gd) else shift_unit
            shift = max(10 * shift, 2 * stiff, 1e-4 * shift_unit)
            if shift > 1e14 * shift_unit:
                return NewtonResult(False, its, facts, E, corr, gnorm, shift, "no descent direction")
            continue
        step_rms = model.mass_norm(d) / length
        log.debug(" Newton %d: shift %.2e (unit %.2e), step %.2e", its, shift, shift_unit, step_rms)
        if shift == 0.0:
            if inexact and not tight and step_rms < 10 * tol and eta > FORCING_FINAL:
                tight = True   # this correction may decide convergence: solve it accurately
                continue
            corr = step_rms
            if step_rms < tol:
                return _converged(model, x, d, E, step_rms, its, facts, on_iteration)
        elif step_rms < 10 * tol and shift < 1e-2 * shift_unit and not newton_failed_here:
            shift = 0.0  # close to the solution: the next steps are pure Newton steps
            continue
        dKd = -gd - shift * dDd  # d^T H d
        accepted, alpha, ratio, Et, gt = _backtrack(model, x, d, trial, E, gd, dKd, gnorm, eps_floor)
        if accepted:
            x.data = trial
            if on_iteration is not None:
                on_iteration(its, alpha * step_rms, Et - E)
            E = Et
            g = gt if gt is not None else model.gradient(x)
            gnorm = model.free_norm(g)
            if gnorm == 0.0:   # the step landed exactly on the equilibrium: the next step would be 0
                return NewtonResult(True, its, facts, E, alpha * step_rms, 0.0, shift, "converged")
            assembled = tight = False
            shift = _shift_after_accepted(shift, alpha, ratio, floor)
        else:
            if shift == 0.0:
                newton_failed_here = True
            shift = _shift_after_rejected(shift, gd, dDd, ratio, floor, shift_unit)
            if shift > 1e14 * shift_unit:
                return NewtonResult(False, its, facts, E, corr, gnorm, shift, "trust region collapsed")
    return NewtonResult(False, its, facts, E, corr, gnorm, shift,
                        "too many iterations" if its >= maxit else "too many factorisations")


@dataclass
class GrowthLog:
    """Counters of a growth path."""

    steps: int = 0                 # accepted load steps
    tried: int = 0                 # tried load steps (cut-backs included)
    cutbacks: int = 0
    newton: int = 0                # Hessian assemblies
    factorizations: int = 0
    outer: int = 0                 # augmented-Lagrangian multiplier updates
    snaps: int = 0                 # jumps over limit points
    snapped: list = field(default_factory=list)  # where: (from, to) of the path parameter, load factor
    s_history: list = field(default_factory=list)
    its_history: list = field(default_factory=list)


def solve_state(model, x, tol: float, maxit: int, shift_unit: float, length: float,
                rho: float | None = None, outer_max: int = 60, glog: GrowthLog | None = None,
                on_iteration=None) -> NewtonResult:
    """Solve the current load step: Newton for the displacement formulation; for the mixed
    one the augmented-Lagrangian loop (inner Newton, multiplier update) until the
    multipliers stop changing, then a last solve without the proximal term where possible.
    The held dofs of ``x`` are first put where the supports hold them (:meth:`ShellModel.hold`)."""
    model.hold(x)
    if model.Q is None or (rho is None and model.lam_value is not None):
        if model.Q is not None:
            model.set_material(model.lam_value, None)  # p = lam * Pi ln J: a plain minimisation
        res = trust_region_newton(model, x, tol, maxit, 0.0, shift_unit, length, on_iteration)
        if glog is not None:
            glog.newton += res.iterations
            glog.factorizations += res.factorizations
        return res
    total_its = total_f = chords = 0
    res = None
    model.set_material(model.lam_value, rho)
    model.set_multiplier(x)
    mu = model.p_mu.Get()
    pscale = mu * math.sqrt(model.volume)
    inner_tol = max(tol, 1e-5)
    # the iterations of the inner solves, counted over all of them
    counted = None if on_iteration is None else (lambda k, c, dE: on_iteration(total_its + chords + k, c, dE))
    for k in range(outer_max):
        # the tangent held from the last inner solve serves the next one only where that solve
        # converged at its first correction (the linear regime: the state moved less than tol since)
        res = trust_region_newton(model, x, inner_tol, maxit, 0.0, shift_unit, length, counted,
                                  chord_start=res is not None and res.iterations <= 1)
        total_its += res.iterations
        total_f += res.factorizations
        chords += res.chord_steps
        if glog is not None:
            glog.newton += res.iterations
            glog.factorizations += res.factorizations
            glog.outer += 1
        if not res.converged:
            res.iterations, res.factorizations, res.chord_steps = total_its, total_f, chords
            return res
        # multiplier change ||p* - p_k|| (weighted by det M)
        dp = x.CreateVector(copy=True)
        xp = dp[model.prange]
        xp.data -= model.gf_pk.vec
        change = math.sqrt(max(0.0, model.ngs.InnerProduct(xp, model.pressure_mass()[0] * xp))) / pscale
        log.debug(" AL outer %d: multiplier change %.3e (inner its %d)", k, change, res.iterations)
        model.set_multiplier(x)
        if change < tol and res.correction < tol:
            break
        inner_tol = max(tol, min(1e-5, 0.1 * change))
    else:
        res.converged = False
        res.reason = "augmented Lagrangian did not converge"
    res.iterations, res.factorizations, res.chord_steps = total_its, total_f, chords
    return res


@dataclass(frozen=True)
class Scales:
    """Units of a Newton solve: ``shift_unit`` of the trust-region shift (stiffness per
    mass, ``mu / L^2``) and ``length`` (the target's bounding-box diagonal) of the correction."""

    shift_unit: float
    length: float


def _predict(x, s_try, history, x_prev, step, ds_prev, order: int) -> None:
    """Move ``x`` to the predicted state at ``s_try``: quadratic extrapolation through the last
    three states (order 2), secant through the last two (order 1), or none (order 0)."""
    if len(history) >= 3 and order >= 2:
        (s0, v0), (s1, v1), (s2, v2) = history[-3:]
        c0 = (s_try - s1) * (s_try - s2) / ((s0 - s1) * (s0 - s2))
        c1 = (s_try - s0) * (s_try - s2) / ((s1 - s0) * (s1 - s2))
        c2 = (s_try - s0) * (s_try - s1) / ((s2 - s0) * (s2 - s1))
        x.data = c0 * v0 + c1 * v1
        x.data += c2 * v2
    elif x_prev is not None and order >= 1:
        x.data += (step / ds_prev) * (x - x_prev)


def _next_step(step: float, iterations: int, max_step: float) -> float:
    """The next load step after a converged one: longer after few Newton iterations."""
    if iterations <= 5:
        return min(max_step, 1.6 * step)
    if iterations <= 9:
        return min(max_step, step)
    return 0.6 * step


def _snap_through(model, x, s, control, scales, rho, glog, x_save, phase, parameter):
    """Jump over a likely limit point from ``s`` with two large steps; the reached ``s`` or None."""
    snap = max(control.min_step, 1e-3)
    res = None
    for jump in (4 * snap, 16 * snap):
        s_jump = min(1.0, s + jump)
        parameter(s_jump)
        glog.tried += 1
        res = solve_state(model, x, control.final_tolerance if s_jump >= 1.0 else control.step_tolerance,
                          4 * control.max_newton, scales.shift_unit, scales.length, rho, glog=glog)
        if res.converged:
            log.info("%s: snapped through from s = %.4f to %.4f (%d its)", phase, s, s_jump, res.iterations)
            glog.steps += 1
            glog.snaps += 1
            glog.snapped.append({"phase": phase, "from": s, "to": s_jump, "load_factor": model.load_factor})
            glog.s_history.append(s_jump)
            glog.its_history.append(res.iterations)
            return s_jump, res
        glog.cutbacks += 1
        x.data = x_save
    return None, res


def grow(model, x, control, scales: Scales, *, rho=None, glog: GrowthLog | None = None,
         phase: str = "growth", on_step=None, predictor=None, parameter=None) -> GrowthLog:
    """Follow the growth path ``s = 0 -> 1`` from the equilibrium ``x`` (in place) with the
    model's material; ``rho``: augmented-Lagrangian penalty of the mixed formulation.

    Load steps ``G_s = I + s (G - I)`` with a predictor (:func:`_predict`), adaptive step
    sizes, cut-backs and jumps over limit points.  ``on_step(s, x, newton)`` after each
    accepted step.  ``predictor(x, s, s_try)``, where given, moves ``x`` from the state at
    ``s`` to the predicted state at ``s_try`` (a designed history's next stress-free shape)
    and returns True; False falls back to the extrapolation.  ``parameter(s)`` sets the path
    parameter (default :meth:`ShellModel.set_growth`; the load ramp sets the load factor).

    Raises
    ------
    ConvergenceError
        When a load step cannot be solved even with the smallest step size, or
        ``control.max_steps`` load steps have been tried.
    """
    glog = glog or GrowthLog()
    parameter = parameter or model.set_growth
    s, ds = 0.0, control.initial_step
    x_prev = ds_prev = last = snapped_at = None
    x_save = model.new_vector()
    history = [(s, x.CreateVector(copy=True))]
    while s < 1.0 - 1e-14:
        if glog.tried >= control.max_steps:
            raise ConvergenceError(
                f"{phase} did not finish within max_steps = {control.max_steps} load steps: reached {model.where()}"
                + (f", last residual {last.residual:.3e}" if last else ""))
        s_try = min(1.0, s + ds)
        if 1.0 - s_try < 0.2 * ds:
            s_try = 1.0
        step = s_try - s
        x_save.data = x
        if predictor is None or not predictor(x, s, s_try):
            _predict(x, s_try, history, x_prev, step, ds_prev, control.predictor_order)
        parameter(s_try)
        glog.tried += 1
        tol = control.final_tolerance if s_try >= 1.0 else control.step_tolerance
        res = solve_state(model, x, tol, control.max_newton, scales.shift_unit, scales.length, rho, glog=glog)
        if not res.converged and x_prev is not None:
            x.data = x_save  # retry without the predictor
            res2 = solve_state(model, x, tol, control.max_newton, scales.shift_unit, scales.length, rho, glog=glog)
            if res2.converged:
                res = res2
        last = res
        if res.converged:
            log.debug("%s: s = %.4f (ds %.4f) converged, %d its, correction %.1e", phase, s_try, step,
                      res.iterations, res.correction)
            glog.steps += 1
            glog.s_history.append(s_try)
            glog.its_history.append(res.iterations)
            x_prev = x_save.CreateVector(copy=True)
            ds_prev, s = step, s_try
            history = (history + [(s, x.CreateVector(copy=True))])[-3:]
            if on_step is not None:
                on_step(s, x, res.iterations)
            ds = _next_step(step, res.iterations, control.max_step)
            continue
        log.debug("%s: s = %.4f (ds %.4f) failed (%s, %d its): cutting back", phase, s_try, step, res.reason,
                  res.iterations)
        glog.cutbacks += 1
        x.data = x_save
        ds = 0.5 * step
        if ds < max(control.min_step, 1e-3) and snapped_at != s:
            # tiny steps keep failing: a limit point of the branch (snap-through) is likely
            snapped_at = s
            s_jump, res = _snap_through(model, x, s, control, scales, rho, glog, x_save, phase, parameter)
            if s_jump is None:
                parameter(s)
                raise ConvergenceError(f"{phase} step failed at s = {s_try:.4g} (reached {model.where()}; "
                                       f"no snap-through found): {res.reason}, residual {res.residual:.3e}")
            s, x_prev, ds = s_jump, None, control.initial_step
            history = [(s, x.CreateVector(copy=True))]
            if on_step is not None:
                on_step(s, x, res.iterations)
            continue
        if ds < control.min_step:
            parameter(s)
            raise ConvergenceError(
                f"{phase} step failed at s = {s_try:.4g} (reached {model.where()}, step {step:.2e}): "
                f"{res.reason}, residual {res.residual:.3e}")
    parameter(1.0)
    return glog


def thickness_continuation(model, x, control, scales: Scales, *, glog: GrowthLog | None = None,
                           progress=None) -> GrowthLog:
    """Bring a state solved with thickness factor c > 1 down to c = 1 (the real shell).

    Steps ``c -> c / r`` (``r`` adaptive), each mapped by :meth:`ShellModel.rescale_state`
    and re-solved at full growth (``control.max_newton`` iterations, ``final_tolerance`` at
    c = 1, ``step_tolerance`` before).
    """
    glog = glog or GrowthLog()
    c = model.thickness_factor
    r = 2.5
    saved = model.new_vector()
    while c > 1.0:
        c_next = max(1.0, c / r)
        if c_next < 1.0 + 0.1 * (c - 1.0):
            c_next = 1.0
        saved.data = x
        model.rescale_state(c_next)
        glog.tried += 1
        tol = control.final_tolerance if c_next == 1.0 else control.step_tolerance
        res = solve_state(model, x, tol, control.max_newton, scales.shift_unit, scales.length, None, glog=glog)
        if res.converged:
            log.debug("thickness: factor %.3g -> %.3g converged, %d its", c, c_next, res.iterations)
            glog.steps += 1
            glog.its_history.append(res.iterations)
            c = c_next
            r = min(2 * r, 8.0)
            if progress is not None:
                progress(1.0, {"phase": "thickness", "step": glog.steps, "newton": res.iterations,
                               "value": c})
        else:
            log.debug("thickness: factor %.3g -> %.3g failed (%s): smaller step", c, c_next, res.reason)
            glog.cutbacks += 1
            x.data = saved
            model.set_thickness_factor(c)
            r = math.sqrt(r)
            if r < 1.02:
                raise ConvergenceError(f"thickness continuation failed at factor {c:.3g} "
                                       f"(at s = 1): {res.reason}, residual {res.residual:.3e}")
    return glog
