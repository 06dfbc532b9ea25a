"""Fast unit tests of growshell.fem (no growth path solved here)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import sympy

from growshell.fem import GrowthProblem, SimulationSettings, THETA1, THETA2, Z, kabsch, settings_from_case, shape_error
from growshell.errors import GrowshellError


def test_import_does_not_load_ngsolve():
    code = "import sys, growshell.fem; assert 'ngsolve' not in sys.modules, 'ngsolve imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_symbols_match_expressions_module():
    from growshell.expressions import THETA1 as T1, THETA2 as T2

    assert T1 == THETA1 and T2 == THETA2
    assert Z == sympy.Symbol("Z", real=True)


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
    from growshell.fem.shape_error import self_contact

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


def test_mirror_error_recognises_the_opposite_handedness():
    from growshell.fem.shape_error import mirror_error

    target, _ = _coil(4.0, 21, 41)
    left = target * [1.0, -1.0, 1.0]  # the left-handed coil, same metric at every theta
    assert shape_error(left, target)["rms"] > 0.05
    assert mirror_error(left, target)["rms"] < 1e-12
    assert mirror_error(target, target)["rms"] > 0.05


def test_self_contact_ignores_seams_and_poles():
    from growshell.fem.shape_error import self_contact

    # a sphere from pole to pole, closed in theta1: the seam and the poles join target points
    T1, T2 = np.meshgrid(np.linspace(0, 2 * np.pi, 41), np.linspace(0, np.pi, 31), indexing="ij")
    S = np.stack([np.sin(T2) * np.cos(T1), np.sin(T2) * np.sin(T1), np.cos(T2)], axis=-1).reshape(-1, 3)
    assert self_contact(S, S, T1.shape)["pairs"] == 0
    assert self_contact(1.001 * S, S, T1.shape)["pairs"] == 0
    with pytest.raises(ValueError):
        self_contact(S[:-1], S[:-1], T1.shape)


def test_case_file_and_solver_know_the_same_paths_and_loads():
    import growshell.case as case_module
    from growshell.fem import problem

    assert case_module.PATHS == problem.PATHS and case_module.LOADS == problem.LOADS


def test_settings_from_case_fills_defaults():
    class CaseSim:
        elements = None
        order = 3
        youngs_modulus = None
        poisson_ratio = None
        incompressible = None
        path = "direct"
        initial_poisson_ratio = None
        max_steps = None
        tolerance = None

    s = settings_from_case(CaseSim())
    assert s.order == 3 and s.path == "direct" and s.poisson_ratio == 0.4995
    assert s.youngs_modulus == 906512.0 and s.incompressible is False and s.elements is None
    assert settings_from_case(None) == SimulationSettings()
    assert settings_from_case({"elements": [4, 2, 1]}).elements == (4, 2, 1)
    s = settings_from_case({"path_order": 4, "load": "stretch"})
    assert s.path_order == 4 and s.load == "stretch" and s.order == 4
    with pytest.raises(GrowshellError):
        settings_from_case({"path": "sideways"})
    with pytest.raises(GrowshellError):
        SimulationSettings(poisson_ratio=0.5)
    with pytest.raises(GrowshellError):
        SimulationSettings(elements=(4, 0, 1))
    with pytest.raises(GrowshellError, match="load"):
        SimulationSettings(load="quadratic")
    with pytest.raises(GrowshellError, match="final_formulation"):
        SimulationSettings(final_formulation="hybrid")
    with pytest.raises(GrowshellError, match="mixed"):
        SimulationSettings(incompressible=True, final_formulation="displacement")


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


ngsolve = pytest.importorskip("ngsolve")


@pytest.mark.parametrize("expr", [
    sympy.sin(THETA1) * sympy.cos(2 * THETA2) + THETA1 ** 3 / 7,
    sympy.sqrt(1 + THETA1 ** 2) ** 3 + sympy.exp(-THETA2) * sympy.log(2 + THETA1),
    sympy.asinh(2 * THETA1) / sympy.pi + sympy.tanh(THETA2) - sympy.atanh(THETA1 / 3),
    sympy.Abs(THETA1 - 0.5) + sympy.atan(THETA2) * (1 + Z) ** sympy.Rational(-3, 2) + sympy.acosh(2 + THETA2),
    THETA1 ** sympy.Rational(5, 2) + (THETA2 + 1) ** -2 + sympy.Max(THETA1, THETA2) + Z * sympy.cosh(THETA1),
])
def test_sympy_to_cf_matches_sympy(expr):
    from growshell.fem.coefficients import sympy_to_cf
    from growshell.fem.mesh import box_mesh

    box = box_mesh(((0.0, 1.0), (0.0, 1.0)), 0.5, (2, 2, 1))
    cf = sympy_to_cf(expr)
    f = sympy.lambdify((THETA1, THETA2, Z), expr, modules="numpy")
    pts = np.array([[0.1, 0.2, 0.1], [0.7, 0.3, 0.4], [0.45, 0.95, 0.25]])
    got = np.array([cf(box.mesh(*p)) for p in pts])
    want = np.array([f(*p) for p in pts], dtype=float)
    assert np.allclose(got, want, rtol=1e-13, atol=1e-13)


def test_sympy_to_cf_rejects_unknown():
    from growshell.errors import ExpressionError
    from growshell.fem.coefficients import sympy_to_cf

    with pytest.raises(ExpressionError):
        sympy_to_cf(sympy.Symbol("q") + THETA1)
    with pytest.raises(ExpressionError):
        sympy_to_cf(sympy.gamma(THETA1))


def test_table_interpolant_reproduces_smooth_field():
    from growshell.fem.coefficients import TableInterpolant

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


def test_periodic_box_mesh_identifies_seam():
    from growshell.fem.mesh import box_mesh, is_closed_in_theta1

    ref = (4 * sympy.cos(THETA1), 4 * sympy.sin(THETA1), THETA2)
    assert is_closed_in_theta1(ref, ((0, 2 * math.pi), (0, 4)))
    assert not is_closed_in_theta1(ref, ((0, math.pi), (0, 4)))
    box = box_mesh(((0, 2 * math.pi), (0, 4)), 0.02, (6, 2, 1), periodic=True)
    V = ngsolve.Periodic(ngsolve.H1(box.mesh, order=2))
    seam = V.GetDofNrs(ngsolve.NodeId(ngsolve.VERTEX, int(box.vertex[6, 1, 0])))
    first = V.GetDofNrs(ngsolve.NodeId(ngsolve.VERTEX, int(box.vertex[0, 1, 0])))
    assert seam == first
