"""The paper's examples grown from the reference along their bundled growth histories (slow).

- The printed tendril (``pumpkin-tendril``): its target normal points into the tube, so its
  stress-free design is the cylinder turned inside out; its ``[growth_path]`` everts the tube
  (the cylinder opens like a flower about its end circle and closes on the other side, in
  coordinates that bend the straight tube into the helix) and must reach the printed target,
  not its mirror image.
- The Cereus and the tendril with its shell outside: their histories are regular (general case,
  the stretch of each member per step) and replace the paper's ramp; each must reach its target.

- The apple on the authors' own shell, 2h = 0.01 (issue 24 item 2), from the cylinder along the
  bundled history: its pole-closing step crept (15 and more Newton iterations, then an RMS of
  3.7e-4 at 2h = 0.02) until the reference was interpolated in the displacement's space
  (isoparametric, :meth:`growshell.fem.discretisations.regions.BoxRegion.interpolated_jacobian`).
"""

from __future__ import annotations

import pytest

import growshell

TOLERANCE = 5e-4


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_the_printed_tendril_grows_from_the_cylinder_into_the_target_not_its_mirror_image():
    """The bundled eversion history: every step designed from x_s, RMS < 5e-4 to the printed
    target and no mirror-image warning."""
    case = growshell.load_example("pumpkin-tendril")
    assert case.growth_path is not None
    sim = growshell.simulate(case)
    summary = sim.summary
    assert summary["path_used"] == "designed"
    assert not any("mirror image" in w for w in summary["warnings"])
    assert sim.shape_error.rms < TOLERANCE


@pytest.mark.needs_ngsolve
@pytest.mark.slow
@pytest.mark.parametrize("name", ["cereus-forbesii-spiralis", "pumpkin-tendril-outside"])
def test_the_general_case_examples_grow_along_their_histories(name):
    """The case file's defaults (designed path): RMS < 5e-4 to the target, each step within
    1e-3 of its designed shell x_s (the tendril: 3e-6; the Cereus drifts along the helicoid's soft
    twist between its designed shells, up to 3.7e-4, and settles at 6.9e-6)."""
    case = growshell.load_example(name)
    sim = growshell.simulate(case)
    summary = sim.summary
    assert summary["path_used"] == "designed" and summary["passed"]
    assert sim.shape_error.rms < TOLERANCE
    steps = summary["growth_history"]["steps"]
    assert steps[-1]["s"] == 1.0 and max(st["shape_error_rms"] for st in steps) < 1e-3


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_the_apple_on_the_authors_thinner_shell_grows_from_the_cylinder():
    """2h = 0.01 (the bundled apple has 0.02): the designed history closes the pole at s = 1 in
    a few Newton iterations and the grown shell is within 5e-4 of the apple (measured: one
    iteration per path step, RMS 1.6e-7)."""
    from growshell.case import parse_case

    text = growshell.bundled_examples()["apple"]
    assert text.count("thickness = 0.02") == 1
    case = parse_case(text.replace("thickness = 0.02", "thickness = 0.01"), "apple.toml")
    assert case.thickness == 0.01
    sim = growshell.simulate(case)
    summary = sim.summary
    assert summary["path_used"] == "designed" and summary["passed"]
    assert sim.shape_error.rms < TOLERANCE
    steps = summary["growth_history"]["steps"]
    assert steps[-1]["s"] == 1.0 and steps[-1]["newton"] <= 5
