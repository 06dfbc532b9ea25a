"""The paper's special-case examples: the printed growth functions and a coarse simulation."""

from __future__ import annotations

import numpy as np
import pytest

from growshell.fem.coefficients import lambdify_matrix
from growshell.fem.paper_examples import EXAMPLES, paper_problem

ngsolve = pytest.importorskip("ngsolve")


def test_design_matches_the_printed_growth_functions():
    """growshell.growth.design (Eq:GT1) reproduces the lambdas printed in section 4.1."""
    from importlib.resources import files

    from growshell.case import load_case
    from growshell.fem.api import problem_from_design
    from growshell.growth.design import design

    case = load_case(files("growshell") / "examples" / "morning-glory.toml")
    p = problem_from_design(case, design(case, grid=(41, 41)))
    q = paper_problem("morning-glory")
    assert p.is_symbolic
    rng = np.random.default_rng(0)
    (a1, b1), (a2, b2) = q.domain
    t1, t2, z = rng.uniform(a1, b1, 40), rng.uniform(a2, b2, 40), rng.uniform(0, q.thickness, 40)
    Gd = lambdify_matrix(p.growth_symbolic)(t1, t2, z)
    Gp = lambdify_matrix(q.growth_symbolic)(t1, t2, z)
    assert np.max(np.abs(Gd - Gp)) < 1e-12


@pytest.mark.slow
def test_coarse_sweet_melon():
    """Full growth of the sweet melon on a coarse mesh (6 x 3 x 1, Q3): the sphere, roughly."""
    from growshell.fem import SimulationSettings, simulate_growth

    st = SimulationSettings(elements=(6, 3, 1), order=3, compile="plain", threads=1, tolerance=1e-8)
    r = simulate_growth(paper_problem("sweet-melon"), st)
    assert r.summary["final"]["converged"]
    assert r.rms_error < 5e-3 and r.max_error < 1e-2
    assert r.summary["steps"]["accepted"] >= 5 and r.summary["shape_error"]["bbox_diagonal"] > 13


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_paper_problems_are_valid(name):
    p = paper_problem(name)
    assert p.is_symbolic and p.thickness == 0.02
