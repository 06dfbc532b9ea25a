"""Checks of every member of a growth history on a fine grid of s (:func:`check_members`).

A member ``x_s`` must be regular (``|g1 x g2| > TOL.regular |g1| |g2|``, no vanishing
tangent), keep its normal continuous in s (a flip between two samples means a singular
member between them, located by bisection), admit the shell (``1 - kappa Z > 0`` for Z in
[0, 2h], or [-h, h] on a mid-surface) and have positive growth stretches through the thickness.  The end s = 1 is the
target, checked by the design (which admits its poles); the members checked are the
samples of [0, 1) and one just below 1.
"""

from __future__ import annotations

import numpy as np

from growshell.errors import DegenerateSurfaceError, GrowshellError, ShellTooThickError
from growshell.geometry import SurfaceSample
from growshell.geometry.placement import thickness_factors, z_ends, z_label
from growshell.geometry.validation import curvature_line_defect, numeric_failures_as, where_in_theta
from growshell.growth.metric_design import stretch_growth
from growshell.tolerances import TOL

__all__ = ["check_members", "member_samples"]

S_SAMPLES = 201          #: samples of s in [0, 1)
THETA_SAMPLES = 41       #: samples of each theta direction
STRETCH_EVERY = 5        #: growth stretches on every 5th sample of s


def member_samples(n: int = S_SAMPLES) -> np.ndarray:
    """The s of the checks: ``k / n`` for ``k < n`` and ``1 - 1 / (4 n)``."""
    return np.append(np.arange(n) / n, 1.0 - 0.25 / n)


def _singular(sample: SurfaceSample) -> np.ndarray:
    sizes = [np.linalg.norm(t, axis=-1) for t in (sample.g1, sample.g2)]
    collapsed = [size <= TOL.regular * max(float(np.nanmax(size)), 1e-300) for size in sizes]
    bad = ~np.all(np.isfinite(sample.r), axis=-1) | ~np.all(np.isfinite(sample.g1), axis=-1)
    return bad | ~(sample.regularity > TOL.regular) | collapsed[0] | collapsed[1]


def _bisect_flip(family, s_lo: float, s_hi: float, t1: float, t2: float, n_lo: np.ndarray) -> float:
    """The s in (s_lo, s_hi) where the normal at (t1, t2) turns over (its area vector vanishes)."""
    for _ in range(40):
        mid = 0.5 * (s_lo + s_hi)
        a = family.sample(mid, np.array(t1), np.array(t2)).area_vector
        if float(np.dot(a, n_lo)) > 0:
            s_lo = mid
        else:
            s_hi = mid
    return 0.5 * (s_lo + s_hi)


def _regular_members(field, family, T1, T2, samples) -> dict:
    worst = (np.inf, 0.0, "")
    previous = None
    for s in samples:
        with numeric_failures_as(field):
            member = family.sample(float(s), T1, T2)
        singular = _singular(member)
        if singular.any():
            i = np.unravel_index(np.argmax(singular), singular.shape)
            raise DegenerateSurfaceError(f"{field}: the member x_s at s = {s:.6g} is singular "
                                         f"(g1 x g2 = 0) at {where_in_theta(member, i)}")
        if previous is not None:
            turned = np.sum(previous[1] * member.n, axis=-1) <= 0
            if turned.any():
                i = np.unravel_index(np.argmax(turned), turned.shape)
                s_star = _bisect_flip(family, previous[0], float(s), float(T1[i]), float(T2[i]), previous[1][i])
                raise DegenerateSurfaceError(
                    f"{field}: the member x_s at s = {s_star:.6g} is singular (its normal turns over: "
                    f"g1 x g2 = 0) at {where_in_theta(member, i)}")
        low = float(member.regularity.min())
        if low < worst[0]:
            worst = (low, float(s), where_in_theta(member, np.unravel_index(np.argmin(member.regularity), T1.shape)))
        previous = (float(s), member.n)
    return {"min_regularity": worst[0], "min_regularity_at": f"s = {worst[1]:.6g}, {worst[2]}"}


