"""The linear solvers of the Newton steps (growshell.fem.model.linear_solvers): the iterative one
(BDDC + CG inside an inexact Newton method) reaches the direct one's states and shape errors; the
``solver`` setting and the memory estimate's choice of it."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

import growshell as gs
from growshell.errors import GrowshellError
from growshell.fem import GrowthProblem, SimulationSettings, THETA1, THETA2, simulate_growth
from growshell.fem.discretisations.shells import shell_of
from growshell.fem.pipeline import cost
from growshell.fem.pipeline.plan import plan
from growshell.fem.solver import FORCING_FINAL, FORCING_MAX, forcing_term
from growshell.mesh_examples import obj_text, parameter_mesh, sample
from growshell.settings import SOLVERS, settings_from_case

SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")
REF = (4 * sympy.cos(THETA1), 4 * sympy.sin(THETA1), THETA2)
DOMAIN = ((0.0, math.pi / 2), (0.0, 2.0))
FAST = dict(elements=(4, 2, 1), order=3, compile="plain", tolerance=1e-9, threads=1)


def _mesh_case(tmp_path, n=5, simulation="order = 2", design=""):
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
    (tmp_path / "plate.obj").write_text(obj_text(np.column_stack([theta, np.zeros(len(theta))]), faces))
    (tmp_path / "saddle.obj").write_text(obj_text(sample(SADDLE, theta), faces))
    (tmp_path / "case.toml").write_text('name = "saddle"\n[reference]\nmesh = "plate.obj"\n[target]\n'
                                        f'mesh = "saddle.obj"\n[shell]\nthickness = 0.05\n[simulation]\n{simulation}\n{design}')
    return tmp_path / "case.toml"


def _uniform(g=1.15):
    return GrowthProblem(REF, tuple(g * c for c in REF), DOMAIN, 0.02, growth_symbolic=g * sympy.eye(3),
                         name="uniform")


def _state(result) -> np.ndarray:
    model, vec = result.state
    values = vec.FV().NumPy()
    r = model.urange
    return np.array(values if r is None else values[r.start:r.stop])


# ---------------------------------------------------------------- the setting and the choice
def test_solver_is_a_validated_case_key():
    assert SimulationSettings().solver == "auto" and SOLVERS == ("direct", "iterative", "auto")
    assert SimulationSettings.from_table({"solver": "iterative"}).solver == "iterative"
    with pytest.raises(GrowshellError, match=r"^simulation\.solver: expected one of 'direct', 'iterative', "
                                             r"'auto', found 'cg'$"):
        SimulationSettings(solver="cg")


def test_forcing_term_falls_with_the_residual():
    assert forcing_term(1.0, 1.0) == FORCING_MAX
    assert forcing_term(1e-12, 1.0) == pytest.approx(1e-6)
    assert forcing_term(1e-30, 1.0) == FORCING_FINAL
    assert forcing_term(math.nan, 1.0) == FORCING_MAX


def test_auto_takes_the_iterative_solver_where_only_it_fits(tmp_path):
    design = gs.design(gs.load_case(_mesh_case(tmp_path, n=20, simulation="order = 2")))
    shell = shell_of(design)
    settings = settings_from_case(design.case.simulation)
    the_plan = plan(shell, settings)
    direct = cost.estimate(shell, the_plan, settings, "direct").peak_mib
    iterative = cost.estimate(shell, the_plan, settings, "iterative").peak_mib
    assert iterative < direct
    between = settings_from_case(design.case.simulation, max_memory=0.5 * (direct + iterative))
    choice = cost.choose_solver(shell, the_plan, between)
    assert choice["kind"] == "iterative" and "exceeds" in choice["reason"] and choice["requested"] == "auto"
    roomy = settings_from_case(design.case.simulation, max_memory=2 * direct)
    assert cost.choose_solver(shell, the_plan, roomy)["kind"] == "direct"
    neither = settings_from_case(design.case.simulation, max_memory=0.5 * iterative)
    assert cost.choose_solver(shell, the_plan, neither)["kind"] == "direct"
    forced = settings_from_case(design.case.simulation, max_memory=0.5 * (direct + iterative), solver="direct")
    assert cost.choose_solver(shell, the_plan, forced) == {"kind": "direct", "reason": "set by the user",
                                                           "requested": "direct"}
    assert cost.solver_of({"solver": choice}, between) == "iterative"
    assert cost.solver_of(None, between) == "direct"


# ---------------------------------------------------------------- the same states
@pytest.mark.needs_ngsolve
def test_iterative_newton_reaches_the_direct_state_on_a_formula_case():
    settings = dict(FAST, path="from-target", poisson_ratio=0.3)   # displacement formulation: few Krylov steps
    direct = simulate_growth(_uniform(), SimulationSettings(**settings, solver="direct"))
    iterative = simulate_growth(_uniform(), SimulationSettings(**settings, solver="iterative"))
    u_d, u_i = _state(direct), _state(iterative)
    assert np.max(np.abs(u_i - u_d)) < 1e-7 * max(1.0, np.max(np.abs(u_d)))
    assert iterative.rms_error == pytest.approx(direct.rms_error, rel=1e-6)
    record = iterative.summary["solver"]
    assert record["kind"] == "iterative" and record["reason"] == "set by the user"
    final = record["models"]["final"]
    assert final["krylov_iterations"] > 0 and len(final["krylov_per_newton_step"]) == final["newton_steps"]
    assert direct.summary["solver"]["models"]["final"]["krylov_iterations"] == 0


@pytest.mark.slow
@pytest.mark.needs_ngsolve
def test_the_augmented_lagrangian_reuses_the_held_tangent_for_the_same_state(monkeypatch):
    """The sweet melon's mixed final solve (nu = 0.4995, augmented Lagrangian, 6 x 3 x 1 Q3): an
    outer iteration after one whose inner solve converged at its first correction starts with a
    chord step of the held factor (the multiplier update leaves the Hessian as it was); it
    reaches the shape of fresh Newton steps with fewer Hessian assemblies."""
    from growshell.fem.model.shell_model import ShellModel

    design = gs.design(gs.load_example("sweet-melon"), grid=(21, 21))
    settings = dict(elements=(6, 3, 1), order=3, compile="plain", threads=1)
    chord = gs.simulate(design, **settings)
    monkeypatch.setattr(ShellModel, "holds_tangent", property(lambda self: False))
    fresh = gs.simulate(design, **settings)
    assert chord.plan.final.formulation == "mixed" and chord.plan.final_augmented
    assert chord.shape_error.rms == pytest.approx(fresh.shape_error.rms, rel=1e-6)
    used = chord.summary["newton_iterations"]["final"], fresh.summary["newton_iterations"]["final"]
    assert used[0] <= used[1] - 3, used


@pytest.mark.needs_ngsolve
def test_iterative_and_direct_give_the_same_shape_error_on_a_mesh_case(tmp_path):
    """The full simulation (growth path of a 5 times thicker shell at nu = 0, thickness
    continuation, the nu = 0.4995 mixed final solve): the same shape error to 3 digits."""
    # the paper's first order in Z: a shape error well above round-off (the exact design reaches ~1e-16)
    case = gs.load_case(_mesh_case(tmp_path, design='[design]\nthickness_order = "first"\n'))
    design = gs.design(case)
    results = {kind: gs.simulate(design, solver=kind, compile="plain", threads=1) for kind in ("direct", "iterative")}
    rms = {kind: r.summary["shape_error"]["rms"] for kind, r in results.items()}
    assert rms["direct"] > 1e-6 and rms["iterative"] == pytest.approx(rms["direct"], rel=1e-3, abs=0)
    assert np.max(np.abs(_state(results["iterative"]) - _state(results["direct"]))) < 1e-7
    assert results["iterative"].summary["converged"] and results["direct"].summary["converged"]
    assert [r.summary["solver"]["kind"] for r in results.values()] == ["direct", "iterative"]


@pytest.mark.needs_ngsolve
def test_conjugate_gradients_solves_spd_and_reports_indefinite():
    import ngsolve as ngs

    from growshell.fem.model.linear_solvers import conjugate_gradients

    def matrix(values):
        n = len(values)
        return ngs.la.SparseMatrixd.CreateFromCOO(list(range(n)), list(range(n)), list(values), n, n)

    A, P = matrix([4.0, 2.0, 1.0]), matrix([1.0, 1.0, 1.0])
    b, x = ngs.BaseVector(3), ngs.BaseVector(3)
    b.FV().NumPy()[:] = [1.0, 1.0, 1.0]
    its, status = conjugate_gradients(A, P, b, x, 1e-12, 10)
    assert status == "converged" and its <= 3
    assert np.allclose(x.FV().NumPy(), [0.25, 0.5, 1.0])
    assert np.dot(b.FV().NumPy(), x.FV().NumPy()) > 0      # a descent direction of the quadratic model
    its, status = conjugate_gradients(matrix([1.0, -3.0, 1.0]), P, b, x, 1e-12, 10)
    assert status == "indefinite"
