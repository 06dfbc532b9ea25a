"""Fast unit tests of growshell.fem (no growth path solved here)."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pytest
import sympy

from growshell.errors import GrowshellError
from growshell.expressions import THETA1, THETA2, Z
from growshell.fem import GrowthProblem, SimulationSettings, kabsch, shape_error
from growshell.fem.discretisations.box import auto_elements
from growshell.fem.pipeline.plan import Discretisation, is_closed_in_theta1, plan
from growshell.fem.measurement.report import final_state_warnings
from growshell.fem.measurement.shape_error import mirror_error, self_contact

needs_ngsolve = pytest.mark.skipif(importlib.util.find_spec("ngsolve") is None, reason="needs NGSolve (fem extra)")


def test_import_and_plan_do_not_load_ngsolve():
    code = ("import sys, sympy, growshell.fem as fem; from growshell.expressions import THETA1 as a, THETA2 as b; "
            "p = fem.GrowthProblem((4*sympy.cos(a), 4*sympy.sin(a), b), (4*sympy.cos(a), 4*sympy.sin(a), b), "
            "((0, 1), (0, 1)), 0.02, growth_symbolic=sympy.eye(3)); fem.plan(p, fem.SimulationSettings()); "
            "assert 'ngsolve' not in sys.modules, 'ngsolve imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_kabsch_recovers_rigid_motion():
    rng = np.random.default_rng(1)
    P = rng.standard_normal((50, 3))
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    R = q * np.sign(np.linalg.det(q))
    t = np.array([1.0, -2.0, 0.5])
    Q = P @ R.T + t
    R2, t2 = kabsch(P, Q)
    assert np.allclose(R2, R, atol=1e-12) and np.allclose(t2, t, atol=1e-12)
    err = shape_error(P, Q)
    assert err["rms"] < 1e-14 and err["max"] < 1e-14
    # a reflection is not a rigid motion
    err = shape_error(P * [1, 1, -1], P)
    assert err["rms"] > 0.1


def _coil(pitch, n1=53, n2=101):
    """The tendril's helical tube (tube radius 1, coil radius 2, 2 turns) with a chosen pitch."""
    T1, T2 = np.meshgrid(np.linspace(0, 2 * np.pi, n1), np.linspace(0, 8, n2), indexing="ij")
    T1, T2 = T1.ravel(), T2.ravel()
    return np.stack([(np.cos(T1) + 2) * np.cos(np.pi * T2 / 2), (np.cos(T1) + 2) * np.sin(np.pi * T2 / 2),
                     np.sin(T1) + pitch / 4 * T2], axis=1), (n1, n2)


@pytest.mark.parametrize("pitch, overlaps", [(4.0, False), (2.4, False), (1.8, True), (1.2, True)])
def test_self_contact_finds_overlapping_turns(pitch, overlaps):
    from growshell.fem.measurement.shape_error import self_contact

    target, shape = _coil(4.0)
    grown, _ = _coil(pitch)
    # a rigid motion of the grown state changes nothing
    c, s = math.cos(0.7), math.sin(0.7)
    grown = grown @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [3.0, -1.0, 2.0]
    found = self_contact(grown, target, shape)
    # turns of a tube of diameter 2 overlap exactly when the pitch is below 2
    assert (found["pairs"] > 0) == overlaps
    if overlaps:
        assert found["target_distance"] > 1.5 and found["closest"] < 0.1 and 0 < found["fraction"] < 1


@pytest.mark.parametrize("pitch, overlaps", [(4.0, False), (2.4, False), (1.8, True), (1.2, True)])
def test_mesh_self_contact_equals_the_grids_on_the_same_coil(pitch, overlaps):
    """The mesh route's self-contact (a vertex's spacing: its longest edge) finds the same
    overlapping turns as the grid's, on the coil's grid triangulated."""
    from growshell.fem.measurement.shape_error import mesh_self_contact
    from growshell.mesh_examples import parameter_mesh

    n1, n2 = 53, 101
    _, faces = parameter_mesh(((0.0, 1.0), (0.0, 1.0)), (n1, n2))
    target, _ = _coil(4.0, n1, n2)
    grown, _ = _coil(pitch, n1, n2)
    found = mesh_self_contact(grown, target, faces)
    assert (found["pairs"] > 0) == overlaps
    if overlaps:
        assert found["target_distance"] > 1.5 and found["closest"] < 0.1 and 0 < found["fraction"] < 1


