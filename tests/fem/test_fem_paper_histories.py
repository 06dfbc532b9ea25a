"""The paper's examples grown from the reference along their bundled growth histories (slow).

- The printed tendril (``pumpkin-tendril``): its target normal points into the tube, so its
  stress-free design is the cylinder turned inside out; its ``[growth_path]`` everts the tube
  (the cylinder opens like a flower about its end circle and closes on the other side, in
  coordinates that bend the straight tube into the helix) and must reach the printed target,
  not its mirror image.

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
