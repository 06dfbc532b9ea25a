"""What both schemes report about a finished design: validity margins, warnings, verdicts.

- :func:`principal_growth_stretches`: the dimensionless stretches of the growth, the
  singular values of the in-plane part ``G - n (x) n`` of ``G = G0 + Z G1`` (lengths of
  reference line elements after growth over before; the paper's ``lambda_alpha`` of
  ``Eq:GF1`` are lengths, ``lambda_alpha / sqrt(E_r alpha)`` in the special case);
- :func:`validity_margins`: regularity, thickness factors ``1 - kappa Z``, thinness
  ``2h max|kappa|``, the share turned inside out, the principal stretches;
- :func:`design_warnings`: the conditions worth a user's attention that do not invalidate
  the design (poles, thick shells, folds of the target shell, inside-out shells);
- :func:`stretch_range_check`: the principal stretches of ``G0`` within a plausible range
  (``[design] stretch_range``, default :data:`DEFAULT_STRETCH_RANGE`), for both kinds;
- :func:`verdict` and :func:`require_passed` for the self-checks.  A check with a ``limit``
  (a bound a user can move in the case file, not a residual) is judged by its ``passed`` and
  says why it failed in its ``reason``.
"""

from __future__ import annotations

import logging
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

from growshell.errors import DegenerateSurfaceError, GrowshellError
from growshell.geometry import SurfaceSample
from growshell.geometry.placement import thickness_factors, z_ends, z_label
from growshell.growth import checks
from growshell.growth.tensor_algebra import masked_max, outer
from growshell.tolerances import TOL

__all__ = ["DesignProtocol", "SelfCheckError", "principal_growth_stretches", "validity_margins", "design_warnings", "verdict",
           "require_passed", "report_failed_checks", "SelfCheckedDesign", "failed_checks", "design_verdict", "check_failure", "record_warnings", "require_finite", "INSIDE_OUT_WARNING", "INSIDE_OUT_WHOLE", "STRETCH_DEFINITION",
           "stretch_range_check", "limit_check", "UNIT_RATIOS"]

# share of a closed shell turned inside out above which the design warns (checks.inside_out_fraction),
# and above which it advises reversing the target's orientation (the shell turned over as a whole)
INSIDE_OUT_WARNING = 0.05
INSIDE_OUT_WHOLE = 0.9

log = logging.getLogger(__name__)

STRETCH_DEFINITION = ("principal growth stretches: singular values of G - n (x) n at Z (dimensionless, "
                      "length of a reference line element after growth over its length before)")


class SelfCheckError(GrowshellError):
    """A built-in check of a finished design exceeds its tolerance."""