def test_mirror_error_recognises_the_opposite_handedness():
    from growshell.fem.measurement.shape_error import mirror_error

    target, _ = _coil(4.0, 21, 41)
    left = target * [1.0, -1.0, 1.0]  # the left-handed coil, same metric at every theta
    assert shape_error(left, target)["rms"] > 0.05
    assert mirror_error(left, target)["rms"] < 1e-12
    assert mirror_error(target, target)["rms"] > 0.05


def test_self_contact_ignores_seams_and_poles():
    from growshell.fem.measurement.shape_error import self_contact

    # a sphere from pole to pole, closed in theta1: the seam and the poles join target points
    T1, T2 = np.meshgrid(np.linspace(0, 2 * np.pi, 41), np.linspace(0, np.pi, 31), indexing="ij")
    S = np.stack([np.sin(T2) * np.cos(T1), np.sin(T2) * np.sin(T1), np.cos(T2)], axis=-1).reshape(-1, 3)
    assert self_contact(S, S, T1.shape)["pairs"] == 0
    assert self_contact(1.001 * S, S, T1.shape)["pairs"] == 0
    with pytest.raises(ValueError):
        self_contact(S[:-1], S[:-1], T1.shape)


def test_problem_validation():
    ref = (4 * sympy.cos(THETA1), 4 * sympy.sin(THETA1), THETA2)
    with pytest.raises(GrowshellError):
        GrowthProblem(ref, ref, ((0, 1), (0, 1)), 0.02)  # no growth
    with pytest.raises(GrowshellError):
        GrowthProblem(ref, ref, ((1, 0), (0, 1)), 0.02, growth_symbolic=sympy.eye(3))
    with pytest.raises(GrowshellError):
        GrowthProblem(ref, ref, ((0, 1), (0, 1)), 0.02, growth_symbolic=sympy.eye(3) * sympy.Symbol("q"))
    p = GrowthProblem(ref, ref, ((0, 1), (0, 1)), 0.02, growth_symbolic=sympy.eye(3) * (1 + Z))
    assert p.is_symbolic


@needs_ngsolve
@pytest.mark.parametrize("expr", [
    sympy.sin(THETA1) * sympy.cos(2 * THETA2) + THETA1 ** 3 / 7,
    sympy.sqrt(1 + THETA1 ** 2) ** 3 + sympy.exp(-THETA2) * sympy.log(2 + THETA1),
    sympy.asinh(2 * THETA1) / sympy.pi + sympy.tanh(THETA2) - sympy.atanh(THETA1 / 3),
    sympy.Abs(THETA1 - 0.5) + sympy.atan(THETA2) * (1 + Z) ** sympy.Rational(-3, 2) + sympy.acosh(2 + THETA2),
    THETA1 ** sympy.Rational(5, 2) + (THETA2 + 1) ** -2 + sympy.Max(THETA1, THETA2) + Z * sympy.cosh(THETA1),
])
def test_sympy_to_cf_matches_sympy(expr):
    from growshell.fem.model.coefficients import sympy_to_cf
    from growshell.fem.discretisations.box import box_mesh

    box = box_mesh(((0.0, 1.0), (0.0, 1.0)), 0.5, (2, 2, 1))
    cf = sympy_to_cf(expr)
    f = sympy.lambdify((THETA1, THETA2, Z), expr, modules="numpy")
    pts = np.array([[0.1, 0.2, 0.1], [0.7, 0.3, 0.4], [0.45, 0.95, 0.25]])
    got = np.array([cf(box.mesh(*p)) for p in pts])
    want = np.array([f(*p) for p in pts], dtype=float)
    assert np.allclose(got, want, rtol=1e-13, atol=1e-13)


@needs_ngsolve
def test_sympy_to_cf_rejects_unknown():
    from growshell.errors import ExpressionError
    from growshell.fem.model.coefficients import sympy_to_cf

    with pytest.raises(ExpressionError):
        sympy_to_cf(sympy.Symbol("q") + THETA1)
    with pytest.raises(ExpressionError):
        sympy_to_cf(sympy.gamma(THETA1))


