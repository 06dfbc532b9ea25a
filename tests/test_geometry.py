"""Fundamental forms and curvatures against analytic references and identities."""

from __future__ import annotations

import numpy as np
import pytest
import sympy
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from growshell.expressions import THETA1 as t1, THETA2 as t2
from growshell.geometry import ParametricSurface
from growshell.geometry.validation import check_regular
from growshell.errors import DegenerateSurfaceError

sin, cos, sinh, cosh = sympy.sin, sympy.cos, sympy.sinh, sympy.cosh


def grid(a1, b1, a2, b2, n=17):
    return np.meshgrid(np.linspace(a1, b1, n), np.linspace(a2, b2, n), indexing="ij")


def test_plane_is_flat():
    s = ParametricSurface((2 * t1 + 1, t2, sympy.Integer(3))).evaluate(*grid(0, 1, 0, 1))
    E, F, G = s.first_fundamental_form
    assert np.allclose(E, 4) and np.allclose(F, 0) and np.allclose(G, 1)
    assert np.allclose(s.second_fundamental_form, 0)
    assert np.allclose(s.gaussian_curvature, 0) and np.allclose(s.mean_curvature, 0)


def test_cylinder_matches_paper_geoq():
    """Eq:geoq: E_r = R0^2, G_r = 1, L_r = -R0, N_r = 0, kappa1 = -1/R0, kappa2 = 0."""
    R0 = 4
    surface = ParametricSurface((R0 * cos(t1), R0 * sin(t1), t2))
    assert surface.first_fundamental_form == (R0**2, 0, 1)
    assert surface.second_fundamental_form == (-R0, 0, 0)
    assert surface.principal_curvatures == (sympy.Rational(-1, R0), 0)
    s = surface.evaluate(*grid(0, np.pi, 0, 4))
    assert np.allclose(s.n[..., :2], np.stack([np.cos(s.theta1), np.sin(s.theta1)], -1))
    kmax, kmin = s.principal_curvatures
    assert np.allclose(kmax, 0) and np.allclose(kmin, -1 / R0)


@pytest.mark.parametrize("R", [0.5, 4.0])
def test_sphere_gaussian_curvature(R):
    surface = ParametricSurface((R * cos(t1) * cos(t2), R * sin(t1) * cos(t2), R * sin(t2)))
    s = surface.evaluate(*grid(0, 2 * np.pi, -1.2, 1.2))
    assert np.allclose(s.gaussian_curvature, 1 / R**2, rtol=1e-12)
    assert np.allclose(np.abs(s.mean_curvature), 1 / R, rtol=1e-12)
    assert sympy.simplify(surface.gaussian_curvature - 1 / sympy.Float(R) ** 2) == 0


def test_torus_gaussian_curvature():
    R, r = 3, 1
    surface = ParametricSurface(((R + r * cos(t2)) * cos(t1), (R + r * cos(t2)) * sin(t1), r * sin(t2)))
    s = surface.evaluate(*grid(0, 2 * np.pi, 0, 2 * np.pi))
    expected = np.cos(s.theta2) / (r * (R + r * np.cos(s.theta2)))
    assert np.allclose(s.gaussian_curvature, expected, atol=1e-13)


@pytest.mark.parametrize(
    "position",
    [
        (cosh(t2) * cos(t1), cosh(t2) * sin(t1), t2),  # catenoid
        (t2 * cos(t1), t2 * sin(t1), 2 * t1),  # helicoid
    ],
    ids=["catenoid", "helicoid"],
)
def test_minimal_surfaces_have_zero_mean_curvature(position):
    s = ParametricSurface(position).evaluate(*grid(0, 2 * np.pi, 0.3, 1.5))
    assert np.max(np.abs(s.mean_curvature)) < 1e-13
    kmax, kmin = s.principal_curvatures
    assert np.allclose(kmax, -kmin, atol=1e-13)


