"""Growth compensation of a held, loaded shell: the sensitivities of the equilibrium against
finite differences of re-solved equilibria, and a cantilever pre-bent by its growth so that
its own weight brings it flat."""

from __future__ import annotations

import json

import numpy as np
import pytest

import growshell as gs
from growshell.references import STRIP_CASE

from schema_check import assert_matches_schema

STRIP = STRIP_CASE + """[simulation]
path = "direct"
poisson_ratio = 0.3
elements = [1, 6, 1]
order = 3
[simulation.supports]
clamped = ["theta2 = 0"]
[simulation.loads]
gravity = [0.0, 0.0, -9.81]
density = 5.0
"""


def _solved_run(text: str):
    import ngsolve as ngs

    from growshell.fem import problem_from_design
    from growshell.fem.pipeline.simulate import new_run
    from growshell.settings import settings_from_case
    from growshell.fem.pipeline.phases import run_phases
    from growshell.fem.pipeline.plan import plan

    case = gs.parse_case(text)
    design = gs.design(case, grid=(11, 11))
    settings = settings_from_case(case.simulation, compile="plain")
    problem = problem_from_design(case, design)
    ngs.SetNumThreads(2)
    run = new_run(problem, settings, plan(problem, settings), None)
    run_phases(run)
    return run


@pytest.mark.needs_ngsolve
def test_sensitivities_match_finite_differences_of_the_equilibrium():
    """dr/dc_k from K du = -dg/dc_k equals (r(c + e) - r(c - e)) / 2e of re-solved equilibria."""
    from growshell.fem.compensation.fit import formula_compensator
    from growshell.growth.correction import CorrectionBasis

    run = _solved_run(STRIP)
    comp = formula_compensator(run, CorrectionBasis(run.shell.problem.domain, False, 1, run.shell.thickness))
    J, _ = comp.sensitivities(run.x)
    assert J.shape == (comp.residual(run.x).size, comp.basis.size)
    x0 = run.x.CreateVector(copy=True)
    for k in (4, 15):          # stretch 22 (0, 0) and bending 22 (0, 1) (the weight bends along theta2)
        eps = 1e-4
        sides = []
        for sign in (1, -1):
            x = x0.CreateVector(copy=True)
            comp.apply(sign * eps * comp.basis.unit(k))
            assert comp.solve(x).converged
            sides.append(comp.residual(x))
        fd = (sides[0] - sides[1]) / (2 * eps)
        assert np.linalg.norm(J[:, k] - fd) <= 1e-4 * np.linalg.norm(fd)
        assert np.linalg.norm(fd) > 0
    comp.apply(np.zeros(comp.basis.size))


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_a_cantilever_pre_bent_by_its_growth_is_flat_under_its_weight(tmp_path):
    """Uncorrected, the strip sags by 1.7 % of its diagonal; corrected (degree 2, 54 coefficients)
    to the tolerance 1e-4 (measured: 9.2e-5 after 5 iterations, 182 times smaller), asserted at
    least 50 times smaller."""
    case = gs.parse_case(STRIP)
    result = gs.compensate(gs.design(case, grid=(11, 11)), degree=2, tolerance=1e-4, max_iterations=8,
                           compile="plain")
    err = result.summary["shape_error"]
    assert err["uncorrected"]["rms"] > 1e-2
    assert result.reached and err["corrected"]["rms"] <= 1e-4
    assert err["corrected"]["rms"] < err["uncorrected"]["rms"] / 50
    history = result.summary["history"]
    assert [h["iteration"] for h in history] == list(range(len(history)))
    assert all(b["rms"] < a["rms"] for a, b in zip(history, history[1:]))
    # the corrected growth bends the strip up (G1_yy < 0 near the clamp: the base grows less)
    assert result.design.checks["compensation"]["stress_free"] is False
    result.save(tmp_path / "out")
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"growth.csv", "summary.json", "deformed_base.csv", "simulation.json", "compensation.json",
            "compensation.png", "case.toml"} <= names
    saved = json.loads((tmp_path / "out" / "compensation.json").read_text())
    for name in ("compensation", "simulation", "summary"):
        assert_matches_schema(tmp_path / "out" / f"{name}.json", name)
    assert saved["reached"] and saved["stress_free"] is False
    sim = json.loads((tmp_path / "out" / "simulation.json").read_text())
    assert sim["shape_error"]["rms"] == pytest.approx(err["corrected"]["rms"])
    assert sim["compensation"]["reached"]
    # read back, the corrected tables G0', G1' simulate to the same shape (G' = G0' + Z G1' here:
    # the flat strip's G1 = 0, so the dropped Z^2 G1 B vanishes; measured equal to 1e-12)
    again = gs.simulate(gs.read_design(tmp_path / "out", case=case), compile="plain")
    assert again.shape_error.rms == pytest.approx(err["corrected"]["rms"], rel=1e-6)