def test_table_interpolant_reproduces_smooth_field():
    from growshell.fem.model.coefficients import TableInterpolant

    t1 = np.linspace(0, np.pi, 41)
    t2 = np.linspace(0, 4, 33)
    T1, T2 = np.meshgrid(t1, t2, indexing="ij")
    G0 = np.zeros(T1.shape + (3, 3))
    G1 = np.zeros_like(G0)
    G0[..., 0, 0] = np.cos(T1) * T2
    G0[..., 2, 1] = np.exp(-T2)
    G1[..., 1, 1] = np.sin(T2)
    f = TableInterpolant(t1, t2, G0, G1)
    a, b, z = np.array([0.33, 2.1]), np.array([1.7, 3.3]), np.array([0.01, 0.02])
    G = f(a, b, z)
    assert np.allclose(G[:, 0, 0], np.cos(a) * b, atol=1e-5)
    assert np.allclose(G[:, 2, 1], np.exp(-b), atol=1e-5)
    assert np.allclose(G[:, 1, 1], z * np.sin(b), atol=1e-7)


@needs_ngsolve
def test_periodic_box_mesh_identifies_seam():
    import ngsolve

    from growshell.fem.discretisations.box import box_mesh

    box = box_mesh(((0, 2 * math.pi), (0, 4)), 0.02, (6, 2, 1), periodic=True)
    V = ngsolve.Periodic(ngsolve.H1(box.mesh, order=2))
    seam = V.GetDofNrs(ngsolve.NodeId(ngsolve.VERTEX, int(box.vertex[6, 1, 0])))
    first = V.GetDofNrs(ngsolve.NodeId(ngsolve.VERTEX, int(box.vertex[0, 1, 0])))
    assert seam == first


# --- the plan (no NGSolve) -----------------------------------------------------------------

CYLINDER = (4 * sympy.cos(THETA1), 4 * sympy.sin(THETA1), THETA2)


def _problem(domain=((0.0, math.pi / 2), (0.0, 2.0))):
    return GrowthProblem(CYLINDER, CYLINDER, domain, 0.02, growth_symbolic=sympy.eye(3))


def test_reference_closed_in_theta1():
    assert is_closed_in_theta1(CYLINDER, ((0, 2 * math.pi), (0, 4)))
    assert not is_closed_in_theta1(CYLINDER, ((0, math.pi), (0, 4)))
    assert not is_closed_in_theta1((THETA1, THETA2, THETA1 * THETA2), ((0, 1), (0, 1)))


def test_plan_compressible_start():
    """Growth path at order 3 on ceil(n / 2) elements (>= 4), compressible (nu_0 = 0), 5 times
    thicker; transfer, thickness continuation and a mixed final solve at nu = 0.4995."""
    p = plan(_problem(), SimulationSettings(elements=(8, 10, 1), order=4))
    assert p.path == "compressible-start" and p.phases == ("growth", "transfer", "thickness", "final")
    assert p.growth == Discretisation((4, 5, 1), 3, "displacement", 0.0)
    assert p.final == Discretisation((8, 10, 1), 4, "mixed", 0.4995)
    assert not p.same_discretisation and not p.periodic and p.thickness_factor == 5.0
    assert p.control.final_tolerance == 1e-6 and p.control.step_tolerance == 3e-4 and p.final_tolerance == 1e-10
    assert p.final_augmented
    # below 8 elements no direction is coarsened (no transfer); factor 1: no thickness continuation
    p = plan(_problem(), SimulationSettings(elements=(6, 4, 1), order=3, path_thickness_factor=1.0,
                                            poisson_ratio=0.3, tolerance=1e-9))
    assert p.phases == ("growth", "final")
    assert p.growth == Discretisation((6, 4, 1), 3, "displacement", 0.0)
    assert p.final == Discretisation((6, 4, 1), 3, "displacement", 0.3)
    # the same discretisation (the law differs only): the path's last step is the final solve's tolerance
    assert p.same_discretisation and p.control.final_tolerance == 1e-9 and not p.final_augmented