def test_normal_derivatives_match_finite_differences():
    surface = ParametricSurface(((3 + cos(t2)) * cos(t1), (3 + cos(t2)) * sin(t1), sin(t2) + t1 / 5))
    T1, T2 = grid(0.1, 2.0, 0.2, 2.5, n=7)
    s = surface.evaluate(T1, T2)
    n1, n2 = s.normal_derivatives
    h = 1e-6
    fd1 = (surface.evaluate(T1 + h, T2).n - surface.evaluate(T1 - h, T2).n) / (2 * h)
    fd2 = (surface.evaluate(T1, T2 + h).n - surface.evaluate(T1, T2 - h).n) / (2 * h)
    assert np.allclose(n1, fd1, atol=1e-8) and np.allclose(n2, fd2, atol=1e-8)


def test_principal_directions_diagonalise_the_curvature():
    """d_max, d_min are orthonormal tangent vectors with normal curvatures kappa_max, kappa_min."""
    surface = ParametricSurface((t1, t2, t1**2 / 2 + t1 * t2 / 3 - t2**2 / 5))
    s = surface.evaluate(*grid(-1, 1, -1, 1, n=9))
    d_max, d_min = s.principal_directions
    kmax, kmin = s.principal_curvatures
    # normal curvature of a tangent direction d = a g1 + b g2 is II(d)/I(d)
    L, M, N = s.second_fundamental_form
    basis = np.linalg.inv(s.metric) @ np.stack([np.einsum("...i,...i", s.g1, d_max),
                                                np.einsum("...i,...i", s.g2, d_max)], -1)[..., None]
    a, b = basis[..., 0, 0], basis[..., 1, 0]
    assert np.allclose((L * a * a + 2 * M * a * b + N * b * b), kmax, atol=1e-12)
    assert np.allclose(np.einsum("...i,...i", d_max, d_min), 0, atol=1e-14)
    assert np.allclose(np.einsum("...i,...i", d_max, s.n), 0, atol=1e-14)


def test_a_cone_apex_is_singular_but_poles_with_a_tangent_plane_or_line_are_admitted():
    cone = ParametricSurface((t2 * cos(t1), t2 * sin(t1), t2))
    s = cone.evaluate(*grid(0, 2 * np.pi, 0, 1, n=11))
    with pytest.raises(DegenerateSurfaceError, match=r"target.position: singular parametrisation"):
        check_regular(s, "target.position")
    with pytest.raises(DegenerateSurfaceError, match=r"^target.position: singular point at theta2 = 0: .* apex"):
        check_regular(s, "target.position", allow_poles=True)
    # the sphere's pole (a tangent plane) and a cusp along the axis (a tangent line, the apple's kind)
    sphere = ParametricSurface((sin(t2) * cos(t1), sin(t2) * sin(t1), cos(t2)))
    cusp = ParametricSurface(((t2 - 1) ** 2 * cos(t1), (t2 - 1) ** 2 * sin(t1), t2))
    for surface, line in ((sphere, 0), (cusp, 5)):
        poles = check_regular(surface.evaluate(*grid(0, 2 * np.pi, 0, 2, n=11)), "target.position", allow_poles=True)
        assert poles[:, line].all() and poles.sum() == 11
    # a fold (g1 = 0 along a theta2-curve) is not a pole: still singular
    crease = ParametricSurface((t1**2, t2, sympy.Integer(0))).evaluate(*grid(-1, 1, 0, 1, n=11))
    with pytest.raises(DegenerateSurfaceError, match=r"theta = \(0, "):
        check_regular(crease, "target.position", allow_poles=True)
    # a point (every line collapsed) and a curve (g2 = 0 everywhere) are not surfaces with poles
    for degenerate in ((sympy.Integer(1), sympy.Integer(2), sympy.Integer(3)), (t1, t1, t1)):
        with pytest.raises(DegenerateSurfaceError, match=r"singular parametrisation"):
            check_regular(ParametricSurface(degenerate).evaluate(*grid(0, 1, 0, 1, n=5)), "target.position",
                          allow_poles=True)


@pytest.mark.parametrize("scale, match", [("1e300", "outside the range"), ("1e-300", "outside the range"),
                                          ("exp(exp(theta1))", "outside the range")])