def _thin_members(field, family, T1, T2, samples, thickness, bottom: float = 0.0) -> dict:
    worst = (-np.inf, 0.0, "")
    for s in samples:
        member = family.sample(float(s), T1, T2)
        k1, k2 = member.principal_curvatures
        factor, Zs = thickness_factors(k1, k2, thickness, bottom)
        i = np.unravel_index(np.argmin(factor), factor.shape)
        if not factor[i] > TOL.thickness_margin:
            raise ShellTooThickError(
                f"shell.thickness: 2h = {thickness:.6g} is too thick for the member x_s at s = {s:.6g} of "
                f"{field} (1 - kappa Z = {factor[i]:.3g} <= 0 at {z_label(Zs[i], thickness)}, "
                f"{where_in_theta(member, i)})")
        bend = thickness * np.maximum(np.abs(k1), np.abs(k2))
        j = np.unravel_index(np.argmax(bend), bend.shape)
        if bend[j] > worst[0]:
            worst = (float(bend[j]), float(s), where_in_theta(member, j))
    return {"max_thickness_curvature": worst[0], "max_thickness_curvature_at": f"s = {worst[1]:.6g}, {worst[2]}"}


def _stretch_members(field, family, reference: SurfaceSample, samples, thickness, bottom: float = 0.0) -> dict:
    lowest, highest = (np.inf, 0.0, ""), -np.inf
    for s in samples:
        G0, G1 = stretch_growth(reference, family.sample(float(s), reference.theta1, reference.theta2))
        for Zv in z_ends(thickness, bottom):
            w = np.linalg.eigvalsh(G0 + Zv * G1)       # the two in-plane stretches and 1 (G n = n)
            if not np.all(np.isfinite(w)):
                raise GrowshellError(f"{field}: the growth of the member x_s at s = {s:.6g} is not finite")
            low = w.min(axis=-1)
            i = np.unravel_index(np.argmin(low), low.shape)
            if low[i] < lowest[0]:
                lowest = (float(low[i]), float(s), where_in_theta(reference, i))
            highest = max(highest, float(w.max()))
    if not lowest[0] > 0:
        raise GrowshellError(f"{field}: the growth of the member x_s at s = {lowest[1]:.6g} has a principal "
                             f"stretch {lowest[0]:.3g} <= 0 through the thickness at {lowest[2]}")
    return {"principal_growth_stretch_min": lowest[0], "principal_growth_stretch_min_at": f"s = {lowest[1]:.6g}, "
            f"{lowest[2]}", "principal_growth_stretch_max": highest}


def _all_curvature_line_nets(family, reference: SurfaceSample, samples) -> bool:
    defects = [curvature_line_defect(reference)]
    defects += [curvature_line_defect(family.sample(float(s), reference.theta1, reference.theta2))
                for s in samples]
    return all(f <= TOL.curvature_line and m <= TOL.curvature_line for f, m in defects)


def check_members(field: str, family, reference, domain, thickness: float, bottom: float = 0.0) -> dict:
    """Check every sampled member of ``family`` (module docstring); the JSON-ready margins.

    ``reference``: the reference :class:`~growshell.geometry.ParametricSurface`.
    Returns ``min_regularity`` (and where), ``max_thickness_curvature`` (``2h max|kappa|``),
    the principal growth stretches along the path, and ``curvature_line_nets`` (every
    member an orthogonal net of curvature lines, as the reference).
    """
    (a1, b1), (a2, b2) = domain
    T1, T2 = np.meshgrid(np.linspace(a1, b1, THETA_SAMPLES), np.linspace(a2, b2, THETA_SAMPLES), indexing="ij")
    samples = member_samples()
    with np.errstate(all="ignore"):
        out = {"s_samples": int(samples.size), "theta_samples": [THETA_SAMPLES, THETA_SAMPLES]}
        out.update(_regular_members(field, family, T1, T2, samples))
        out.update(_thin_members(field, family, T1, T2, samples, thickness, bottom))
        ref = reference.evaluate(T1, T2)
        out.update(_stretch_members(field, family, ref, samples[::STRETCH_EVERY], thickness, bottom))
        out["curvature_line_nets"] = _all_curvature_line_nets(family, ref, samples[::STRETCH_EVERY])
    return out