def test_plan_direct_and_incompressible():
    p = plan(_problem(), SimulationSettings(elements=(8, 10, 1), order=4, path="direct"))
    assert p.phases == ("growth", "final") and p.thickness_factor == 1.0
    assert p.growth == Discretisation((8, 10, 1), 3, "mixed", 0.4995)
    assert p.final == Discretisation((8, 10, 1), 4, "mixed", 0.4995) and not p.same_discretisation
    p = plan(_problem(), SimulationSettings(elements=(8, 10, 1), order=3, path="direct", incompressible=True))
    assert p.growth == p.final == Discretisation((8, 10, 1), 3, "mixed", None) and p.same_discretisation
    assert p.final.describe() == "incompressible"


def test_plan_from_target_and_resolve():
    p = plan(_problem(), SimulationSettings(elements=(8, 10, 1), order=4, path="from-target"))
    assert p.phases == ("target", "final") and p.growth == p.final and p.same_discretisation
    assert p.control.final_tolerance == p.final_tolerance == 1e-10
    earlier = Discretisation((4, 2, 1), 3, "displacement", 0.3)
    p = plan(_problem(), SimulationSettings(elements=(8, 4, 1), order=3), restart=earlier)
    assert p.path == "resolve" and p.phases == ("restart", "final") and p.growth == earlier
    assert p.final.elements == (8, 4, 1) and not p.same_discretisation


def test_plan_closed_reference_and_auto_elements():
    p = plan(_problem(((0.0, 2 * math.pi), (0.0, 2.0))), SimulationSettings(order=4))
    assert p.periodic and p.final.elements == auto_elements(CYLINDER, ((0.0, 2 * math.pi), (0.0, 2.0)), 4, True,
                                                            0.02)


@pytest.mark.parametrize("order, span, expected", [(4, math.pi, 7), (3, math.pi, 9), (4, math.pi / 2, 6)])
def test_auto_elements_follow_the_turning_of_the_normal(order, span, expected):
    """On a cylinder the normal turns by the angle spanned; one element per ALPHA (order / 4)
    radians (on the staggered sample: 160/161 of the span), at least 6 elements."""
    from growshell.fem.discretisations.box import ALPHA

    n1, n2, n3 = auto_elements(CYLINDER, ((0.0, span), (0.0, 2.0)), order, False, 0.02)
    assert n1 == expected == max(6, math.ceil(span * 160 / 161 / (ALPHA * order / 4)))
    assert (n2, n3) == (6, 1)
    assert auto_elements(CYLINDER, ((0.0, 2 * math.pi), (0.0, 2.0)), 4, True, 0.02)[0] == 13


def test_auto_elements_follow_the_variation_of_the_metric():
    """x = (cos t1, sin t1, exp(t2)): log sqrt(G) = t2 changes by 6 (160/161) on [0, 6], one element
    per BETA = 0.6 at order 4."""
    target = (sympy.cos(THETA1), sympy.sin(THETA1), sympy.exp(THETA2))
    assert auto_elements(target, ((0.0, 0.5), (0.0, 6.0)), 4, False, 0.02)[1] == math.ceil(6 * 160 / 161 / 0.6)


def test_settings_validation_names_the_field():
    with pytest.raises(GrowshellError, match=r"^simulation\.poisson_ratio: expected a number in \(-1, 0\.5\)"):
        SimulationSettings(poisson_ratio=0.5)
    with pytest.raises(GrowshellError, match=r"^simulation\.elements\[1\]: expected a positive integer, found 0"):
        SimulationSettings(elements=(4, 0, 1))
    with pytest.raises(GrowshellError, match=r"^simulation\.load: expected one of 'linear', 'stretch'"):
        SimulationSettings(load="quadratic")
    with pytest.raises(GrowshellError, match="final_formulation"):
        SimulationSettings(final_formulation="hybrid")
    assert SimulationSettings(youngs_modulus=3).youngs_modulus == 3.0
    assert SimulationSettings(elements=[4, 2, 1]).elements == (4, 2, 1)


# --- the warnings of simulate, decided on synthetic states ----------------------------------

def _judge(grown, target, shape, distortion=0.0, target_distortion=0.0):
    err, mirror = shape_error(grown, target), mirror_error(grown, target)
    return final_state_warnings(distortion, target_distortion, self_contact(grown, target, shape), err["rms"],
                                mirror["rms"])


def test_no_warning_for_the_target_itself():
    target, shape = _coil(4.0, 21, 41)
    assert _judge(target + [1.0, 2.0, 3.0], target, shape) == []