def test_surfaces_beyond_floating_point_are_rejected_in_one_line(scale, match):
    scaled = ParametricSurface(tuple(sympy.sympify(scale) * c for c in (cos(t1), sin(t1), t2)))
    with pytest.raises(DegenerateSurfaceError, match=rf"^target.position: .*{match}"):
        check_regular(scaled.evaluate(*grid(0, 2 * np.pi, 0, 1, n=7)), "target.position", allow_poles=True)


def _rotation(a, b, c):
    def rot(axis, angle):
        m = np.eye(3)
        i, j = [k for k in range(3) if k != axis]
        m[i, i] = m[j, j] = np.cos(angle)
        m[i, j], m[j, i] = -np.sin(angle), np.sin(angle)
        return m

    return rot(2, a) @ rot(1, b) @ rot(0, c)


@settings(max_examples=15, deadline=None)
@given(
    a=st.floats(0.5, 2.0), b=st.floats(-0.4, 0.4), c=st.floats(0.5, 3.0),
    d=st.floats(-1.0, 1.0), e=st.floats(0.2, 2.0),
)
def test_gauss_theorema_egregium_for_surfaces_of_revolution(a, b, c, d, e):
    """K from the shape operator equals the Brioschi/Liouville K of the metric alone.

    For an orthogonal metric: K = -1/(2 sqrt(EG)) [ (E_2/sqrt(EG))_2 + (G_1/sqrt(EG))_1 ].
    """
    u = a + b * cos(c * t2)
    v = d * t2 + e * sin(t2)
    surface = ParametricSurface((u * cos(t1), u * sin(t1), v))
    g1, g2 = surface.tangents
    E, G = sympy.expand(g1.dot(g1)), sympy.expand(g2.dot(g2))
    W = sympy.sqrt(E * G)
    K_metric = -(sympy.diff(sympy.diff(E, t2) / W, t2) + sympy.diff(sympy.diff(G, t1) / W, t1)) / (2 * W)
    T1, T2 = grid(0, 2 * np.pi, 0, 3, n=9)
    # the profile (u, v) may stop (u' = v' = 0, e.g. b = 0 and d = -e at theta2 = 0): K is
    # undefined there, so only regular parametrisations on the grid are compared
    assume(np.min(sympy.lambdify((t1, t2), E * G, "numpy")(T1, T2)) > 1e-6)
    expected = sympy.lambdify((t1, t2), K_metric, "numpy")(T1, T2)
    assert np.allclose(surface.evaluate(T1, T2).gaussian_curvature, expected, rtol=1e-9, atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(angles=st.tuples(*[st.floats(-np.pi, np.pi)] * 3),
       shift=st.tuples(*[st.floats(-5, 5)] * 3))
def test_fundamental_forms_are_invariant_under_rigid_motions(angles, shift):
    position = sympy.Matrix([(2 + cos(t2)) * cos(t1), (2 + cos(t2)) * sin(t1), sin(t2) + t1 / 3])
    Q = sympy.Matrix(_rotation(*angles))
    moved = Q * position + sympy.Matrix(shift)
    T1, T2 = grid(0, 2 * np.pi, 0, 2 * np.pi, n=9)
    s0 = ParametricSurface(tuple(position)).evaluate(T1, T2)
    s1 = ParametricSurface(tuple(moved)).evaluate(T1, T2)
    for a, b in zip(s0.first_fundamental_form + s0.second_fundamental_form,
                    s1.first_fundamental_form + s1.second_fundamental_form):
        assert np.allclose(a, b, atol=1e-11)
    assert np.allclose(s0.principal_curvatures, s1.principal_curvatures, atol=1e-11)


def test_a_cylinder_closes_in_theta1_only_over_a_full_turn():
    from growshell.geometry.surface import is_closed_in_theta1

    cylinder = (4 * sympy.cos(t1), 4 * sympy.sin(t1), t2)
    assert is_closed_in_theta1(cylinder, ((0, 2 * np.pi), (0, 4)))
    assert not is_closed_in_theta1(cylinder, ((0, np.pi), (0, 4)))
    assert not is_closed_in_theta1((t1, t2, t1 * t2), ((0, 1), (0, 1)))
