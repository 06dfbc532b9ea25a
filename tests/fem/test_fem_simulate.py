"""Simulations on small meshes: invariance, exact answers, failure paths, outputs, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy

from growshell.errors import ConvergenceError, GrowshellError
from growshell.io import OutputExistsError
from growshell.fem import (GrowthProblem, SimulationSettings, THETA1, THETA2, Z, settings_from_case,
                           simulate_growth, write_outputs)

from schema_check import assert_matches_schema

pytestmark = pytest.mark.needs_ngsolve  # every test here runs simulate_growth

REF = (4 * sympy.cos(THETA1), 4 * sympy.sin(THETA1), THETA2)
DOMAIN = ((0.0, math.pi / 2), (0.0, 2.0))
FAST = dict(elements=(4, 2, 1), order=3, compile="plain", tolerance=1e-9, threads=1)


def _scaled(g):
    return tuple(g * c for c in REF)


def test_identity_growth_keeps_the_shell():
    p = GrowthProblem(REF, REF, DOMAIN, 0.02, growth_symbolic=sympy.eye(3), name="identity")
    r = simulate_growth(p, SimulationSettings(**FAST))
    assert r.rms_error < 1e-12 and r.max_error < 1e-12
    assert abs(r.summary["energy"]["elastic_energy_per_mu_volume"]) < 1e-14
    assert r.summary["final"]["converged"]
    assert r.summary["newton_iterations"]["total"] <= 2 * r.summary["steps"]["accepted"] + 2


@pytest.mark.parametrize("settings", [
    dict(),                                        # compressible path, nu = 0.4995 final solve
    pytest.param(dict(path="direct"), marks=pytest.mark.slow),  # nu = 0.4995 throughout (mixed, augmented Lagrangian)
    dict(incompressible=True),                     # exactly incompressible final state
    dict(path="from-target"),                      # no growth path: Newton from the target shell
], ids=["compressible-start", "direct", "incompressible", "from-target"])
def test_uniform_growth_is_a_scaled_reference(settings):
    g = 1.15
    p = GrowthProblem(REF, _scaled(g), DOMAIN, 0.02, growth_symbolic=g * sympy.eye(3), name="uniform")
    r = simulate_growth(p, SimulationSettings(**FAST, **settings))
    # exact up to the interpolation of the cylinder by Q3 elements over pi/8
    assert r.rms_error < 5e-5 and r.max_error < 1e-4
    assert r.summary["energy"]["elastic_energy_per_mu_volume"] < 1e-9
    assert r.summary["path_used"] == SimulationSettings(**settings).path
    end = r.summary["steps"]["end_shape_error"]
    if settings.get("path") == "from-target":
        assert end is None
    else:
        assert end["rms"] < 1e-3


def test_a_growth_path_far_from_the_target_warns_at_once(caplog):
    """The identity growth keeps the shell, which is far from a target 1.5 times larger: the run
    says so when the growth path ends, before the final solve."""
    p = GrowthProblem(REF, _scaled(1.5), DOMAIN, 0.02, growth_symbolic=sympy.eye(3), name="mismatch")
    with caplog.at_level("WARNING", logger="growshell.fem"):
        r = simulate_growth(p, SimulationSettings(**FAST))
    end = r.summary["steps"]["end_shape_error"]
    assert end["rms"] > 0.05 and abs(end["rms"] - r.rms_error) < 1e-3
    assert any("growth path ended far from the target" in m for m in caplog.messages)
    assert any("far from the target" in w and "from-target" in w for w in r.summary["warnings"])
    # the verdict: converged, but the shape error is far above its tolerance
    assert r.summary["converged"] and not r.passed and r.summary["passed"] is False


def test_from_target_starts_at_the_target_shell():
    """path = "from-target": the first recorded state is the target shell x + Z n_t at full
    growth (its base at the target, its top surface 2h along n_t), no load steps are taken."""
    p = _compatible_problem()
    r = simulate_growth(p, SimulationSettings(**FAST, path="from-target"))
    start = r.stages[0]
    assert start["phase"] == "target" and start["s"] == 1.0
    assert r.summary["steps"]["accepted"] == 0 and r.summary["newton_iterations"]["path"] == 0
    assert r.summary["path"]["growth_path"]["material"] == "compressible, nu = 0.4995"
    assert r.summary["path"]["start"] == "the target shell x + Z n_t at s = 1"
    m1, m2, m3 = start["shape"]
    pts = start["position"].reshape(m1, m2, m3, 3)
    t1 = start["theta1"].reshape(m1, m2, m3)[:, :, 0]
    t2 = start["theta2"].reshape(m1, m2, m3)[:, :, 0]
    g = 1.2
    base = np.stack([4 * g * np.cos(t1), 4 * g * np.sin(t1), t2 / g], axis=-1)
    assert np.max(np.linalg.norm(pts[:, :, 0] - base, axis=-1)) < 1e-4
    radius_top = np.hypot(pts[:, :, -1, 0], pts[:, :, -1, 1])
    assert np.max(np.abs(radius_top - (4 * g + 0.02))) < 1e-4
    its = r.summary["newton_iterations"]
    assert r.rms_error < 5e-5 and its["total"] == its["final"] <= 12


def _compatible_problem(g=1.2):
    G = sympy.diag((4 * g + Z) / (4 + Z), 1 / g, 1)  # exact: circumference (4 + Z) -> (4 g + Z)
    tgt = (4 * g * sympy.cos(THETA1), 4 * g * sympy.sin(THETA1), THETA2 / g)
    return GrowthProblem(REF, tgt, DOMAIN, 0.02, growth_symbolic=_rotate_to_cylinder(G), name="compatible")


def test_stress_free_state_does_not_depend_on_the_law_coarse():
    """Coarse version: nu = 0.4995 and exact incompressibility agree within the Q3 error."""
    p = _compatible_problem()
    a = simulate_growth(p, SimulationSettings(**FAST))
    b = simulate_growth(p, SimulationSettings(**FAST, incompressible=True))
    diag = a.summary["shape_error"]["bbox_diagonal"]
    assert a.rms_error < 5e-5 and b.rms_error < 5e-5
    assert np.max(np.linalg.norm(a.base_positions - b.base_positions, axis=1)) < 5e-5 * diag
    assert b.summary["mesh"]["pressure_order"] == 1 and b.summary["path"]["final_solve"]["formulation"] == "mixed"


@pytest.mark.slow
def test_stress_free_state_does_not_depend_on_the_law():
    """A compatible growth (cylinder of radius 4 -> 4 g, length / g, thickness kept): the
    nu = 0.4995 final solve, exact incompressibility and the direct nearly incompressible
    path give the same shape, up to the discretisation error."""
    p = _compatible_problem()
    shapes = []
    for settings in (dict(), dict(incompressible=True), dict(path="direct")):
        r = simulate_growth(p, SimulationSettings(**{**FAST, "order": 4}, **settings))
        assert r.summary["final"]["converged"]
        assert r.rms_error < 5e-6
        assert r.summary["energy"]["elastic_energy_per_mu_volume"] < 1e-10
        shapes.append(r.base_positions)
    diag = r.summary["shape_error"]["bbox_diagonal"]
    for other in shapes[1:]:
        assert np.max(np.linalg.norm(other - shapes[0], axis=1)) < 1e-6 * diag


def _rotate_to_cylinder(D):
    """Cartesian tensor sum D_ab ghat_a ghat_b in the cylinder frame (ghat1, ghat2, n)."""
    g1 = sympy.Matrix([-sympy.sin(THETA1), sympy.cos(THETA1), 0])
    g2 = sympy.Matrix([0, 0, 1])
    n = sympy.Matrix([sympy.cos(THETA1), sympy.sin(THETA1), 0])
    Q = sympy.Matrix.hstack(g1, g2, n)
    return Q * sympy.Matrix(D) * Q.T


def test_tabulated_growth_matches_symbolic():
    g = 1.1
    t1 = np.linspace(*DOMAIN[0], 9)
    t2 = np.linspace(*DOMAIN[1], 7)
    G0 = np.broadcast_to(g * np.eye(3), (9, 7, 3, 3)).copy()
    G1 = np.zeros_like(G0)
    p = GrowthProblem(REF, _scaled(g), DOMAIN, 0.02, growth_table=(t1, t2, G0, G1), name="table")
    r = simulate_growth(p, SimulationSettings(**FAST))
    assert r.summary["growth"]["kind"] == "table"
    assert r.rms_error < 5e-5


def test_outputs(tmp_path, saved_figures):
    import meshio

    g = 1.1
    p = GrowthProblem(REF, _scaled(g), DOMAIN, 0.02, growth_symbolic=g * sympy.eye(3), name="uniform")
    seen = []
    settings = settings_from_case({"order": 3}, **FAST)  # as the CLI builds them: the case's keys, then overrides
    r = simulate_growth(p, settings, progress=lambda s, info: seen.append((s, dict(info))))
    steps = [(s, i) for s, i in seen if "newton_iteration" not in i]
    assert steps and steps[-1][0] == 1.0 and steps[-1][1]["phase"] == "final" and steps[-1][1]["done"]
    assert all(0 < s <= 1 for s, _ in seen)
    # the progress events: the final Newton solve reports each iteration, its correction shrinking
    final_its = [i for _, i in seen if i.get("phase") == "final" and "newton_iteration" in i]
    assert [i["newton_iteration"] for i in final_its] == list(range(1, len(final_its) + 1))
    assert final_its[-1]["correction"] < 1e-9
    files = write_outputs(r, tmp_path)
    lines = (tmp_path / "deformed_base.csv").read_text().splitlines()
    assert lines[0] == "theta1,theta2,x,y,z"
    assert len(lines) - 1 == (4 + 1) * (2 + 1)  # all base-surface mesh nodes
    rows = np.array([line.split(",") for line in lines[1:]], float)
    # the cylinder of radius 4 g, within the max shape error (1e-4 of the bbox diagonal, Q3 over pi/8)
    assert np.allclose(np.hypot(rows[:, 2], rows[:, 3]), 4 * g, atol=1e-4 * r.shape_error.bbox_diagonal)
    summary = json.loads((tmp_path / "simulation.json").read_text())
    assert_matches_schema(tmp_path / "simulation.json", "simulation")
    assert not [k for k in summary if k.startswith("_")]
    assert summary["settings_given"] == sorted(FAST) and summary["settings"]["order"] == 3
    # mixed Q3 on 4 x 2 x 1 hexahedra: (3 n + 1) nodes per direction, three components, and a
    # discontinuous Q1 pressure (8 per hexahedron)
    assert summary["mesh"]["dofs"] == 3 * 13 * 7 * 4 + 8 * 8 and summary["steps"]["cutbacks"] == 0
    assert summary["passed"] is True and summary["converged"] is True and summary["tolerance"] == 5e-4
    final = summary["final"]
    assert final["correction_tolerance"] == 1e-9 and final["newton_correction"] < 1e-9
    assert final["gradient_norm"] >= 0 and set(final["definitions"]) == {"newton_iterations", "chord_steps",
                                                                          "newton_correction", "gradient_norm"}
    # each Newton iteration (a Hessian assembly) and each chord step of the held factor reported once
    assert final["newton_iterations"] == summary["newton_iterations"]["final"]
    assert len(final_its) == final["newton_iterations"] + final["chord_steps"]
    assert r.passed and r.shape_error.rms == summary["shape_error"]["rms"] < r.shape_error.tolerance
    pvd = (tmp_path / "growth.pvd").read_text()
    assert pvd.count("<DataSet") == len(r.stages)
    first = meshio.read(tmp_path / "growth_0000.vtu")
    m1, m2, m3 = r.stages[0]["shape"]
    assert first.points.shape == (m1 * m2 * m3, 3) and first.cells[0].data.shape == ((m1 - 1) * (m2 - 1) * (m3 - 1), 8)
    assert first.point_data["growth_tensor"].shape == (m1 * m2 * m3, 9)
    assert np.allclose(first.point_data["displacement"], 0.0)  # s = 0: the reference shell
    # final_shape.png: the grown surface on the colour scale of its distance to the target
    (bar,) = [ax for ax in saved_figures["final_shape.png"].axes if ax.name != "3d"]
    assert bar.get_ylabel() == "distance to target / bbox diagonal"
    assert bar.get_ylim() == pytest.approx((0.0, r.distance.max() / r.shape_error.bbox_diagonal))
    # growth_stages.png: up to four recorded stages from s = 0 to the final state, one stress scale
    stages = saved_figures["growth_stages.png"]
    titles = [ax.get_title() for ax in stages.axes if ax.name == "3d"]
    assert len(titles) == min(4, len(r.stages)) and titles[0] == "s = 0.000" and titles[-1] == "s = 1.000 (final)"
    assert {t.split()[2] for t in titles} <= {f"{st['s']:.3f}" for st in r.stages}
    assert [ax.get_ylabel() for ax in stages.axes if ax.name != "3d"] == ["von Mises stress / E"]
    assert set(files) >= {"csv", "json", "pvd", "final_png", "stages_png"}


def test_resolve_on_a_finer_mesh():
    """The grown state of a 4 x 2 run re-solved on 8 x 2: the same scaled cylinder, no load steps."""
    from growshell.fem import resolve_on_mesh

    g = 1.1
    p = GrowthProblem(REF, _scaled(g), DOMAIN, 0.02, growth_symbolic=g * sympy.eye(3), name="uniform")
    base = simulate_growth(p, SimulationSettings(**FAST, record_states=False))
    r = resolve_on_mesh(p, base, SimulationSettings(**{**FAST, "elements": (8, 2, 1)}, record_states=False))
    assert r.summary["path_used"] == "resolve" and r.summary["path"]["phases"] == ["restart", "final"]
    assert r.summary["mesh"]["elements"] == [8, 2, 1] and r.summary["steps"]["accepted"] == 0
    assert r.rms_error < 5e-5 and r.rms_error < base.rms_error  # Q3 over pi/16: a smaller interpolation error
    assert r.summary["path"]["growth_path"]["elements"] == [4, 2, 1]


def test_out_dir_is_written_atomically(tmp_path):
    g = 1.1
    p = GrowthProblem(REF, _scaled(g), DOMAIN, 0.02, growth_symbolic=g * sympy.eye(3), name="uniform")
    out = tmp_path / "run"
    sim = simulate_growth(p, SimulationSettings(**FAST, record_states=False), out_dir=out)
    assert (out / "simulation.json").is_file() and (out / "deformed_base.csv").is_file()
    assert_matches_schema(out / "simulation.json", "simulation")
    assert not [q for q in tmp_path.iterdir() if q.name.startswith(".")]
    assert sim.save(out) == out  # an earlier simulate output is replaced
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("mine")
    with pytest.raises(OutputExistsError):
        sim.save(foreign)
    assert (foreign / "thesis.tex").read_text() == "mine"
    with pytest.raises(OutputExistsError, match="holds thesis.tex, which growshell did not write"):
        sim.save(foreign, force=True)  # not even with force
    assert (foreign / "thesis.tex").read_text() == "mine"


def test_failure_max_steps(tmp_path):
    lam1 = 2 - sympy.cos(THETA2)  # incompatible: the shell must bend a lot
    G = _rotate_to_cylinder(sympy.diag(lam1, 1.5 + Z, 1))
    p = GrowthProblem(REF, REF, DOMAIN, 0.02, growth_symbolic=G, name="hard")
    out = tmp_path / "never"
    with pytest.raises(ConvergenceError) as info:
        simulate_growth(p, SimulationSettings(**FAST, max_steps=1), out_dir=out)
    msg = str(info.value)
    assert "\n" not in msg and "s = " in msg
    assert not out.exists() and not list(tmp_path.iterdir())


def test_failure_absurd_growth():
    G = sympy.diag(-1, 1, 1)
    p = GrowthProblem(REF, REF, DOMAIN, 0.02, growth_symbolic=G, name="absurd")
    with pytest.raises(GrowshellError, match="det"):
        simulate_growth(p, SimulationSettings(**FAST))


def test_distortion_measures_the_distance_from_a_stress_free_state():
    """No growth, target = the reference scaled by g: the shell stays put (distortion 0); the
    target shell g s + Z n has the principal stretches (g R + Z) / (R + Z), g and 1, so its
    mean distortion (over the reference volume, weight R + Z) is an integral over Z alone."""
    from scipy.integrate import quad

    g, R, h2 = 1.1, 4.0, 0.02
    p = GrowthProblem(REF, _scaled(g), DOMAIN, h2, growth_symbolic=sympy.eye(3), name="unreachable")
    r = simulate_growth(p, SimulationSettings(**FAST, record_states=False))
    e = r.summary["energy"]
    assert e["distortion"] < 1e-12

    def w(z):
        l1 = (g * R + z) / (R + z)
        return 0.5 * (l1 * l1 + g * g - 2 - 2 * math.log(l1 * g))

    expected = quad(lambda z: w(z) * (R + z), 0, h2)[0] / quad(lambda z: R + z, 0, h2)[0]
    assert e["target_distortion"] == pytest.approx(expected, rel=1e-4)  # Q3 interpolation of the target
    assert r.summary["warnings"] == []  # the final state is less distorted than the target


def test_uniform_growth_distortion():
    """G = g I grows the thickness too: the final state is stress-free (distortion 0) while
    the target shell g s + Z n keeps the thickness, stretches (1, 1, 1/g) against g I."""
    g = 1.15
    p = GrowthProblem(REF, _scaled(g), DOMAIN, 0.02, growth_symbolic=g * sympy.eye(3), name="uniform")
    r = simulate_growth(p, SimulationSettings(**FAST, record_states=False))
    e = r.summary["energy"]
    assert e["distortion"] < 1e-8
    assert e["target_distortion"] == pytest.approx((g ** -2 - 1 + 2 * math.log(g)) / 2, rel=1e-4)
    assert r.summary["warnings"] == []


@pytest.mark.parametrize("load", ["linear", "stretch"])
def test_rotated_growth_reaches_the_same_shape(load):
    """G = g R with a constant rotation R: an isotropic energy sees only G^T G = g^2 I, so
    either load reaches the reference scaled by g (the linear one via I + s (g R - I))."""
    g, a = 1.15, 0.5
    R = sympy.Matrix([[sympy.cos(a), -sympy.sin(a), 0], [sympy.sin(a), sympy.cos(a), 0], [0, 0, 1]])
    p = GrowthProblem(REF, _scaled(g), DOMAIN, 0.02, growth_symbolic=g * R, name="rotated")
    r = simulate_growth(p, SimulationSettings(**FAST, load=load, record_states=False))
    assert r.rms_error < 5e-5 and r.max_error < 1.5e-4
    assert r.summary["growth"]["load"] == load


def test_stage_fields_are_undefined_where_the_growth_degenerates():
    """A pole of the target (lambda = 0, 0/0 in the growth formula) on a sampled line gives NaN
    growth and stress there, finite values elsewhere, and no failure of the post-processing."""
    from growshell.fem.measurement.sampling import sample_stage

    p = GrowthProblem(REF, REF, DOMAIN, 0.02, growth_symbolic=sympy.eye(3), name="identity")
    model, x = simulate_growth(p, SimulationSettings(**FAST)).state
    exact = model.region.growth

    def degenerate(t1, t2, z):
        G = exact(t1, t2, z)
        G[np.isclose(np.asarray(t2), 1.0)] = np.nan
        return G

    model.region.growth = degenerate
    stage = sample_stage(model, x, 1.0, "final", None)
    on_line = np.isclose(stage["theta2"], 1.0)
    assert on_line.any() and not on_line.all()
    assert np.all(np.isnan(stage["von_mises"][on_line])) and np.all(np.isnan(stage["growth"][on_line]))
    assert np.all(np.isfinite(stage["von_mises"][~on_line])) and np.all(np.isfinite(stage["position"]))
    assert np.max(stage["von_mises"][~on_line]) < 1e-8
