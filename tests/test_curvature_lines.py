"""Numeric curvature-line coordinates (section 3.2): bases, leaf fans, eta nets, errors."""

from __future__ import annotations

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from growshell.errors import UmbilicPointError
from growshell.expressions import THETA1 as t1
from growshell.expressions import THETA2 as t2
from growshell.geometry import ParametricSurface
from growshell.geometry.curvature_line_integration import Chebyshev, Fourier, fundamentals, principal_frame
from growshell.growth.checks import metric_check
from growshell.geometry.surface import closed_directions
from growshell.growth.change_of_variables import check_coordinates, numeric_coordinates
from growshell.growth.general import _parts, first_order

pi, cos, sin = sympy.pi, sympy.cos, sympy.sin
CYLINDER = ParametricSurface((4 * cos(t1), 4 * sin(t1), t2))
TENDRIL = ((cos(t1) + 2) * cos(pi * t2 / 2), (cos(t1) + 2) * sin(pi * t2 / 2), sin(t1) + t2)


def grid(bounds, n=41):
    (a1, b1), (a2, b2) = bounds
    return np.meshgrid(np.linspace(a1, b1, n), np.linspace(a2, b2, n), indexing="ij")


def design_numeric(position, bounds, n=41, resolution=None, reference=CYLINDER):
    """Numeric eta, first-order growth tensor and metric residual, without a case file."""
    target = ParametricSurface(position)
    T1, T2 = grid(bounds, n)
    ref, tgt = reference.evaluate(T1, T2), target.evaluate(T1, T2)
    coords = numeric_coordinates(target, tgt, bounds, closed_directions(ref, tgt), resolution)
    eta, J, si, parts = _parts(reference, coords, ref, tgt, T1, T2)
    report = check_coordinates(coords, tgt, eta, J)
    G0, G1 = first_order(parts)
    metric = metric_check(ref, tgt, G0, G1)
    return coords, eta, report, max(metric["order0"], metric["order1"])


def test_principal_frame_matches_surface_sample():
    surface = ParametricSurface((t1 + t2**2 / 3, t2 - t1 * t2 / 5, sin(t1) * cos(t2) + t1 * t2 / 4))
    T1, T2 = grid(((0.1, 1.2), (0.2, 1.1)), 7)
    s = surface.evaluate(T1, T2)
    v_max, v_min, k_max, k_min = principal_frame(*fundamentals(s.g1, s.g2, s.r11, s.r12, s.r22))
    ref_max, ref_min = s.principal_curvatures
    np.testing.assert_allclose(k_max, ref_max, atol=1e-12)
    np.testing.assert_allclose(k_min, ref_min, atol=1e-12)
    d_max, d_min = s.principal_directions
    for v, d in ((v_max, d_max), (v_min, d_min)):
        space = v[..., :1] * s.g1 + v[..., 1:] * s.g2
        np.testing.assert_allclose(np.abs(np.einsum("...i,...i", space, d)), 1.0, atol=1e-12)


@pytest.mark.parametrize("basis", [Chebyshev((-1.0, 2.0)), Fourier(0.5, 2 * np.pi)])
def test_bases_interpolate_and_differentiate(basis):
    f = (lambda x: np.exp(np.sin(x))) if isinstance(basis, Fourier) else (lambda x: np.exp(x) * np.cos(x))
    df = (lambda x: np.cos(x) * np.exp(np.sin(x))) if isinstance(basis, Fourier) else \
        (lambda x: np.exp(x) * (np.cos(x) - np.sin(x)))
    n = 48 if isinstance(basis, Fourier) else 33
    coef = basis.coefficients(f(basis.nodes(n))[:, None], 0)[:, 0]
    x = np.linspace(*basis.range, 17)
    B, dB = basis.vander(x, n)
    np.testing.assert_allclose(B @ coef, f(x), atol=1e-13)
    np.testing.assert_allclose(dB @ coef, df(x), atol=1e-11)
    value, slope = basis.series(np.repeat(coef[:, None], x.size, 1), x)
    np.testing.assert_allclose(value, f(x), atol=1e-13)
    np.testing.assert_allclose(slope, df(x), atol=1e-11)


