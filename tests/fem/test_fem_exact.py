"""FE of the exact-in-thickness design: a thick morning glory grows into its target."""

from __future__ import annotations

import pytest

import growshell as gs


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_thick_morning_glory_exact_against_first_order():
    """2h = 0.08: the first-order design misses the target by O(h) (3.85e-4 RMS), the exact one
    only by the discretisation (measured 1.3e-6)."""
    text = gs.bundled_examples()["morning-glory"].replace("thickness = 0.02", "thickness = 0.08")
    first = gs.simulate(gs.design(gs.parse_case(text + '\n[design]\nthickness_order = "first"\n'), grid=(41, 41)))
    exact_case = gs.parse_case(text)  # exact: the default
    exact = gs.simulate(gs.design(exact_case, grid=(41, 41)))
    assert exact.summary["growth"]["thickness_order"] == "exact"
    assert first.shape_error.rms > 1e-4
    assert exact.shape_error.rms < 1e-5 < first.shape_error.rms / 30