def _sagging_plate(tmp_path, n: int = 5, order: int = 2) -> str:
    """A flat square plate mesh (side 2, 2h = 0.02) clamped along its boundary, sagging under its
    weight (rho = 20)."""
    from growshell.mesh_examples import obj_text, parameter_mesh

    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
    (tmp_path / "plate.obj").write_text(obj_text(np.column_stack([theta, np.zeros(len(theta))]), faces))
    case = tmp_path / "plate.toml"
    case.write_text('name = "plate"\n[reference]\nmesh = "plate.obj"\n[target]\nmesh = "plate.obj"\n'
                    f'[shell]\nthickness = 0.02\n[simulation]\norder = {order}\npath = "direct"\n'
                    'poisson_ratio = 0.3\n[simulation.supports]\nclamped = ["boundary"]\n'
                    '[simulation.loads]\ngravity = [0.0, 0.0, -9.81]\ndensity = 20.0\n')
    return str(case)


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_a_clamped_plate_mesh_is_pre_bent_against_its_weight(tmp_path):
    """A mesh case: the prisms' growth corrected on the plate's own coordinates.  Uncorrected the
    plate sags by 8.3e-4 of the diagonal (RMS); one iteration of degree 2 (54 coefficients) brings
    it to 4.8e-5 (measured: 17 times smaller; degree 1: 3.4 times), asserted at least 10 times."""
    result = gs.compensate(_sagging_plate(tmp_path), degree=2, tolerance=1e-6, max_iterations=1, compile="plain")
    err = result.summary["shape_error"]
    assert err["uncorrected"]["rms"] == pytest.approx(8.31e-4, rel=0.05)
    assert err["corrected"]["rms"] < err["uncorrected"]["rms"] / 10
    assert not result.reached and result.summary["reason"].startswith("max_iterations")
    assert result.summary["correction"]["coordinates"] == "coordinates in the reference plate's plane"
    checks = result.design.checks
    assert checks["compensation"]["stress_free"] is False and checks["compensation"]["metric_change_max"] > 0
    assert "metric" in checks["stress_free_design"]
    result.save(tmp_path / "out")
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"growth_faces.csv", "growth_vertices.csv", "deformed_base.csv", "simulation.json",
            "compensation.json", "compensation.png"} <= names
    for name in ("compensation", "simulation", "summary"):
        assert_matches_schema(tmp_path / "out" / f"{name}.json", name)
    rows = np.loadtxt(tmp_path / "out" / "deformed_base.csv", delimiter=",", skiprows=1)
    assert rows.shape == (25, 4)       # vertex, x, y, z: the flat plate's, to the corrected error
    assert np.sqrt(np.mean(rows[:, 3] ** 2)) / np.sqrt(8.0) == pytest.approx(err["corrected"]["rms"], rel=0.2)
    sim = json.loads((tmp_path / "out" / "simulation.json").read_text())
    assert sim["shape_error"]["rms"] == pytest.approx(err["corrected"]["rms"])
    assert (tmp_path / "plate.obj").exists() and (tmp_path / "plate.toml").exists()
    # the corrected design read back from its files simulates to the corrected shape
    again = gs.simulate(gs.read_design(tmp_path / "out", case=gs.load_case(_sagging_plate(tmp_path))),
                        compile="plain")
    assert again.shape_error.rms == pytest.approx(err["corrected"]["rms"], rel=1e-3)
    with pytest.raises(gs.GrowshellError, match="already compensated"):
        gs.compensate(result.design)


@pytest.mark.needs_ngsolve  # compensate asks for NGSolve before it checks the supports
def test_compensate_needs_a_held_shell(tmp_path):
    from growshell.errors import GrowshellError

    with pytest.raises(GrowshellError, match="simulation.supports.clamped: compensate needs a held shell"):
        gs.compensate(gs.load_example("plate-saddle", tmp_path))


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_compensate_command_writes_the_corrected_design_and_simulation(tmp_path):
    from growshell.cli.main import main

    case = tmp_path / "strip.toml"
    case.write_text(STRIP)
    out = tmp_path / "out"
    assert main(["compensate", str(case), "--out", str(out), "--grid", "11", "11", "--degree", "2",
                 "--tolerance", "1e-4", "--no-progress"]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"growth.csv", "deformed_base.csv", "compensation.json", "simulation.json"} <= names
    for name in ("compensation", "simulation", "summary"):
        assert_matches_schema(out / f"{name}.json", name)
    # a tolerance out of reach: the best correction is written, exit status 3
    assert main(["compensate", str(case), "--out", str(tmp_path / "tight"), "--grid", "11", "11", "--degree", "0",
                 "--iterations", "1", "--tolerance", "1e-9", "--no-progress"]) == 3
    assert json.loads((tmp_path / "tight" / "compensation.json").read_text())["reached"] is False
    assert_matches_schema(tmp_path / "tight" / "compensation.json", "compensation")
    with pytest.raises(SystemExit) as bad:
        main(["compensate", str(case), "--out", str(tmp_path / "bad"), "--degree", "9"])
    assert bad.value.code == 2 and not (tmp_path / "bad").exists()
    # a mesh case: degree 1 reaches the default tolerance 5e-4 (2.4e-4 measured) in one iteration
    plate = _sagging_plate(tmp_path)
    assert main(["compensate", plate, "--out", str(tmp_path / "mesh"), "--degree", "1", "--iterations", "1",
                 "--no-progress"]) == 0
    assert {"growth_faces.csv", "growth_mesh.npz", "deformed_base.csv", "compensation.json"} <= {
        p.name for p in (tmp_path / "mesh").iterdir()}
    for name in ("compensation", "simulation", "summary"):
        assert_matches_schema(tmp_path / "mesh" / f"{name}.json", name)