def principal_growth_stretches(G: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(largest, smallest)`` in-plane growth stretch of ``G`` S + (3, 3), each shape S.

    ``n`` (S + (3,)) is the reference normal: both schemes have ``G n = n`` and
    ``n^T G = n^T`` (``Eq:GT1``, ``Eq:GT2``), so the singular values of ``G - n (x) n`` are
    the two in-plane stretches and 0.
    """
    with np.errstate(all="ignore"):
        in_plane = G - outer(n, n)
    finite = np.all(np.isfinite(in_plane), axis=(-1, -2))  # LAPACK must not see inf or NaN (poles)
    values = np.full(in_plane.shape[:-1], np.nan)
    values[finite] = np.linalg.svd(in_plane[finite], compute_uv=False)
    return values[..., 0], values[..., 1]


def _stretch_range(G0, G1, n, thickness: float, regular: np.ndarray, bottom: float = 0.0) -> dict[str, dict[str, float]]:
    """The principal growth stretches at the surface and the faces (keys ``"Z=0"``, ``"Z=2h"``;
    a mid-surface's ``"Z=-h"``, ``"Z=0"``, ``"Z=h"``)."""
    lows, highs = {}, {}
    for Zvalue in z_ends(thickness, bottom):
        label = z_label(Zvalue, thickness).replace(" ", "")
        high, low = principal_growth_stretches(G0 + Zvalue * G1, n)
        lows[label], highs[label] = -masked_max(-low, regular), masked_max(high, regular)
    return {"principal_growth_stretch_min": lows, "principal_growth_stretch_max": highs}


#: Ratios of length units a uniform growth factor is compared with (10 % either way): a target
#: that is the reference scaled by one of them is most likely in another unit.
UNIT_RATIOS = ((1000.0, "mm vs m"), (100.0, "cm vs m"), (10.0, "mm vs cm"), (25.4, "mm vs inches"),
               (2.54, "cm vs inches"), (39.37, "inches vs m"), (12.0, "inches vs feet"), (304.8, "mm vs feet"))
#: largest over smallest stretch of a growth taken as one uniform factor
_UNIFORM_SPREAD = 1.5


def _units_of(factor: float) -> str | None:
    size = max(factor, 1.0 / factor)
    return next((units for ratio, units in UNIT_RATIOS if abs(np.log(size / ratio)) < np.log(1.1)), None)


def stretch_range_check(high: np.ndarray, low: np.ndarray, allowed: tuple[float, float], locate: Callable[[int], str],
                        noun: str = "point", excused: np.ndarray | None = None,
                        numbered: Callable[[str], str] = str) -> dict:
    """The check ``stretch_range``: the principal growth stretches of ``G0`` within ``allowed``.

    ``high, low`` (n,): the largest and smallest in-plane stretch (:func:`principal_growth_stretches`)
    at n points (NaN: not judged), ``locate(i)`` names point i in a message (``"face 12"``,
    ``"theta = (0.1, 2)"``), ``noun`` counts them; ``excused`` (n,) bool: points not judged (the
    neighbourhood of a pole, where the growth vanishes by design); ``numbered``: the mesh's
    numbering note for messages naming faces.  Outside the range is a failure (:func:`limit_check`)
    naming the likely cause: all stretches about one factor (1000, 0.001: the shells in different
    units, :data:`UNIT_RATIOS`), else the first point outside and its stretch.
    """
    lo, hi = allowed
    high, low = np.asarray(high, float).ravel(), np.asarray(low, float).ravel()
    judged = np.isfinite(high) & np.isfinite(low)
    if excused is not None:
        judged &= ~np.asarray(excused, bool).ravel()
    record = {"lambda_min": float(np.min(low[judged])) if judged.any() else float("nan"),
              "lambda_max": float(np.max(high[judged])) if judged.any() else float("nan"),
              "range": [float(lo), float(hi)], "judged": int(judged.sum()),
              "excused_near_poles": int(0 if excused is None else np.sum(excused))}
    outside = judged & ((high > hi) | (low < lo))
    record["outside"] = int(outside.sum())
    if not outside.any():
        return limit_check(record, [float(lo), float(hi)], None)
    allow = f"[design] stretch_range = [{lo:g}, {hi:g}] now; a wider one allows it"
    values = np.concatenate([high[judged], low[judged]])
    one_side = bool(np.all(values > hi) or np.all(values < lo))
    if one_side and values.max() < _UNIFORM_SPREAD * values.min():
        factor = float(np.exp(np.mean(np.log(values))))
        units = _units_of(factor)
        cause = (f"the reference and the target are probably in different units ({units}); scale one of them"
                 if units else "the reference and the target are probably in different units or scales; "
                 "scale one of them")
        reason = (f"every principal growth stretch is about {factor:.4g} (from {values.min():.4g} to "
                  f"{values.max():.4g}), a uniform factor outside the plausible range [{lo:g}, {hi:g}]: "
                  f"{cause} ({allow})")
        return limit_check({**record, "uniform_factor": factor}, [float(lo), float(hi)], reason)
    i = int(np.flatnonzero(outside)[0])
    value = high[i] if high[i] > hi else low[i]
    count = int(outside.sum())
    reason = numbered(f"{locate(i)}: a principal growth stretch of {value:.4g} is outside the plausible range "
                      f"[{lo:g}, {hi:g}] ({count} {noun}{'s' * (count > 1)} outside): the target's size or shape "
                      f"is far from the reference's there ({allow})")
    return limit_check(record, [float(lo), float(hi)], reason)


def _thinness(sample: SurfaceSample, thickness: float, mask=None) -> tuple[float, str]:
    """``2h max|kappa|`` over the sample (poles excluded: small for a thin shell) and where."""
    k1, k2 = sample.principal_curvatures
    with np.errstate(all="ignore"):
        curvature = np.maximum(np.abs(k1), np.abs(k2))
    keep = np.isfinite(curvature) & (True if mask is None else mask)
    if not keep.any():
        return 0.0, ""
    index = np.unravel_index(np.argmax(np.where(keep, curvature, -np.inf)), curvature.shape)
    return float(thickness * curvature[index]), f"theta = ({sample.theta1[index]:.6g}, {sample.theta2[index]:.6g})"


def _thinness_entries(ref: SurfaceSample, tgt: SurfaceSample, thickness: float, regular) -> dict:
    (r, r_at), (t, t_at) = _thinness(ref, thickness), _thinness(tgt, thickness, regular)
    return {"thickness_curvature_reference": r, "thickness_curvature_reference_at": r_at,
            "thickness_curvature_target": t, "thickness_curvature_target_at": t_at}


def validity_margins(ref: SurfaceSample, tgt: SurfaceSample, G0: np.ndarray, G1: np.ndarray,
                     thickness: float, regular: np.ndarray, bottom: float = 0.0) -> dict:
    """The JSON-ready validity margins of a design on the grid (poles excluded via ``regular``;
    the thickness factors ``1 - kappa Z`` and the stretches at both faces ``bottom``, ``bottom + 2h``)."""
    E_r, _, G_r = ref.first_fundamental_form
    L_r, _, N_r = ref.second_fundamental_form
    k1, k2 = tgt.principal_curvatures
    target_factor = thickness_factors(k1, k2, thickness, bottom)[0][regular]
    return {
        **_stretch_range(G0, G1, ref.n, thickness, regular, bottom),
        "principal_growth_stretch_definition": STRETCH_DEFINITION,
        "min_regularity_reference": float(ref.regularity.min()),
        "min_regularity_target": float(tgt.regularity[regular].min()),
        "min_thickness_factor_reference": float(np.min(thickness_factors(L_r / E_r, N_r / G_r, thickness, bottom)[0])),
        "min_thickness_factor_target": float(target_factor.min()),
        **_thinness_entries(ref, tgt, thickness, regular),
        "inside_out_fraction": checks.inside_out_fraction(ref, tgt, regular),
    }


def _pole_warnings(theta1, theta2, poles: np.ndarray) -> list[str]:
    out = []
    for name, lines in (("theta2", theta2[np.all(poles, axis=0)]), ("theta1", theta1[np.all(poles, axis=1)])):
        if lines.size:
            out.append(f"target has a pole (a coordinate line collapsed to a point) at {name} = "
                       + ", ".join(f"{v:.6g}" for v in lines)
                       + "; the growth degenerates there (lambda = 0) and the checks skip it")
    return out


def _thick_shell_warning(validity: dict, thickness: float, exact: bool = False) -> list[str]:
    surface = max(("reference", "target"), key=lambda name: validity[f"thickness_curvature_{name}"])
    worst = validity[f"thickness_curvature_{surface}"]
    if worst <= TOL.thin_shell or exact:  # an exact-in-thickness design is stress-free at every Z
        return []
    return [f"shell.thickness: 2h max|kappa| = {worst:.3g} for the {surface} at "
            f"{validity[f'thickness_curvature_{surface}_at']} (2h = {thickness:g}, radius of curvature "
            f"{thickness / worst:.3g}) exceeds {TOL.thin_shell:g}: the shell is not thin there, and the design, "
            "first order in Z (G = G0 + Z G1 + O(Z^2)), is stress-free only approximately"]


def _inside_out_warning(flipped: float | None) -> list[str]:
    if flipped is None or flipped <= INSIDE_OUT_WARNING:
        return []
    text = (f"target.position: the target's normal x,1 x x,2 points to the other side of its theta1-loops "
            f"than the reference's on {100 * flipped:.0f}% of the surface: there the designed shell is the "
            "reference turned inside out. Growth from the reference keeps the shell's side and may reach "
            "another surface with the same metric instead")
    if flipped > INSIDE_OUT_WHOLE:
        text += (" (for a target turned over as a whole: its mirror image); reversing the target's orientation "
                 "(e.g. theta1 -> -theta1) puts the shell on the reference's side")
    return [text]


def design_warnings(validity: dict, theta1, theta2, poles: np.ndarray, thickness: float,
                    history: bool = False, exact: bool = False) -> list[str]:
    """Conditions worth a user's attention that do not invalidate the design.

    ``history``: the case designs its growth history (``[growth_path]``), which turns the shell
    inside out where the target needs it: the inside-out fraction is then no warning.
    ``exact``: ``[design] thickness_order = "exact"``; a thick shell is then no warning."""
    out = _pole_warnings(theta1, theta2, poles) + _thick_shell_warning(validity, thickness, exact)
    if validity["min_thickness_factor_target"] <= 0:
        out.append("the target shell x + Z n_t folds over itself within its thickness "
                   f"(min 1 - kappa_t Z = {validity['min_thickness_factor_target']:.3g}): "
                   "the target is more curved than the shell is thin somewhere")
    if history:
        return out
    return out + _inside_out_warning(validity.get("inside_out_fraction"))


def require_finite(G0: np.ndarray, G1: np.ndarray, sample: SurfaceSample, regular: np.ndarray) -> None:
    """Raise :class:`DegenerateSurfaceError` naming the target where ``G0`` or ``G1`` is not finite.

    The surfaces are finite where they were checked; a growth tensor that overflows or is
    NaN there comes from a target whose fundamental forms are too large or too small.
    """
    bad = ~(np.all(np.isfinite(G0), axis=(-1, -2)) & np.all(np.isfinite(G1), axis=(-1, -2))) & regular
    if bad.any():
        index = np.unravel_index(np.argmax(bad), bad.shape)
        raise DegenerateSurfaceError(
            f"target.position: the growth tensor is not a finite number at theta = ({sample.theta1[index]:.6g}, "
            f"{sample.theta2[index]:.6g}): the target's curvature or metric overflows there")


def verdict(residuals: dict, tol: float = TOL.self_check, keys=None) -> dict:
    """``residuals`` with the tolerance and ``passed`` (all of ``keys``, default all, within ``tol``)."""
    keys = list(residuals) if keys is None else keys
    return {**residuals, "tolerance": tol, "passed": bool(all(residuals[k] <= tol for k in keys))}


def limit_check(record: dict, limit, reason: str | None) -> dict:
    """``record`` as a check judged against a ``limit`` (a bound of the case file, not a residual):
    ``passed`` without a ``reason``, else failed with the one-line ``reason``."""
    return {**record, "limit": limit, "passed": reason is None, "reason": reason}


def _residuals(check: dict) -> dict:
    """The residuals of one self-check: its numbers but the tolerance (and the mesh checks'
    O(Z^2) remainder, a measure of the design and not judged against the tolerance, a smallest
    value ``min_...``, a margin such as ``min_det_A0`` and no residual, and a number ``k`` with a
    tolerance of its own, ``k_tolerance``); none for a check against a ``limit``
    (:func:`limit_check`)."""
    if "limit" in check:
        return {}
    return {k: v for k, v in check.items() if isinstance(v, float) and not k.endswith("tolerance")
            and not k.startswith(("remainder", "min_")) and f"{k}_tolerance" not in check}


def _beyond_own_tolerance(check: dict) -> list[tuple[str, float, float]]:
    """``(key, value, tolerance)`` of the numbers of ``check`` beyond a tolerance of their own."""
    return [(k, v, check[f"{k}_tolerance"]) for k, v in check.items()
            if f"{k}_tolerance" in check and isinstance(v, float) and not v <= check[f"{k}_tolerance"]]


def check_failure(name: str, check: dict) -> str:
    """``"self-check 'metric' failed: order1 = 3.1e-06 > tolerance 1e-08"``: the largest residual
    (the ``reason`` of a check against a limit)."""
    if check.get("reason"):
        return f"self-check '{name}' failed: {check['reason']}"
    for key, value, tolerance in _beyond_own_tolerance(check):
        return f"self-check '{name}' failed: {key} = {value:.3g} > tolerance {tolerance:g}"
    residuals = _residuals(check)
    if not residuals:
        return f"self-check '{name}' failed"
    key = max(residuals, key=lambda k: residuals[k])
    return f"self-check '{name}' failed: {key} = {residuals[key]:.3g} > tolerance {check.get('tolerance', TOL.self_check):g}"


def failed_checks(design_checks: dict) -> list[str]:
    """One line (:func:`check_failure`) per failed self-check of ``design_checks``."""
    return [check_failure(name, check) for name, check in design_checks.items()
            if isinstance(check, dict) and not check.get("passed", True)]


def design_verdict(design_checks: dict) -> str:
    """The verdict of a design in one line: ``"PASSED: ..."`` with the largest self-check residual
    and its tolerance, or ``"FAILED: ..."`` with the first failed check."""
    failed = failed_checks(design_checks)
    if failed:
        return "FAILED: " + failed[0] + (f" (and {len(failed) - 1} more)" if len(failed) > 1 else "")
    judged = {name: c for name, c in design_checks.items() if isinstance(c, dict) and "passed" in c}
    worst = max(((v, name, c.get("tolerance", TOL.self_check)) for name, c in judged.items()
                 for v in _residuals(c).values()), default=None)
    if worst is None:
        return "PASSED: every self-check within its tolerance"
    counted = f"{len(judged)} self-checks within their tolerance" if len(judged) > 1 else "1 self-check within its tolerance"
    return f"PASSED: {counted} (largest residual {worst[0]:.2e} in '{worst[1]}', tolerance {worst[2]:g})"


@runtime_checkable
class DesignProtocol(Protocol):
    """What every design is, of a formula case (:class:`~growshell.growth.result.Design`) or of a
    mesh case (:class:`~growshell.growth.mesh_design.MeshDesign`): the one protocol the
    simulation, the compensation, the API and the command line use.

    ``kind``: ``"formula"`` or ``"mesh"``; ``case``: the case it was designed for; ``checks``:
    the self-checks (JSON-ready); ``passed``, ``verdict``, ``warnings`` (:class:`SelfCheckedDesign`);
    ``save(directory, *, figures, force, protect)`` its files, all or none;
    ``read(directory, *, case=None)`` (a class method) reads them back.
    """

    kind: str
    case: Any
    checks: dict

    @property
    def passed(self) -> bool: ...

    @property
    def verdict(self) -> str: ...

    @property
    def warnings(self) -> list[str]: ...

    def save(self, directory, *, figures: bool = True, force: bool = False, protect=()) -> Any: ...

    @classmethod
    def read(cls, directory, *, case=None) -> Any: ...


class SelfCheckedDesign:
    """The verdict of a design from its ``checks`` (a dict of self-checks and ``warnings``): one
    definition for the formula and the mesh designs (:class:`~growshell.growth.result.Design`,
    :class:`~growshell.growth.mesh_design.MeshDesign`)."""

    @property
    def passed(self) -> bool:
        """Whether every self-check is within its tolerance."""
        return not failed_checks(self.checks)

    @property
    def verdict(self) -> str:
        """``"PASSED: ..."`` or ``"FAILED: ..."``: the self-checks in one line (:func:`design_verdict`)."""
        return design_verdict(self.checks)

    @property
    def warnings(self) -> list[str]:
        """The design's warnings (also in ``checks["warnings"]`` and the log)."""
        return list(self.checks.get("warnings", []))


def require_passed(design_checks: dict) -> None:
    """Raise :class:`SelfCheckError` for the first failed check of ``design_checks``."""
    failed = failed_checks(design_checks)
    if failed:
        raise SelfCheckError(failed[0])


def report_failed_checks(name: str, design_checks: dict) -> None:
    """Log a warning for each failed self-check (the design keeps ``passed = False``; the command
    line writes it and exits with status 3)."""
    for line in failed_checks(design_checks):
        log.warning("%s: %s", name, line)


def record_warnings(name: str, design_checks: dict, warnings: list[str]) -> None:
    """Put ``warnings`` into ``design_checks["warnings"]`` and log each (``name``: the case's)."""
    if warnings:
        design_checks["warnings"] = warnings
        for w in warnings:
            log.warning("%s: %s", name, w)