def test_warning_mirror_image():
    target, shape = _coil(4.0, 21, 41)
    (text,) = _judge(target * [1.0, -1.0, 1.0], target, shape)
    assert text.startswith("the grown shell is the mirror image of the target")


def test_warning_self_contact():
    target, shape = _coil(4.0)
    grown, _ = _coil(1.2)  # turns of a tube of diameter 2 at pitch 1.2 pass through each other
    texts = _judge(grown, target, shape)
    assert any(t.startswith("the grown shell passes through itself") for t in texts)


def test_warning_far_from_target_and_other_branch():
    target, shape = _coil(4.0, 21, 41)
    texts = _judge(1.5 * target, target, shape, distortion=1e-3, target_distortion=1e-5)
    assert len(texts) == 2 and texts[0].startswith("the grown shell settled on an equilibrium other than")
    assert texts[1].startswith("the grown shell is far from the target") and "from-target" in texts[1]
    assert _judge(target, target, shape, distortion=1e-5, target_distortion=1e-5) == []


# --- figures (no NGSolve) -------------------------------------------------------------------

def test_growth_stage_panels_spread_over_the_path():
    from growshell.plot.simulation import _pick_stages

    stages = [{"s": s} for s in np.linspace(0, 1, 11)] + [{"s": 1.0}]  # the final re-solve last
    assert _pick_stages(stages, 4) == [0, 3, 7, 11]
    assert _pick_stages(stages[:3], 4) == [0, 1, 2]


def test_grid_triangles_cover_every_cell_once():
    from growshell.plot.simulation import _grid_triangles

    tri = _grid_triangles(4, 3)
    assert tri.shape == (2 * 3 * 2, 3) and tri.min() == 0 and tri.max() == 11
    # the triangles of a flat unit grid have total area (m1 - 1)(m2 - 1)
    X, Y = np.meshgrid(np.arange(4.0), np.arange(3.0), indexing="ij")
    P = np.stack([X.ravel(), Y.ravel(), 0 * X.ravel()], -1)
    area = 0.5 * np.linalg.norm(np.cross(P[tri[:, 1]] - P[tri[:, 0]], P[tri[:, 2]] - P[tri[:, 0]]), axis=1)
    assert np.allclose(area, 0.5) and area.sum() == pytest.approx(6.0)


def test_supports_span_a_large_triangle_with_the_fixed_vertex_nearest_the_middle():
    from growshell.fem.discretisations.box import BoxMesh, choose_supports
    from growshell.geometry.surface import position_function

    t1, t2 = np.linspace(0, math.pi / 2, 9), np.linspace(0, 2, 5)
    box = BoxMesh(mesh=None, t1=t1, t2=t2, z=np.array([0.0, 0.02]), vertex=None, periodic=False)
    f = position_function(CYLINDER)
    supports = choose_supports(box, f, f)
    assert len(set(supports)) == 3
    middle = [math.hypot(t1[i] - math.pi / 4, t2[j] - 1) for i, j in supports]
    assert middle[0] == min(middle)  # the fully fixed vertex
    P = f(t1[[i for i, _ in supports]], t2[[j for _, j in supports]])
    area = 0.5 * np.linalg.norm(np.cross(P[1] - P[0], P[2] - P[0]))
    assert area > 0.1 * 4 * math.pi / 2 * 2  # a tenth of the quarter cylinder's area at least


def test_right_stretch_is_the_polar_factor():
    from growshell.fem.model.shell_model import right_stretch

    rng = np.random.default_rng(3)
    G = np.eye(3) + 0.4 * rng.standard_normal((20, 3, 3))
    G[np.linalg.det(G) < 0] *= -1
    U = right_stretch(G)
    assert np.allclose(U, np.swapaxes(U, -1, -2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(U) > 0)
    assert np.allclose(U @ U, np.swapaxes(G, -1, -2) @ G, atol=1e-12)
    R = G @ np.linalg.inv(U)
    assert np.allclose(np.swapaxes(R, -1, -2) @ R, np.eye(3), atol=1e-10)
    S = U  # a symmetric positive tensor is its own stretch
    assert np.allclose(right_stretch(S), S, atol=1e-12)
