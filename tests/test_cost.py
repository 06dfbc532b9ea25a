"""The cost of a simulation, known before it starts: exact dofs, the order by size, the refusal."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import growshell as gs
from growshell.cli.main import main
from growshell.errors import GrowshellError
from growshell.fem.discretisations.shells import shell_of
from growshell.fem.pipeline import cost
from growshell.fem.pipeline.plan import Discretisation, plan
from growshell.geometry.triangle_mesh import TriangleMesh
from growshell.mesh_examples import obj_text, parameter_mesh, sample
from growshell.references import WIDER_CYLINDER_CASE
from growshell.settings import SimulationSettings, parse_size, settings_from_case

from schema_check import assert_matches_schema

SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")


def _mesh_case(tmp_path, n=7, simulation="order = 2"):
    tmp_path.mkdir(parents=True, exist_ok=True)
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
    (tmp_path / "plate.obj").write_text(obj_text(np.column_stack([theta, np.zeros(len(theta))]), faces))
    (tmp_path / "saddle.obj").write_text(obj_text(sample(SADDLE, theta), faces))
    (tmp_path / "case.toml").write_text('name = "saddle"\n[reference]\nmesh = "plate.obj"\n[target]\n'
                                        f'mesh = "saddle.obj"\n[shell]\nthickness = 0.02\n[simulation]\n{simulation}\n')
    return tmp_path / "case.toml"


# ---------------------------------------------------------------- dofs, against NGSolve
def _plate(points=(4, 5)) -> TriangleMesh:
    theta, faces = parameter_mesh(((0.0, 1.0), (0.0, 1.0)), points)
    return TriangleMesh(np.column_stack([theta, np.zeros(len(theta))]), faces,
                        normals=np.tile([0.0, 0.0, 1.0], (len(theta), 1)))


@pytest.mark.needs_ngsolve
@pytest.mark.parametrize("kind", ["box", "periodic box", "prisms"])
def test_dofs_and_integration_points_equal_ngsolves(kind):
    import ngsolve as ngs
    from ngsolve.comp import IntegrationRuleSpace

    from growshell.fem.discretisations.box import box_mesh
    from growshell.fem.discretisations.prisms import prism_mesh

    if kind == "prisms":
        plate = _plate()
        mesh = prism_mesh(plate, 0.1, 2).mesh
        entities = cost.prism_entities(plate.n_vertices, cost.triangle_edges(plate.faces), plate.n_faces, 2)
    else:
        periodic = kind == "periodic box"
        mesh = box_mesh(((0.0, 1.0), (0.0, 1.0)), 0.1, (4, 3, 2), periodic=periodic).mesh
        entities = cost.box_entities((4, 3, 2), periodic)
    assert (entities.vertices, entities.edges, entities.triangles + entities.quads, entities.cells) == (
        mesh.nv, mesh.nedge, mesh.nface, mesh.ne)
    for order in (1, 2, 3, 4):
        V = ngs.VectorH1(mesh, order=order)
        V = ngs.Periodic(V) if kind == "periodic box" else V
        for k in sorted({0, max(0, order - 2), order - 1}):
            mixed = ngs.FESpace([V, ngs.L2(mesh, order=k)])
            assert cost.dofs_of(entities, Discretisation((), order, "mixed", None), k) == mixed.ndof
        assert cost.dofs_of(entities, Discretisation((), order, "displacement", 0.3)) == V.ndof
        assert cost.integration_points(entities, order) == IntegrationRuleSpace(mesh, order=order).ndof


def test_the_formulas_per_entity():
    hexes, prisms = cost.box_entities((1, 1, 1)), cost.prism_entities(3, 3, 1, 1)
    # one hexahedron of order 4: 8 + 12*3 + 6*9 + 27 scalar dofs; one prism: 6 + 9*3 + 2*3 + 3*9 + 9
    assert cost.displacement_dofs(hexes, 4) == 3 * (8 + 36 + 54 + 27) == 3 * 125
    assert cost.displacement_dofs(prisms, 4) == 3 * (6 + 27 + 6 + 27 + 9)
    assert cost.pressure_dofs(hexes, 2) == 27 and cost.pressure_dofs(prisms, 2) == 18
    assert cost.cell_dofs("hex", 4, "mixed", 2) == 375 + 27
    assert cost.cell_dofs("prism", 4, "mixed", 2) == 225 + 18


# ---------------------------------------------------------------- the order by size
def test_a_large_mesh_runs_at_order_2_unless_the_order_is_set(tmp_path):
    large = gs.design(gs.load_case(_mesh_case(tmp_path / "large", n=34, simulation="layers = 1")))
    assert large.reference.n_faces == 2178 > cost.LARGE_MESH_FACES
    settings = settings_from_case(large.case.simulation)
    chosen = plan(shell_of(large), settings)
    assert (chosen.final.order, chosen.growth.order) == (2, 2)
    assert chosen.order_choice["order"] == 2 and "2178 faces > 2000" in chosen.order_choice["reason"]
    kept = plan(shell_of(large), settings_from_case(large.case.simulation, order=4))
    assert (kept.final.order, kept.growth.order, kept.order_choice["reason"]) == (4, 3, "set by the user")
    small = gs.design(gs.load_case(_mesh_case(tmp_path / "small", simulation="layers = 1")))
    today = plan(shell_of(small), settings_from_case(small.case.simulation))
    assert (today.final.order, today.growth.order, today.order_choice["reason"]) == (4, 3, "the default")


#: The 8k-face plate at order 2, direct solver (MiB, benchmarks/memory.py).
MEASURED_8K_DIRECT = 1024
#: Measured peaks (MiB, VmHWM of a fresh process, benchmarks/memory.py) of the plate -> saddle at
#: order 2, one layer, the default path, with the path model released: grid points per side,
#: solver, peak.
MEASURED_PEAKS = [(33, "direct", 438), (46, "direct", 622), (64, "direct", MEASURED_8K_DIRECT),
                  (33, "iterative", 376), (46, "iterative", 541), (64, "iterative", 864)]


@pytest.mark.parametrize("n, solver, measured", MEASURED_PEAKS)
def test_the_estimate_is_an_upper_estimate_of_the_measured_peaks(tmp_path, n, solver, measured):
    """Within 15 % above the measured peak (a little below at most: the fit's scatter)."""
    design = gs.design(gs.load_case(_mesh_case(tmp_path, n=n, simulation="layers = 1")))
    shell = shell_of(design)
    settings = settings_from_case(design.case.simulation)
    estimate = cost.estimate(shell, plan(shell, settings), settings, solver)
    assert 0.97 * measured <= estimate.peak_mib <= 1.15 * measured


def test_the_old_default_order_of_the_killed_run_is_estimated_ten_times_order_2(tmp_path):
    """The 8k-face plate at the old defaults (order 3 path, order 4 mixed final) was killed at
    20.3 GB with both models alive; at order 2 it takes MEASURED_8K_DIRECT MiB (benchmarks/memory.py;
    2713 MiB before the path model was released, 1260 MiB before the shift's matrix went float32,
    docs/benchmarks.md)."""
    design = gs.design(gs.load_case(_mesh_case(tmp_path, n=64, simulation="layers = 1")))
    shell = shell_of(design)
    old = settings_from_case(design.case.simulation, order=4)
    estimate = cost.estimate(shell, plan(shell, old), old)
    assert [m.dofs for m in estimate.models] == [433200, 1103019]
    old_peak = estimate.peak_mib
    now = settings_from_case(design.case.simulation)
    estimate = cost.estimate(shell, plan(shell, now), now)
    assert [m.dofs for m in estimate.models] == [145161, 153099]
    assert estimate.peak_mib == pytest.approx(MEASURED_8K_DIRECT, rel=0.15)
    # the reason the order is chosen by size: the old defaults need ten times the memory and more
    assert old_peak > 10 * estimate.peak_mib and old_peak * 2 ** 20 > 16e9


# ---------------------------------------------------------------- the limit
@pytest.mark.parametrize("text, mib", [("6G", 6144.0), ("6000M", 6000.0), ("512MiB", 512.0), ("2GB", 2e9 / 2 ** 20),
                                       ("1.5g", 1536.0), ("100", 100.0)])
def test_sizes(text, mib):
    assert parse_size(text) == pytest.approx(mib)
    assert SimulationSettings(max_memory=text).max_memory == pytest.approx(mib)


@pytest.mark.parametrize("text", ["", "6X", "-1G", "0", "G", "6 G B", "six"])
def test_a_bad_size_is_one_line_naming_its_field(text):
    with pytest.raises(GrowshellError, match=r"^--max-memory: expected a positive size") as error:
        parse_size(text)
    assert "\n" not in str(error.value)
    with pytest.raises(GrowshellError, match=r"^simulation\.max_memory: expected a positive size"):
        SimulationSettings(max_memory=text)


def test_the_limit_is_the_smaller_of_max_memory_and_the_available_memory():
    available, source = cost.available_memory()
    assert available > 0 and source in ("MemAvailable", "total memory")
    assert cost.memory_limit(SimulationSettings(max_memory=1.0)) == (1.0, "max_memory")
    assert cost.memory_limit(SimulationSettings(max_memory=available * 10))[1] == source
    assert cost.memory_limit(SimulationSettings())[1] == source


def _refusal(peak: str) -> str:
    # the 7 x 7 plate (49 vertices, 120 edges, 72 faces), order 2 mixed final: 3 (98 + 289 + 120) + 72 dofs
    return (f"simulation: the estimated peak memory {peak} (final solve: order 2 mixed, 1 593 dofs) exceeds the 1 MB "
            f"available (--max-memory): use fewer layers or elements (a coarser mesh), or raise --max-memory")


def test_a_rank_holds_the_process_and_its_share_and_a_node_its_ranks_together(tmp_path):
    design = gs.design(gs.load_case(_mesh_case(tmp_path, n=33, simulation="layers = 1")))
    shell = shell_of(design)
    settings = settings_from_case(design.case.simulation)
    made = cost.estimate(shell, plan(shell, settings), settings, "iterative")
    shares = cost.per_rank(made, 5, 3, cells=2048)     # 4 solving ranks, 3 ranks on this node
    common = cost.BASE_MIB + 2048 * cost.C_SERIAL_CELL / 2 ** 20
    assert shares["master_MiB"] == pytest.approx(common, abs=0.1)
    assert shares["solving_rank_MiB"] == pytest.approx(common + (made.peak_mib - common) / 4, abs=0.1)
    assert shares["this_node_MiB"] == pytest.approx(3 * shares["solving_rank_MiB"], abs=0.2)
    assert cost.per_rank(made, 2, 2, cells=2048)["solving_rank_MiB"] == pytest.approx(made.peak_mib, abs=0.1)
    limit = SimulationSettings(max_memory=f"{2.5 * shares['solving_rank_MiB']:.0f}M")
    assert cost.check_memory(made, limit, ranks=5, node_ranks=2, cells=2048)[1] == "max_memory"    # two ranks fit
    with pytest.raises(GrowshellError, match=r"^simulation: the estimated peak memory of this node's 3 MPI ranks, "
                                             r".* per solving rank of 4; .*use fewer ranks per node and more nodes"):
        cost.check_memory(made, limit, ranks=5, node_ranks=3, cells=2048)


def test_the_refusal_names_order_2_only_where_a_higher_order_runs(tmp_path):
    """An order above 2 is the first thing to lower; at order 2 the mesh is."""
    design = gs.design(gs.load_case(_mesh_case(tmp_path)))
    with pytest.raises(GrowshellError, match=r": set \[simulation\] order = 2, use fewer layers or elements"):
        gs.simulate(design, max_memory="1M", order=3)


def test_the_api_refuses_a_simulation_above_max_memory(tmp_path):
    design = gs.design(gs.load_case(_mesh_case(tmp_path)))
    with pytest.raises(GrowshellError) as error:
        gs.simulate(design, max_memory="1M")
    message = str(error.value)
    peak = re.search(r"peak memory (\d+ MB) ", message).group(1)
    assert message == _refusal(peak)


def test_the_cli_refuses_and_writes_nothing(tmp_path, capsys):
    case = _mesh_case(tmp_path)
    out = tmp_path / "out"
    assert main(["simulate", str(case), "--out", str(out), "--max-memory", "1M", "--no-progress"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert "simulation saddle: estimated peak memory" in lines[-2]   # the estimate, logged before the work
    assert lines[-1].endswith(_refusal(re.search(r"peak memory (\d+ MB) ", lines[-1]).group(1)))
    assert not out.exists()
    assert main(["-q", "simulate", str(case), "--out", str(out), "--max-memory", "1M"]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not out.exists()
    assert main(["simulate", str(case), "--out", str(out), "--max-memory", "6X"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--max-memory: expected a positive size" in err and "'6X'" in err
    assert not out.exists()
    assert main(["simulate", str(case), "--out", str(out), "--threads", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--threads: expected a positive integer, found 0" in err
    assert not out.exists()


def test_a_case_file_may_set_max_memory(tmp_path):
    case = gs.load_case(_mesh_case(tmp_path, simulation='order = 2\nmax_memory = "1M"'))
    assert case.simulation.max_memory == 1.0
    with pytest.raises(GrowshellError, match=r"^simulation: the estimated peak memory .* available \(--max-memory\)"):
        gs.simulate(gs.design(case))


# ---------------------------------------------------------------- the record of a real run
def _check_record(record: dict, dofs: list, order: dict) -> None:
    assert [m["dofs"] for m in record["estimate"]["models"]] == dofs
    assert record["order"] == order
    assert record["limit_source"] in ("MemAvailable", "total memory") and record["limit_MiB"] > 0
    assert record["measured_peak_MiB"] > 0
    low, high = record["estimate"]["time_s"]["low"], record["estimate"]["time_s"]["high"]
    assert 0 < low < high
    assert record["estimate"]["peak_MiB"] > cost.BASE_MIB


@pytest.mark.needs_ngsolve
def test_the_cost_record_of_a_mesh_simulation(tmp_path):
    case = _mesh_case(tmp_path, simulation='order = 2\npath = "from-target"')
    out = tmp_path / "out"
    assert main(["simulate", str(case), "--out", str(out), "--no-progress", "--max-memory", "100G"]) == 0
    summary = json.loads((out / "simulation.json").read_text())
    assert_matches_schema(summary, "simulation")
    _check_record(summary["cost"], [summary["mesh"]["dofs"]], {"order": 2, "reason": "set by the user"})
    assert summary["cost"]["estimate"]["models"][0]["dofs"] == 1593


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_the_cost_record_of_a_formula_simulation(tmp_path):
    case = tmp_path / "cup.toml"
    case.write_text(WIDER_CYLINDER_CASE + "[simulation]\nelements = [4, 2, 1]\norder = 2\n")
    sim = gs.simulate(gs.design(gs.load_case(case), grid=(21, 21)))
    assert_matches_schema(sim.summary, "simulation")
    record = sim.summary["cost"]
    _check_record(record, [m["dofs"] for m in record["estimate"]["models"]], {"order": 2, "reason": "set by the user"})
    assert record["estimate"]["models"][-1]["dofs"] == sim.summary["mesh"]["dofs"]


def test_the_iterative_estimate_keeps_no_factor_fill(tmp_path):
    """The 8k-face plate at order 2: the iterative solver's estimate is the element-matrix term
    at C_MATRIX_ITERATIVE bytes per entry, without the factor's fill; the direct one unchanged."""
    design = gs.design(gs.load_case(_mesh_case(tmp_path, n=64, simulation="layers = 1")))
    shell = shell_of(design)
    settings = settings_from_case(design.case.simulation)
    the_plan = plan(shell, settings)
    direct = cost.estimate(shell, the_plan, settings)
    assert cost.estimate(shell, the_plan, settings, "direct") == direct
    iterative = cost.estimate(shell, the_plan, settings, "iterative")
    assert [m.dofs for m in iterative.models] == [m.dofs for m in direct.models]
    for d, i in zip(direct.models, iterative.models):
        fill = (d.dofs / cost.N_REF) ** cost.FILL_EXPONENT
        saved = (cost.C_MATRIX * fill - cost.C_MATRIX_ITERATIVE) * d.matrix_entries / 2 ** 20
        assert d.memory_mib - i.memory_mib == pytest.approx(saved)
    assert iterative.peak_mib < 0.85 * direct.peak_mib   # measured at 8k faces: 864 / 1024 MiB
    # auto: the direct solver where it fits, the iterative one where only that fits
    assert cost.choose_solver(shell, the_plan, settings_from_case(design.case.simulation, max_memory="100G"))["kind"] \
        == "direct"
    tight = settings_from_case(design.case.simulation, max_memory=0.5 * (direct.peak_mib + iterative.peak_mib))
    assert cost.choose_solver(shell, the_plan, tight)["kind"] == "iterative"
