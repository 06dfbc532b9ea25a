"""The paper's examples grown from the reference along their bundled growth histories (slow).

- The printed tendril (``pumpkin-tendril``): its target normal points into the tube, so its
  stress-free design is the cylinder turned inside out; its ``[growth_path]`` everts the tube
  (the cylinder opens like a flower about its end circle and closes on the other side, in
  coordinates that bend the straight tube into the helix) and must reach the printed target,
  not its mirror image.
- The Cereus and the tendril with its shell outside: their histories are regular (general case,
  the stretch of each member per step) and replace the paper's ramp; each must reach its target.

(The apple on the authors' own 0.01 shell, issue 24 item 2, still creeps at s = 1 and has no
test here yet: a failing run takes more than 25 minutes; ``benchmarks/paper_histories.py
simulate apple --thickness 0.01`` reproduces it.)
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
    twist between its designed shells, up to 3.7e-4 at s = 0.92, and settles at 4.5e-5)."""
    case = growshell.load_example(name)
    sim = growshell.simulate(case)
    summary = sim.summary
    assert summary["path_used"] == "designed" and summary["passed"]
    assert sim.shape_error.rms < TOLERANCE
    steps = summary["growth_history"]["steps"]
    assert steps[-1]["s"] == 1.0 and max(st["shape_error_rms"] for st in steps) < 1e-3
