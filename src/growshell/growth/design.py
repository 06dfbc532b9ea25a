"""From a case to a checked growth design: :func:`design` and :class:`GrowthDesign`.

The scheme of the paper's section 3.3: sample the reference ``s`` and the target ``x`` on a
grid over Omega_r, check that both are regular and that the reference is an orthogonal net
of curvature lines, then

- special case (the target has F = M = 0): the closed form ``Eq:GT1``;
- general case (F != 0 or M != 0, or a ``[change_of_variables]`` table): curvature-line
  coordinates eta, the intermediate surface S_i and ``Eq:GT2`` (:mod:`growshell.growth.general`);

and run the built-in checks (:mod:`growshell.growth.checks`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy

from growshell.case import Case
from growshell.errors import GrowshellError, NotCurvatureLineNetError, ShellTooThickError
from growshell.geometry import ParametricSurface, SurfaceSample
from growshell.geometry.validation import (
    check_curvature_line_net,
    check_regular,
    check_thickness,
    curvature_line_defect,
)
from growshell.growth import checks
from growshell.growth.special import (
    GrowthFunctions,
    Z,
    growth_functions,
    growth_tensor_special,
    growth_tensor_special_symbolic,
)
from growshell.tolerances import TOL

# share of a closed shell turned inside out above which the design warns (checks.inside_out_fraction),
# and above which it advises reversing the target's orientation (the shell turned over as a whole)
INSIDE_OUT_WARNING = 0.05
INSIDE_OUT_WHOLE = 0.9

__all__ = ["GrowthDesign", "design", "SelfCheckError"]

log = logging.getLogger(__name__)


class SelfCheckError(GrowshellError):
    """A built-in check of a finished design exceeds its tolerance."""


@dataclass(frozen=True)
class GrowthDesign:
    """A growth tensor field on a grid over Omega_r, with its checks.

    Attributes
    ----------
    case : Case
    scheme : str
        ``"special"`` (``Eq:GT1``) or ``"general"`` (``Eq:GT2``).
    theta1 : ndarray, shape (n1,)
    theta2 : ndarray, shape (n2,)
        Grid vectors, domain edges included; grid arrays use ``indexing="ij"``.
    G0, G1 : ndarray, shape (n1, n2, 3, 3)
        ``G(theta, Z) = G0 + Z G1 + O(Z^2)`` in Cartesian components, first index the row.
    fields : dict of str to ndarray (n1, n2)
        Extra per-point fields: ``lambda1_0, lambda1_1, lambda2_0, lambda2_1`` (special
        case), ``eta1, eta2`` (general case).
    surfaces : dict of str to ndarray (n1, n2, 3)
        Sampled base surfaces: ``reference``, ``target`` (and ``intermediate``).
    checks : dict
        Residuals of the self-checks and validity margins (JSON-ready).
    timings : dict of str to float
        Seconds per phase.
    functions : GrowthFunctions or None
        Symbolic growth functions (special case).
    """

    case: Case
    scheme: str
    theta1: np.ndarray
    theta2: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    fields: dict
    surfaces: dict
    checks: dict
    timings: dict
    reference: ParametricSurface
    target: ParametricSurface
    functions: GrowthFunctions | None = None
    extra: dict = field(default_factory=dict)

    @property
    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """``(theta1, theta2)`` grid arrays, each (n1, n2)."""
        return tuple(np.meshgrid(self.theta1, self.theta2, indexing="ij"))

    @cached_property
    def symbolic_tensors(self) -> tuple[sympy.Matrix, sympy.Matrix] | None:
        """Symbolic Cartesian ``(G0, G1)`` in theta1, theta2, or None when numeric."""
        if self.functions is not None:
            return growth_tensor_special_symbolic(self.reference, self.functions)
        return self.extra.get("symbolic_tensors")

    @property
    def G0_symbolic(self) -> sympy.Matrix | None:
        return None if self.symbolic_tensors is None else self.symbolic_tensors[0]

    @property
    def G1_symbolic(self) -> sympy.Matrix | None:
        return None if self.symbolic_tensors is None else self.symbolic_tensors[1]

    def G_at(self, Zvalue: float) -> np.ndarray:
        """``G0 + Z G1`` on the grid, shape (n1, n2, 3, 3)."""
        return self.G0 + Zvalue * self.G1

    @property
    def passed(self) -> bool:
        """Whether every self-check is within its tolerance."""
        return all(c.get("passed", True) for c in self.checks.values() if isinstance(c, dict))


def sample_surfaces(case: Case, grid: tuple[int, int]):
    """Sample reference and target on the grid and run the geometric validity checks.

    Returns ``(theta1, theta2, reference, target, ref_sample, tgt_sample, poles)`` where
    ``poles`` (n1, n2) marks pole lines of the target (see :func:`check_regular`).
    """
    n1, n2 = grid
    (a1, b1), (a2, b2) = case.domain.theta1, case.domain.theta2
    theta1, theta2 = np.linspace(a1, b1, n1), np.linspace(a2, b2, n2)
    T1, T2 = np.meshgrid(theta1, theta2, indexing="ij")
    reference = ParametricSurface(case.reference)
    target = ParametricSurface(case.target)
    ref, tgt = reference.evaluate(T1, T2), target.evaluate(T1, T2)
    check_regular(ref, "reference.position")
    poles = check_regular(tgt, "target.position", allow_poles=True)
    check_curvature_line_net(ref, "reference.position")
    E_r, _, G_r = ref.first_fundamental_form
    L_r, _, N_r = ref.second_fundamental_form
    check_thickness(L_r / E_r, N_r / G_r, case.thickness, "reference", ref)
    return theta1, theta2, reference, target, ref, tgt, poles


def _is_special(target_sample: SurfaceSample) -> tuple[bool, dict[str, float]]:
    f_defect, m_defect = curvature_line_defect(target_sample)
    info = {"max_F_relative": f_defect, "max_M_relative": m_defect}
    return (f_defect <= TOL.curvature_line and m_defect <= TOL.curvature_line), info


def design(case: Case, grid: tuple[int, int] = (101, 101)) -> GrowthDesign:
    """Design the stress-free growth tensor of ``case`` on an ``n1 x n2`` grid.

    Errors name the case file: a :class:`GrowshellError` raised while designing gets the
    prefix ``"{case.source}: "`` unless it has it already.

    Raises
    ------
    GrowshellError
        For singular surfaces, a reference that is not a curvature-line net, a shell too
        thick for its curvature, non-positive growth stretches, umbilic points, a wrong
        change of variables, or a failed self-check.
    """
    try:
        return _design(case, grid)
    except GrowshellError as error:
        if str(error).startswith(f"{case.source}: "):
            raise
        raise type(error)(f"{case.source}: {error}") from None


def _design(case: Case, grid: tuple[int, int]) -> GrowthDesign:
    if min(grid) < 2:
        raise GrowshellError(f"--grid: expected at least 2 x 2 points, found {grid[0]} x {grid[1]}")
    timings: dict[str, float] = {}
    start = time.perf_counter()
    theta1, theta2, reference, target, ref, tgt, poles = sample_surfaces(case, grid)
    timings["geometry"] = time.perf_counter() - start
    special, net_info = _is_special(tgt)
    log.info("%s: surfaces valid; %s", case.name, "closed form Eq:GT1" if special and case.change_of_variables is None
             else "general case Eq:GT2 (change of variables to curvature-line coordinates)")
    if case.change_of_variables is not None or not special:
        return _design_general(case, grid, timings, net_info,
                               samples=(theta1, theta2, reference, target, ref, tgt, poles))
    regular = ~poles

    start = time.perf_counter()
    samples = (ref.theta1, ref.theta2)
    functions = growth_functions(reference, target, samples)
    timings["symbolic"] = time.perf_counter() - start
    start = time.perf_counter()
    step = 1e-6 * max(theta1[-1] - theta1[0], theta2[-1] - theta2[0])
    values = functions.evaluate(*samples, step=step)
    G0, G1 = growth_tensor_special(ref, values)
    timings["numeric"] = time.perf_counter() - start

    start = time.perf_counter()
    smallest = checks.growth_positivity(values, case.thickness, regular)
    if not smallest > 0:
        raise ShellTooThickError(
            f"shell.thickness: the growth stretch lambda_alpha_0 + Z lambda_alpha_1 reaches {smallest:.3g} <= 0 "
            f"for Z in [0, {case.thickness:g}]: the shell is too thick for the target's curvature"
        )
    metric = checks.metric_check(ref, tgt, G0, G1, regular)
    stress = checks.stress_free_check(ref, tgt, values, regular)
    timings["checks"] = time.perf_counter() - start
    result_checks = {
        "target_net": {**net_info, "curvature_lines": True},
        "metric": _verdict({"order0": metric["order0"], "order1": metric["order1"]}),
        "stress_free": _verdict({"C0_minus_I": stress["c0"], "C1": stress["c1"]}),
        "validity": {"min_growth_stretch": smallest, **_margins(ref, tgt, case.thickness, regular)},
    }
    warnings = _warnings(result_checks["validity"], theta1, theta2, poles)
    if warnings:
        result_checks["warnings"] = warnings
        for w in warnings:
            log.warning("%s: %s", case.name, w)
    fields = {name: values[name] for name in ("lambda1_0", "lambda1_1", "lambda2_0", "lambda2_1")}
    result = GrowthDesign(
        case=case, scheme="special", theta1=theta1, theta2=theta2, G0=G0, G1=G1,
        fields=fields, surfaces={"reference": ref.r, "target": tgt.r}, checks=result_checks,
        timings=timings, reference=reference, target=target, functions=functions,
        extra={"metric_field": metric["field"]},
    )
    _require_passed(result)
    return result


def _verdict(residuals: dict[str, float]) -> dict:
    return {**residuals, "tolerance": TOL.self_check,
            "passed": bool(all(v <= TOL.self_check for v in residuals.values()))}


def _margins(ref: SurfaceSample, tgt: SurfaceSample, thickness: float,
             regular: np.ndarray) -> dict[str, float | None]:
    E_r, _, G_r = ref.first_fundamental_form
    L_r, _, N_r = ref.second_fundamental_form
    k1, k2 = tgt.principal_curvatures
    target_factor = np.minimum(1 - thickness * k1, 1 - thickness * k2)[regular]
    return {
        "min_regularity_reference": float(ref.regularity.min()),
        "min_regularity_target": float(tgt.regularity[regular].min()),
        "min_thickness_factor_reference": float(
            np.min(np.minimum(1 - thickness * L_r / E_r, 1 - thickness * N_r / G_r))),
        "min_thickness_factor_target": float(target_factor.min()),
        "inside_out_fraction": checks.inside_out_fraction(ref, tgt, regular),
    }


def _warnings(validity: dict, theta1, theta2, poles: np.ndarray) -> list[str]:
    """Conditions worth a user's attention that do not invalidate the design."""
    out = []
    lines2 = theta2[np.all(poles, axis=0)]
    lines1 = theta1[np.all(poles, axis=1)]
    for name, lines in (("theta2", lines2), ("theta1", lines1)):
        if lines.size:
            out.append(f"target has a pole (a coordinate line collapsed to a point) at {name} = "
                       + ", ".join(f"{v:.6g}" for v in lines)
                       + "; the growth degenerates there (lambda = 0) and the checks skip it")
    if validity["min_thickness_factor_target"] <= 0:
        out.append("the target shell x + Z n_t folds over itself within Z <= 2h "
                   f"(min 1 - kappa_t Z = {validity['min_thickness_factor_target']:.3g}): "
                   "the target is more curved than the shell is thin somewhere")
    flipped = validity.get("inside_out_fraction")
    if flipped is not None and flipped > INSIDE_OUT_WARNING:
        text = (f"target.position: the target's normal x,1 x x,2 points to the other side of its theta1-loops "
                f"than the reference's on {100 * flipped:.0f}% of the surface: there the designed shell is the "
                "reference turned inside out. Growth from the reference keeps the shell's side and may reach "
                "another surface with the same metric instead")
        if flipped > INSIDE_OUT_WHOLE:
            text += (" (for a target turned over as a whole: its mirror image); reversing the target's orientation "
                     "(e.g. theta1 -> -theta1) puts the shell on the reference's side")
        out.append(text)
    return out


def _require_passed(result: GrowthDesign) -> None:
    for name, check in result.checks.items():
        if isinstance(check, dict) and not check.get("passed", True):
            worst = {k: v for k, v in check.items() if isinstance(v, float)}
            raise SelfCheckError(
                f"self-check '{name}' failed: {worst} exceeds {TOL.self_check:g}"
            )


def _design_general(case: Case, grid, timings, net_info, samples=None) -> GrowthDesign:
    try:
        from growshell.growth.general import design_general
    except ModuleNotFoundError as exc:  # only a missing module, not a broken one
        if exc.name != "growshell.growth.general":
            raise
        design_general = None
    if design_general is None:
        raise NotCurvatureLineNetError(
            "target.position: the parametric net is not a net of curvature lines "
            f"(max |F|/sqrt(EG) = {net_info['max_F_relative']:.3g}, max |M|/sqrt(EG) = "
            f"{net_info['max_M_relative']:.3g}); the general case (Eq:GT2) is not available"
        )
    return design_general(case, grid, timings=timings, net_info=net_info, samples=samples)
