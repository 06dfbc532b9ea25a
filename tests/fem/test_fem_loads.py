"""Held and loaded shells against closed forms: a cantilever strip under its own weight (the
linear beam and the elastica) and a thick tube under internal pressure (Lame)."""

from __future__ import annotations

import numpy as np
import pytest

import growshell as gs
from growshell.errors import ConvergenceError
from growshell.loads import Loads
from growshell.references import CANTILEVER_CASE, PRESSURISED_TUBE_CASE, TUBE_PRESSURE, lame_inner_displacement
from growshell.references import cantilever_elastica as elastica

E = 906512.0   # Pa, the default Young's modulus
G = 9.81

#: A flat strip, length L = 1 m along theta2, width = thickness = 0.05 m, clamped at theta2 = 0;
#: its target is itself (no growth): only the weight deforms it.
STRIP = CANTILEVER_CASE
T = 0.05


def _strip(density: float, after: bool = False, **settings):
    case = gs.parse_case(STRIP)
    sim = gs.simulate(gs.design(case, grid=(11, 11)), elements=(1, 16, 1), order=4, compile="plain",
                      loads=Loads(gravity=(0.0, 0.0, -G), density=density, load_after_growth=after), **settings)
    tip = np.isclose(sim.theta2, 1.0)
    return sim, (sim.base_positions[tip] - sim.target_positions[tip]).mean(axis=0)


def test_elastica_reference_has_the_linear_limit():
    """For small loads the elastica's tip deflection is the beam's alpha / 8."""
    assert elastica(1e-3)[0] == pytest.approx(1e-3 / 8, rel=1e-4)


@pytest.mark.needs_ngsolve
def test_cantilever_under_its_own_weight_small_load():
    """Tip deflection q L^4 / (8 E I) of the clamped strip (q = rho g b t, I = b t^3 / 12)."""
    density = 0.154                      # delta / L = 1e-3
    sim, d = _strip(density)
    linear = 1.5 * density * G / (E * T ** 2)
    assert d[2] == pytest.approx(-linear, rel=5e-3)
    assert sim.summary["supports"]["clamped"] == ["theta2_start"]
    assert sim.summary["loads"]["ramp"].startswith("with the growth")
    assert sim.summary["shape_error"]["alignment"].startswith("none")
    # no rigid motion: the error is the deflection itself
    assert sim.shape_error.max_abs == pytest.approx(linear, rel=2e-2)


@pytest.mark.needs_ngsolve
@pytest.mark.slow
@pytest.mark.parametrize("after", [False, True])
def test_cantilever_large_deflection_against_the_elastica(after):
    """alpha = q L^3 / EI = 3: the beam says delta = 0.375 L, the elastica 0.340 L; the bottom
    fibre moves by the centre line's displacement less (t/2)(sin, cos - 1) of the tip's turn.
    Ramping the weight with the (trivial) growth, or after it on the mounted strip, reaches the
    same state."""
    alpha = 3.0
    density = alpha * E * T ** 2 / (12 * G)
    sim, d = _strip(density, after)
    delta, x_tip, th = elastica(alpha)
    assert d[2] == pytest.approx(-delta + T / 2 * (1 - np.cos(th)), rel=5e-3)
    assert d[1] == pytest.approx(x_tip - 1.0 - T / 2 * np.sin(th), rel=2e-2)
    assert abs(d[2]) < 0.95 * alpha / 8       # far from the linear value
    assert sim.summary["loads"]["ramp"].startswith("after" if after else "with")
    # after the growth the strip grew free on three points and was mounted on its clamp at s = 1
    assert ("mounted" in sim.summary["supports"]) == after
    assert sim.summary["path"]["phases"][-2:] == (["mount", "load"] if after else ["growth", "final"])


@pytest.mark.needs_ngsolve
def test_a_load_path_that_fails_says_where():
    """The message of a failed load path names s and the load factor."""
    with pytest.raises(ConvergenceError, match=r"reached s = [0-9.e-]+, load factor [0-9.e-]+"):
        _strip(2000.0, max_steps=2)


#: A thick tube, radii a = 1 and b = 1.5 (2h = 0.5, n outward: the base is the inner wall),
#: 12 long and clamped at both ends; nu = 0, so that the ends' only effect is a bending layer
#: that decays over about sqrt(R t) (e^-10 at mid-length).
TUBE = PRESSURISED_TUBE_CASE


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_thick_tube_under_internal_pressure_against_lame():
    """Lame (plane strain), nu = 0, at mid-length (measured: 0.04 % off)."""
    sim = gs.simulate(gs.parse_case(TUBE), elements=(8, 12, 1), order=4)
    mid = np.isclose(sim.theta2, 6.0)
    P = sim.base_positions[mid]
    u_r = np.hypot(P[:, 0], P[:, 1]) - 1.0
    lame = lame_inner_displacement(TUBE_PRESSURE, 1.0, 1.5, E, 0.0)
    assert u_r == pytest.approx(lame, rel=1e-3)
    assert np.allclose(P[:, 2], 6.0, atol=1e-9)
    assert sim.summary["loads"]["pressure"] == 100.0
