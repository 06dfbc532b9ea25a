"""The default thickness order is exact; a first-order design estimates its O(Z^2) remainder's
shape error and warns above shape_tolerance (growshell.growth.exact_thickness)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import growshell as gs
from growshell.case import parse_case
from growshell.growth.exact_thickness import (FIRST_ORDER_SHAPE_FACTOR, attach_first_order_estimate,
                                             first_order_misfit, first_order_shape_error)

# a half cylinder grown into a vase of revolution, 2h max|kappa| = 0.018: the first-order design
# misses 5e-4 in the FE (6.1e-4), the exact one reaches 4.1e-7 (docs/benchmarks.md)
VASE = """\
name = "vase"
[domain]
theta1 = [0.0, "pi"]
theta2 = [0.0, 2.0]
[reference]
position = ["cos(theta1)", "sin(theta1)", "theta2"]
[target]
position = ["(1 + 3*sin(pi*theta2/2)/10)*cos(theta1)", "(1 + 3*sin(pi*theta2/2)/10)*sin(theta1)", "theta2"]
[shell]
thickness = 0.02
"""


def test_exact_is_the_default_for_formula_and_mesh_cases(tmp_path):
    assert parse_case(VASE, "vase.toml").thickness_order == "exact"
    first = parse_case(VASE + '[design]\nthickness_order = "first"\n', "vase.toml")
    assert first.thickness_order == "first"
    from growshell.cli.main import main

    assert main(["examples", "plate-saddle", "--out", str(tmp_path / "ex")]) == 0
    assert gs.load_case(tmp_path / "ex" / "plate-saddle.toml").thickness_order == "exact"


@pytest.fixture(scope="module")
def vase_designs():
    case = parse_case(VASE, "vase.toml")
    return gs.design(case, grid=(41, 41)), gs.design(dataclasses.replace(case, thickness_order="first"), grid=(41, 41))


def test_the_exact_default_keeps_the_papers_growth_functions_and_G0_G1(vase_designs):
    """lambda^(0), lambda^(1) in summary.json and G0, G1 are the exact design's value and Z-derivative at 0."""
    exact, first = vase_designs
    assert exact.exact is not None and first.exact is None
    np.testing.assert_allclose(exact.G0, first.G0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(exact.G1, first.G1, rtol=0, atol=1e-14)
    assert exact.functions == first.functions
    assert "first_order_remainder" not in exact.checks


def test_a_first_order_design_fails_on_its_remainder_naming_the_fix(vase_designs):
    design = vase_designs[1]
    record = design.checks["first_order_remainder"]
    assert 5e-4 < record["shape_error_estimate"] < 2e-3  # the FE: 6.1e-4
    assert not design.passed and not record["passed"] and record["limit"] == 5e-4
    assert record["reason"] == (
        f'design.thickness_order = "first": the design\'s O(Z^2) remainder may leave a shape error of up to about '
        f'{record["shape_error_estimate"]:.1e}, above simulation.shape_tolerance = 0.0005: [design] thickness_order '
        '= "exact" (the default) removes it')
    assert design.verdict == "FAILED: self-check 'first_order_remainder' failed: " + record["reason"]
    assert not any("thickness_order" in w for w in design.warnings)  # a failure now, no longer a warning
    # 10 times thinner (G0, G1 do not depend on 2h): the estimate is O(h), and no warning
    thin_case = dataclasses.replace(design.case, thickness=0.002)
    bare = dataclasses.replace(design, case=thin_case, checks={k: v for k, v in design.checks.items()
                                                               if k not in ("first_order_remainder", "warnings")})
    thin = attach_first_order_estimate(bare)
    assert thin.checks["first_order_remainder"]["shape_error_estimate"] == pytest.approx(
        record["shape_error_estimate"] / 10, rel=0.05)
    assert thin.checks["first_order_remainder"]["passed"] and thin.passed


def test_misfit_moments_of_a_quadratic_misfit():
    """e(Z) = a Z^2 M: the thickness average a (2h)^2 / 3 |M| and the first moment 2h a |M| (by hand)."""
    a, twoh = 0.7, 0.1
    M = np.array([[1.0, 0.5, 0.0], [0.5, -2.0, 0.0], [0.0, 0.0, 0.0]])
    e_m, e_b = first_order_misfit(lambda Z: np.eye(3) + 2 * a * Z ** 2 * M, lambda Z: np.eye(3), twoh)
    assert e_m == pytest.approx(a * twoh ** 2 / 3 * np.linalg.norm(M), rel=1e-12)
    assert e_b == pytest.approx(twoh * a * np.linalg.norm(M), rel=1e-12)
    est = first_order_shape_error(np.array([e_m]), np.array([e_b]), diagonal=3.0)
    assert est == pytest.approx(FIRST_ORDER_SHAPE_FACTOR * (3.0 * e_b + e_m))


def test_a_first_order_mesh_design_estimates_its_remainder(tmp_path):
    """The same record per face on a mesh case; O(h): ten times thinner, ten times smaller."""
    from growshell.cli.main import main

    assert main(["examples", "plate-saddle", "--out", str(tmp_path)]) == 0
    case = dataclasses.replace(gs.load_case(tmp_path / "plate-saddle.toml"), thickness_order="first")
    record = gs.design(case).checks["first_order_remainder"]
    thin = gs.design(dataclasses.replace(case, thickness=case.thickness / 10)).checks["first_order_remainder"]
    assert 0 < record["shape_error_estimate"] < 1e-2 and record["shape_tolerance"] == 5e-4
    assert record["passed"] == (record["shape_error_estimate"] <= 5e-4) and thin["passed"]
    assert thin["shape_error_estimate"] == pytest.approx(record["shape_error_estimate"] / 10, rel=0.05)
    assert "first_order_remainder" not in gs.design(dataclasses.replace(case, thickness_order="exact")).checks
