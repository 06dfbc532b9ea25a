"""The paper's special-case examples: the printed growth functions and a coarse simulation."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
import sympy
from paper_examples import EXAMPLES, R0, paper_problem

from growshell.expressions import THETA1, THETA2, Z
from growshell.fem.model.coefficients import lambdify_matrix

needs_ngsolve = pytest.mark.skipif(importlib.util.find_spec("ngsolve") is None, reason="needs NGSolve (fem extra)")


def test_design_matches_the_printed_growth_functions():
    """growshell.growth.design (Eq:GT1) reproduces the lambdas printed in section 4.1."""
    from importlib.resources import files

    from growshell.case import load_case
    from growshell.fem.pipeline.simulate import problem_from_design
    from growshell.growth.design import design

    import dataclasses

    case = load_case(files("growshell") / "examples" / "morning-glory.toml")
    case = dataclasses.replace(case, thickness_order="first")  # the paper's scheme (exact: the default)
    p = problem_from_design(case, design(case, grid=(41, 41)))
    q = paper_problem("morning-glory")
    assert p.is_symbolic
    rng = np.random.default_rng(0)
    (a1, b1), (a2, b2) = q.domain
    t1, t2, z = rng.uniform(a1, b1, 40), rng.uniform(a2, b2, 40), rng.uniform(0, q.thickness, 40)
    Gd = lambdify_matrix(p.growth_symbolic)(t1, t2, z)
    Gp = lambdify_matrix(q.growth_symbolic)(t1, t2, z)
    assert np.max(np.abs(Gd - Gp)) < 1e-12


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_printed_growth_stretches_the_base_into_the_target_metric(name):
    """At Z = 0 the printed lambda1, lambda2 are the target's |x,1| and |x,2| (Eq:GT1 with the
    stress-free condition), so G maps the reference tangents to vectors of the target's lengths."""
    ex = EXAMPLES[name]
    x = sympy.Matrix(ex["target"])
    speed = [sympy.lambdify((THETA1, THETA2), sympy.sqrt(x.diff(t).dot(x.diff(t))), "numpy") for t in (THETA1, THETA2)]
    lam = [sympy.lambdify((THETA1, THETA2), ex[k].subs(Z, 0), "numpy") for k in ("lambda1", "lambda2")]
    (a1, b1), (a2, b2) = (tuple(float(v) for v in d) for d in ex["domain"])
    rng = np.random.default_rng(1)
    t1, t2 = rng.uniform(a1, b1, 50), rng.uniform(a2, b2, 50)
    for f, g in zip(speed, lam):
        assert np.allclose(np.broadcast_to(g(t1, t2), t1.shape), f(t1, t2), rtol=1e-12, atol=1e-12)
    G = lambdify_matrix(paper_problem(name).growth_symbolic)(t1, t2, 0 * t1)
    g1 = R0 * np.stack([-np.sin(t1), np.cos(t1), 0 * t1], -1)  # the reference tangent s,1
    assert np.allclose(np.linalg.norm(np.einsum("nij,nj->ni", G, g1), axis=-1), speed[0](t1, t2), rtol=1e-12)


@needs_ngsolve
@pytest.mark.slow
def test_coarse_sweet_melon():
    """Full growth of the sweet melon on a coarse mesh (6 x 3 x 1, Q3): the sphere, roughly."""
    from growshell.fem import SimulationSettings, simulate_growth

    st = SimulationSettings(elements=(6, 3, 1), order=3, compile="plain", threads=1, tolerance=1e-8)
    r = simulate_growth(paper_problem("sweet-melon"), st)
    assert r.summary["final"]["converged"]
    assert r.rms_error < 5e-3 and r.max_error < 1e-2
    # the target is the sphere of radius 4 (bbox diagonal 8 sqrt(3) over the full sphere, less here)
    assert r.summary["steps"]["accepted"] >= 5 and 13 < r.summary["shape_error"]["bbox_diagonal"] < 8 * 3 ** 0.5
