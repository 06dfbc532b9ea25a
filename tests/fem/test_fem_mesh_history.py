"""Growth histories of mesh cases in the FE simulation: the same phase ``"designed"`` as formula
cases, each step grown by the design of ``x_s`` and started from its designed prisms."""

from __future__ import annotations

import json

import numpy as np
import pytest

import growshell as gs
from growshell.cli.main import main
from growshell.errors import GrowshellError
from growshell.mesh_examples import obj_text, parameter_mesh, sample

from schema_check import assert_matches_schema

SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")
FAST = dict(compile="plain", threads=1)
THETA, FACES = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (7, 7))
PLATE = np.column_stack([THETA, np.zeros(len(THETA))])
TARGET = sample(SADDLE, THETA)
#: Two stages: the plate first bent along x only (a cylinder), then the saddle's y-curvature half grown.
STAGES = {"bent.obj": (0.4, sample(("theta1", "theta2", "0.4*theta1**2/4"), THETA)),
          "half.obj": (0.7, sample(("theta1", "theta2", "(0.8*theta1**2 - 0.4*theta2**2)/4"), THETA))}


def _case(tmp_path, simulation='order = 2\npath = "blend"', growth_path="", design=""):
    (tmp_path / "plate.obj").write_text(obj_text(PLATE, FACES))
    (tmp_path / "saddle.obj").write_text(obj_text(TARGET, FACES))
    (tmp_path / "case.toml").write_text('name = "saddle"\n[reference]\nmesh = "plate.obj"\n[target]\n'
                                        f'mesh = "saddle.obj"\n[shell]\nthickness = 0.02\n{design}'
                                        f'[simulation]\n{simulation}\n{growth_path}')
    return tmp_path / "case.toml"


def _staged(tmp_path, **kw):
    for name, (_, vertices) in STAGES.items():
        (tmp_path / name).write_text(obj_text(vertices, FACES))
    names = ", ".join(f'"{n}"' for n in STAGES)
    values = ", ".join(str(s) for s, _ in STAGES.values())
    return _case(tmp_path, growth_path=f"[growth_path]\nmeshes = [{names}]\ns = [{values}]\n", **kw)


def _check_steps(summary, tolerance):
    history = summary["growth_history"]
    steps = history["steps"]
    assert summary["path"]["phases"] == ["designed", "final"] and summary["kind"] == "mesh"
    assert len(steps) == summary["steps"]["accepted"] >= 3 and steps[-1]["s"] == 1.0
    assert [st["newton"] for st in steps] == summary["steps"]["newton_per_step"]
    for step in steps:
        assert step["shape_error_rms"] < tolerance and step["distortion"] < 1e-12
        assert step["newton"] <= 2
    assert history["newton_per_step_mean"] <= 2 and history["max_shape_error_rms"] < tolerance
    assert_matches_schema(json.loads(json.dumps(summary)), "simulation")


@pytest.mark.needs_ngsolve
def test_the_blend_grows_the_plate_into_the_saddle_through_stress_free_steps(tmp_path):
    """x_s = (1 - s) X + s x: each step's growth sqrt(C(Z)) of its own member prisms makes the
    designed prisms stress-free, so every step sits on x_s to round-off, reached from its
    designed shell in one Newton iteration."""
    sim = gs.simulate(gs.load_case(_case(tmp_path)), **FAST)
    summary = sim.summary
    assert summary["passed"] and summary["path_used"] == "blend" and sim.shape_error.rms < 1e-12
    history = summary["growth_history"]
    assert history["kind"] == "blend" and [st["mesh"] for st in history["stages"]] == ["reference", "target"]
    assert history["growth_per_step"].startswith("sqrt(C(Z))") and history["checks"]["s_samples"] == 202
    _check_steps(summary, 1e-12)
    assert summary["growth"]["ramp"] == "the design of each x_s of the growth history"


@pytest.mark.needs_ngsolve
def test_a_two_stage_history_passes_through_its_stages(tmp_path):
    """Bent along x at s = 0.4, half a saddle at s = 0.7, the saddle at 1: the steps follow the
    piecewise-linear members (the step that crosses a stage too) and end on the target."""
    case = gs.load_case(_staged(tmp_path, simulation="order = 2"))
    assert case.simulation.path == "designed"
    sim = gs.simulate(case, **FAST)
    summary = sim.summary
    assert summary["passed"] and summary["path_used"] == "designed" and sim.shape_error.rms < 1e-12
    history = summary["growth_history"]
    assert [st["s"] for st in history["stages"]] == [0.0, 0.4, 0.7, 1.0]
    assert history["stages"][1]["mesh"].endswith("bent.obj")
    _check_steps(summary, 1e-12)
    assert any(0.0 < st["s"] < 0.4 for st in history["steps"]) and any(st["s"] > 0.7 for st in history["steps"])


@pytest.mark.needs_ngsolve
def test_a_held_mesh_shell_is_refused_a_history(tmp_path):
    case_file = _case(tmp_path, simulation='order = 2\npath = "blend"\n[simulation.supports]\nclamped = ["boundary"]')
    with pytest.raises(GrowshellError, match=r"simulation\.supports: a held shell grows along the ramp"):
        gs.simulate(gs.load_case(case_file), **FAST)


@pytest.mark.needs_ngsolve
def test_a_bad_stage_is_refused_before_the_growth(tmp_path):
    """The first stage turned by 180 degrees about the x axis: the path collapses onto a line at s = 0.2."""
    case_file = _staged(tmp_path, simulation="order = 2")
    (tmp_path / "bent.obj").write_text(obj_text(PLATE * [1.0, -1.0, -1.0], FACES))
    with pytest.raises(GrowshellError, match=r"^.*case\.toml: growth_path\.meshes: the member x_s at s = 0\.2 is "
                                             r"singular at face 0 \(its normal turns over: zero area\)"):
        gs.simulate(gs.load_case(case_file), **FAST)


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_the_first_order_design_along_the_stages_from_the_command_line(tmp_path):
    """``[design] thickness_order = "first"``: each step grows by ``U0 + Z U1`` of its member and sits
    on it up to the design's O(Z^2) remainder; ``growshell simulate`` writes simulation.json
    with the history beside the untouched stage files."""
    case_file = _staged(tmp_path, simulation="order = 2", design='[design]\nthickness_order = "first"\n')
    before = {name: (tmp_path / name).read_text() for name in STAGES}
    assert main(["simulate", str(case_file), "--out", str(tmp_path / "fem"), "--no-progress"]) == 0
    summary = json.loads((tmp_path / "fem" / "simulation.json").read_text())
    assert_matches_schema(tmp_path / "fem" / "simulation.json", "simulation")
    assert summary["passed"] and summary["growth_history"]["growth_per_step"].startswith("U0 + Z U1")
    assert summary["shape_error"]["rms"] < 1e-5
    steps = summary["growth_history"]["steps"]
    assert max(st["shape_error_rms"] for st in steps) < 1e-5 and max(st["newton"] for st in steps) <= 4
    assert {name: (tmp_path / name).read_text() for name in STAGES} == before
