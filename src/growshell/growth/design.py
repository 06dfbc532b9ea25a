"""From a case to a checked growth design: :func:`design` (returns a :class:`Design`).

The scheme of the paper's section 3.3: sample the reference ``s`` and the target ``x`` on a
grid over Omega_r, check that both are regular and that the reference is an orthogonal net
of curvature lines (:mod:`growshell.growth.base_surfaces`), then

- special case (the target has F = M = 0): the closed form ``Eq:GT1`` (here);
- general case (F != 0 or M != 0, or a ``[change_of_variables]`` table): curvature-line
  coordinates eta, the intermediate surface S_i and ``Eq:GT2`` (:mod:`growshell.growth.general`);

and run the built-in checks (:mod:`growshell.growth.checks`, :mod:`growshell.growth.validity`).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from growshell.case import Case
from growshell.errors import GrowshellError, ShellTooThickError, with_source
from growshell.geometry import SurfaceSample
from growshell.geometry.placement import other_placement, placement_way_out, z_bottom
from growshell.geometry.validation import curvature_line_defect, numeric_failures_as
from growshell.growth import checks, validity
from growshell.growth.base_surfaces import BaseSurfaces, sample_surfaces
from growshell.growth.general import design_general
from growshell.growth.result import Design, GrowthDesign
from growshell.growth.special import growth_functions, growth_tensor_special
from growshell.growth.validity import SelfCheckError
from growshell.tolerances import TOL

__all__ = ["Design", "GrowthDesign", "design", "SelfCheckError"]

log = logging.getLogger(__name__)


def _is_special(target_sample: SurfaceSample) -> tuple[bool, dict[str, float]]:
    f_defect, m_defect = curvature_line_defect(target_sample)
    info = {"max_F_relative": f_defect, "max_M_relative": m_defect}
    return (f_defect <= TOL.curvature_line and m_defect <= TOL.curvature_line), info


def design(case: Case, grid: tuple[int, int] = (101, 101)) -> Design:
    """Design the stress-free growth tensor of ``case`` on an ``n1 x n2`` grid.

    Errors name the case file: a :class:`GrowshellError` raised while designing gets the
    prefix ``"{case.source}: "`` unless it has it already.  Floating-point warnings are
    off: non-finite values are found and reported by the checks, in one line.

    Raises
    ------
    GrowshellError
        For singular surfaces, a reference that is not a curvature-line net, a shell too
        thick for its curvature, non-positive growth stretches, umbilic points, a wrong
        change of variables or a formula that cannot be computed with.  A failed self-check
        is no error: the design says so (``passed`` False, a warning logged), and the command
        line writes it and exits with status 3.
    """
    try:
        with np.errstate(all="ignore"):  # every result is checked for finite values; no RuntimeWarning noise
            return _design(case, grid)
    except GrowshellError as error:
        message = with_source(str(error), case.source)
        if message == str(error):
            raise
        raise type(error)(message) from error


def _design(case: Case, grid: tuple[int, int]) -> Design:
    timings: dict[str, float] = {}
    start = time.perf_counter()
    base = sample_surfaces(case, grid)
    with numeric_failures_as("target.position"):
        special, net_info = _is_special(base.tgt)
    timings["geometry"] = time.perf_counter() - start
    log.info("%s: surfaces valid; %s", case.name, "closed form Eq:GT1" if special and case.change_of_variables is None
             else "general case Eq:GT2 (change of variables to curvature-line coordinates)")
    if case.change_of_variables is not None or not special:
        result = design_general(case, grid, timings=timings, net_info=net_info, base=base)
    else:
        with numeric_failures_as("target.position"):
            result = _design_special(case, base, timings, net_info)
    result = _with_stretch_range(result, base)
    if case.thickness_order == "exact":
        from growshell.growth.exact_thickness import attach_exact

        start = time.perf_counter()
        with numeric_failures_as("design.thickness_order"):
            result = attach_exact(result)
        timings["exact_thickness"] = time.perf_counter() - start
    else:
        from growshell.growth.exact_thickness import attach_first_order_estimate

        with numeric_failures_as("design.thickness_order"):
            result = attach_first_order_estimate(result)
    return result


def _pole_neighbourhoods(outside: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """The points of ``outside`` (n1, n2) connected through ``outside`` to a pole of the target:
    the growth vanishes towards a pole by design (a pole warning says so)."""
    from scipy import ndimage

    if not poles.any():
        return np.zeros_like(outside)
    labels, _ = ndimage.label(outside | poles)
    touching = np.unique(labels[poles])
    return outside & np.isin(labels, touching[touching > 0])


def _with_stretch_range(result: Design, base: BaseSurfaces) -> Design:
    """``result`` with the check ``stretch_range``: the principal growth stretches of ``G0`` on the
    grid within ``[design] stretch_range`` (:func:`growshell.growth.validity.stretch_range_check`,
    the rule of mesh cases); the poles and the points beside them, where the growth vanishes by
    design, are not judged."""
    from dataclasses import replace

    case = result.case
    high, low = validity.principal_growth_stretches(result.G0, base.ref.n)
    high, low = np.where(base.regular, high, np.nan), np.where(base.regular, low, np.nan)
    lo, hi = case.stretch_range
    with np.errstate(invalid="ignore"):
        excused = _pole_neighbourhoods((high > hi) | (low < lo), base.poles)

    def locate(i: int) -> str:
        i1, i2 = np.unravel_index(i, high.shape)
        return f"theta = ({base.theta1[i1]:.6g}, {base.theta2[i2]:.6g})"

    record = validity.stretch_range_check(high, low, case.stretch_range, locate, excused=excused)
    validity.report_failed_checks(case.name, {"stretch_range": record})
    return replace(result, checks={**result.checks, "stretch_range": record})


def growth_history_offer(case: Case) -> dict:
    """What the simulation can grow along: the case's ``[growth_path]``, else whether the straight
    blend of reference and target is a regular history (``path = "blend"``) or where it breaks."""
    from growshell.growth.history import history_of

    if case.growth_path is not None:
        return {"growth_path": "given ([growth_path], checked by simulate)"}
    try:
        history_of(case, "blend")
    except GrowshellError as error:
        reason = str(error).split('simulation.path = "blend": ', 1)[-1]
        log.info("%s: the straight blend of reference and target is no growth history: %s", case.name, reason)
        return {"blend": "singular", "reason": reason}
    log.info("%s: the straight blend of reference and target is a regular growth history: "
             "simulation.path = \"blend\" grows along it", case.name)
    return {"blend": "regular", "offer": "simulation.path = \"blend\""}


def _design_special(case: Case, base: BaseSurfaces, timings: dict, net_info: dict) -> Design:
    """The closed form ``Eq:GT1`` and its checks (``Eq:CA0``, ``Eq:CA1``, the metric check)."""
    ref, tgt, regular = base.ref, base.tgt, base.regular
    start = time.perf_counter()
    samples = (ref.theta1, ref.theta2)
    functions = growth_functions(base.reference, base.target, samples)
    timings["symbolic"] = time.perf_counter() - start
    start = time.perf_counter()
    step = 1e-6 * max(base.theta1[-1] - base.theta1[0], base.theta2[-1] - base.theta2[0])
    values = functions.evaluate(*samples, step=step)
    G0, G1 = growth_tensor_special(ref, values)
    validity.require_finite(G0, G1, ref, regular)
    timings["numeric"] = time.perf_counter() - start

    start = time.perf_counter()
    smallest = checks.growth_positivity(values, case.thickness, regular, case.z_bottom)
    if not smallest > 0:
        other = z_bottom(case.thickness, other_placement(case.placement))
        fits_elsewhere = checks.growth_positivity(values, case.thickness, regular, other) > 0
        raise ShellTooThickError(
            f"shell.thickness: the growth function lambda_alpha_0 + Z lambda_alpha_1 reaches {smallest:.3g} <= 0 "
            f"for Z in [{case.z_bottom:g}, {case.z_bottom + case.thickness:g}]: the shell is too thick for the "
            f"target's curvature{placement_way_out(case.placement, fits_elsewhere)}"
        )
    metric = checks.metric_check(ref, tgt, G0, G1, regular)
    stress = checks.stress_free_check(ref, tgt, values, regular)
    timings["checks"] = time.perf_counter() - start
    margins = {"min_growth_function_lambda": smallest,
               **validity.validity_margins(ref, tgt, G0, G1, case.thickness, regular, case.z_bottom)}
    result_checks = {
        "target_net": {**net_info, "curvature_lines": True},
        "metric": validity.verdict({"order0": metric["order0"], "order1": metric["order1"]}),
        "stress_free": validity.verdict({"C0_minus_I": stress["c0"], "C1": stress["c1"]}),
        "validity": margins,
        "growth_history": growth_history_offer(case),
    }
    validity.record_warnings(case.name, result_checks,
                             validity.design_warnings(margins, base.theta1, base.theta2, base.poles, case.thickness,
                                                      history=case.growth_path is not None,
                                                      exact=case.thickness_order == "exact"))
    fields = {name: values[name] for name in ("lambda1_0", "lambda1_1", "lambda2_0", "lambda2_1")}
    validity.report_failed_checks(case.name, result_checks)
    return Design(
        case=case, scheme="special", theta1=base.theta1, theta2=base.theta2, G0=G0, G1=G1,
        fields=fields, surfaces={"reference": ref.r, "target": tgt.r}, checks=result_checks,
        timings=timings, reference=base.reference, target=base.target, functions=functions,
        metric_residual=metric["field"],
    )