def test_tendril_fan_inverse_round_trip():
    coords, eta, _, _ = design_numeric(TENDRIL, ((0, 2 * np.pi), (0, 8)), n=21)
    fan = coords.fans[0]
    T1, T2 = grid(((0, 2 * np.pi), (0, 8)), 21)
    xi, _ = fan.xi_of(T1, T2)
    t, s = (T1, T2) if fan.tau == 0 else (T2, T1)
    np.testing.assert_allclose(fan.phi(t, xi)[0], s, atol=1e-12)
    assert coords.periodic == (True, False) and coords.kind == "numeric"
    assert coords.fans[0].periodic  # eta1 of the tendril: seeded along the closed theta1 direction


def test_tendril_converges_with_resolution():
    """The residual comes from the eta field actually built and falls with its resolution."""
    bounds = ((0, 2 * np.pi), (0, 8))
    residuals = [design_numeric(TENDRIL, bounds, n=31, resolution=(n + 1, n))[-1] for n in (16, 32, 64)]
    assert residuals[0] > 1e-4 and residuals[0] > 100 * residuals[1] > 100 * residuals[2]
    assert residuals[2] < 1e-7
    _, _, report, residual = design_numeric(TENDRIL, bounds, n=31)
    assert residual < 1e-9 and report["max_F_relative"] < 1e-9


profile = st.tuples(st.floats(1.5, 2.5), st.floats(0.05, 0.25), st.floats(0.5, 1.0))


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shape=profile, shear=st.floats(-0.6, 0.6).filter(lambda c: abs(c) > 0.05), closed=st.booleans())
def test_sheared_surface_of_revolution(shape, shear, closed):
    """theta1 -> theta1 + c theta2 on a surface of revolution: eta recovers meridians and parallels."""
    r0, a, b = (sympy.nsimplify(round(v, 3)) for v in shape)
    c = sympy.nsimplify(round(shear, 3))
    u = r0 + a * cos(b * t2)  # no umbilics: a b^2 (r0 + a) < 1
    phase = t1 + c * t2
    position = (u * cos(phase), u * sin(phase), t2)
    bounds = ((0.0, 2 * np.pi if closed else np.pi), (0.0, 3.0))
    coords, eta, report, residual = design_numeric(position, bounds, n=25)
    assert residual < 1e-8 and report["max_F_relative"] < 1e-8 and report["max_M_relative"] < 1e-8
    assert coords.periodic == (closed, False)
    T1, T2 = grid(bounds, 25)
    # eta2 = const on the parallels (theta2 = const), eta1 = const on the meridians (theta1 + c theta2 = const)
    np.testing.assert_allclose(eta[..., 1], T2, atol=1e-9)
    np.testing.assert_allclose(eta[..., 0], T1 + float(c) * (T2 - 1.5), atol=1e-9)


def test_non_constant_reference_curvature():
    """A torus reference (kappa* != kappa at eta != theta): the general Eq:GT2 still passes the metric check."""
    torus = ParametricSurface(((5 + cos(t2)) * cos(t1), (5 + cos(t2)) * sin(t1), sin(t2)))
    u = 2 + sympy.Rational(1, 5) * cos(t2)
    position = (u * cos(t1 + t2 / 3), u * sin(t1 + t2 / 3), t2)
    _, _, _, residual = design_numeric(position, ((0, np.pi), (0.5, 2.5)), n=21, reference=torus)
    assert residual < 1e-8


def test_sphere_and_plane_targets_are_umbilic():
    sphere = (2 * sin(t2) * cos(t1 + t2), 2 * sin(t2) * sin(t1 + t2), 2 * cos(t2))
    with pytest.raises(UmbilicPointError, match="every point is umbilic.*sphere"):
        design_numeric(sphere, ((0, 1.0), (0.5, 1.5)), n=11)
    plane = (t1 + t2 / 2, t2, sympy.Integer(0))
    with pytest.raises(UmbilicPointError, match="plane"):
        design_numeric(plane, ((0, 1.0), (0, 1.0)), n=11)


def test_isolated_umbilic_in_domain():
    """The triaxial ellipsoid (3, 2, 1) has an umbilic at theta = (-0.456, 0.912) in this parametrisation."""
    ellipsoid = (3 * sin(t2) * cos(t1 + t2 / 2), 2 * sin(t2) * sin(t1 + t2 / 2), cos(t2))
    with pytest.raises(UmbilicPointError, match=r"umbilic point in the domain near theta = \(-0\.4"):
        design_numeric(ellipsoid, ((-0.9, 0.9), (0.2, 1.2)), n=41)
