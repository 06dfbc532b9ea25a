"""Growth along designed histories (``path = "designed"``, ``"blend"``) in the FE simulation."""

from __future__ import annotations

import json

import numpy as np
import pytest

import growshell
from growshell.case import parse_case
from growshell.settings import settings_from_case

FAST = dict(elements=(4, 2, 1), order=3, compile="plain", tolerance=1e-9, threads=1)

UNIFORM = """name = "uniform"
[domain]
theta1 = [0.0, "pi/2"]
theta2 = [0.0, 2.0]
[reference]
position = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
[target]
position = ["4.6*cos(theta1)", "4.6*sin(theta1)", "1.15*theta2"]
[shell]
thickness = 0.02
[growth_path]
position = ["(1 + 0.15*s)*4*cos(theta1)", "(1 + 0.15*s)*4*sin(theta1)", "(1 + 0.15*s)*theta2"]
"""


@pytest.mark.needs_ngsolve
def test_a_uniform_growth_family_reproduces_the_scaled_shell_at_every_step():
    """x_s = (1 + 0.15 s) s(theta): every converged step is that shell (up to the Q3 interpolation
    of the cylinder), stress-free, reached from the designed predictor in a few Newton
    iterations; simulation.json records the history per step."""
    sim = growshell.simulate(parse_case(UNIFORM, "uniform.toml"), **FAST)
    summary = sim.summary
    history = summary["growth_history"]
    assert summary["path_used"] == "designed" and summary["path"]["phases"] == ["designed", "final"]
    assert history["kind"] == "designed" and history["growth_per_step"].startswith("Eq:GT1")
    assert len(history["steps"]) == summary["steps"]["accepted"] >= 4
    for step in history["steps"]:
        assert step["shape_error_rms"] < 1e-4 and step["distortion"] < 1e-9
    # the intermediate steps start next to their solution; the last one moves on from the
    # history's growth (Eq:GT1 per step) to the case's own design (exact in the thickness)
    assert all(step["newton"] <= 3 for step in history["steps"][:-1]) and history["steps"][-1]["newton"] <= 6
    assert history["max_distortion"] < 1e-9 and history["newton_per_step_mean"] <= 3
    assert sim.shape_error.rms < 1e-4 and summary["passed"]
    json.dumps(summary)  # JSON-ready


@pytest.mark.needs_ngsolve
def test_intermediate_steps_solved_to_the_designed_tolerance_hand_on_no_error_that_matters():
    """The intermediate steps of a designed history stop at DESIGNED_STEP_TOLERANCE (1e-4):
    the correction that passes the test is applied, so the state handed on is off by the next
    correction only.  Against the same history solved to 1e-6 per step: each intermediate
    step takes one Newton iteration instead of two or three, the recorded steps agree to a
    quarter of the tolerance, and the grown shell is the same to 1e-9 of the diagonal."""
    from growshell.fem.pipeline.plan import DESIGNED_STEP_TOLERANCE

    assert DESIGNED_STEP_TOLERANCE == 1e-4
    loose = growshell.simulate(parse_case(UNIFORM, "uniform.toml"), **FAST)
    tight = growshell.simulate(parse_case(UNIFORM, "uniform.toml"), **FAST, step_tolerance=1e-6)
    steps = [h.summary["growth_history"]["steps"] for h in (loose, tight)]
    assert [st["s"] for st in steps[0]] == [st["s"] for st in steps[1]]
    assert all(st["newton"] == 1 for st in steps[0][:-1]) and all(st["newton"] >= 2 for st in steps[1][:-1])
    for a, b in zip(*steps):   # the state handed on is well within the step tolerance
        assert abs(a["shape_error_rms"] - b["shape_error_rms"]) < DESIGNED_STEP_TOLERANCE / 4
    assert steps[0][-1]["shape_error_rms"] == pytest.approx(steps[1][-1]["shape_error_rms"], rel=1e-3)
    moved = np.linalg.norm(loose.base_positions - tight.base_positions, axis=-1)
    diagonal = np.linalg.norm(np.ptp(tight.target_positions.reshape(-1, 3), axis=0))
    assert np.sqrt(np.mean(moved ** 2)) < 1e-9 * diagonal
    assert loose.shape_error.rms == pytest.approx(tight.shape_error.rms, rel=1e-6)


@pytest.mark.needs_ngsolve  # simulate asks for NGSolve before it checks the path
@pytest.mark.slow
def test_the_blend_path_is_refused_with_the_s_where_it_breaks():
    from growshell.errors import GrowshellError

    case = growshell.load_example("apple")
    with pytest.raises(GrowshellError, match=r'^.*apple\.toml: simulation\.path = "blend": the member x_s at '
                                             r's = 0\.0959'):
        growshell.simulate(case, path="blend", **FAST)


def test_the_ramp_stays_the_path_of_a_case_without_history():
    from growshell.api import bundled_examples
    from growshell.case import parse_case

    text = bundled_examples()["pumpkin-tendril-outside"].split("[growth_path]")[0]  # its history left out
    case = parse_case(text, "tube.toml")
    assert case.growth_path is None and settings_from_case(case.simulation).path == "compressible-start"
    assert settings_from_case(growshell.load_example("pumpkin-tendril-outside").simulation).path == "designed"


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_a_coarse_designed_apple_reaches_the_apple_not_the_hourglass():
    """The ramp grows the cylinder into an hourglass (RMS 0.18 of the bbox diagonal); along the
    ellipse family of the bundled case it grows into the apple: on this coarse mesh (Q3, 7 x 12)
    to about 2 % (the pole that closes at s = 1 is not resolved; 3.7e-4 at the default 13 x 24 Q4),
    each step of s <= 0.9 within 0.5 % of its designed shape x_s."""
    case = growshell.load_example("apple")
    assert case.growth_path is not None
    sim = growshell.simulate(case, elements=(7, 12, 1), order=3, threads=2)
    summary = sim.summary
    assert summary["final"]["converged"]
    assert sim.shape_error.rms < 0.05                  # the hourglass: 0.18
    assert sim.shape_error.mirror_rms > 10 * sim.shape_error.rms
    steps = summary["growth_history"]["steps"]
    assert max(st["shape_error_rms"] for st in steps if st["s"] <= 0.9) < 5e-3
    assert np.isfinite(summary["growth_history"]["max_distortion"])


@pytest.mark.needs_ngsolve
def test_the_stages_of_a_designed_path_are_stress_free():
    """The recorded stages (PVD, growth_stages.png) carry the history's growth G_s, not the ramp's."""
    sim = growshell.simulate(parse_case(UNIFORM, "uniform.toml"), **FAST)
    inner = [st for st in sim.stages if 0 < st["s"] < 1]
    assert inner
    for stage in inner:
        assert np.nanmax(stage["von_mises"]) < 1e-3 * sim.summary["material"]["shear_modulus"]
        k = 1 + 0.15 * stage["s"]
        assert np.allclose(np.linalg.det(stage["growth"]), k ** 2, rtol=1e-3)  # in-plane growth, G n = n
