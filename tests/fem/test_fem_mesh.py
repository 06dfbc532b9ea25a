"""FE verification of mesh designs on prisms (coarse meshes: seconds each)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from growshell.cli.main import main
from growshell.mesh_examples import obj_text, parameter_mesh, sample

from schema_check import assert_matches_schema

SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")


def _case(tmp_path, n=7, simulation="order = 2"):
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
    (tmp_path / "plate.obj").write_text(obj_text(np.column_stack([theta, np.zeros(len(theta))]), faces))
    (tmp_path / "saddle.obj").write_text(obj_text(sample(SADDLE, theta), faces))
    (tmp_path / "case.toml").write_text('name = "saddle"\n[reference]\nmesh = "plate.obj"\n[target]\n'
                                        f'mesh = "saddle.obj"\n[shell]\nthickness = 0.02\n[simulation]\n{simulation}\n')
    return tmp_path / "case.toml", len(theta)


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_plate_grows_into_the_saddle(tmp_path):
    case, nv = _case(tmp_path)
    assert main(["simulate", str(case), "--out", str(tmp_path / "fem"), "--no-progress"]) == 0
    out = tmp_path / "fem"
    with open(out / "deformed_base.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["vertex", "x", "y", "z"] and len(rows) == nv + 1
    grown = np.array(rows[1:], float)
    assert np.array_equal(grown[:, 0], np.arange(nv))
    target = sample(SADDLE, parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (7, 7))[0])
    summary = json.loads((out / "simulation.json").read_text())
    assert_matches_schema(out / "simulation.json", "simulation")
    assert summary["passed"] and summary["kind"] == "mesh"
    # the grown base vertices are the target's (best rigid motion applied): the growth evaluated at
    # each integration point makes the target prisms reachable, up to the O(Z^2) the design leaves
    assert np.max(np.linalg.norm(grown[:, 1:] - target, axis=1)) < 2e-5 * summary["shape_error"]["bbox_diagonal"]
    assert summary["shape_error"]["rms"] < 1e-5
    assert summary["thickness_continuation"]["thickness_factor_used"] == 5.0
    assert summary["settings"]["path_thickness_factor"] == 5.0 and summary["newton_iterations"]["thickness"] > 0
    assert (out / "growth.pvd").is_file() and (out / "grown_base.vtu").is_file() and (out / "shape_error.png").is_file()


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_two_layers_from_the_target_and_a_saved_design(tmp_path):
    case, _ = _case(tmp_path, simulation='order = 2\nlayers = 2\npath = "from-target"')
    assert main(["design", str(case), "--out", str(tmp_path / "design"), "--no-figures"]) == 0
    assert main(["simulate", str(case), "--design", str(tmp_path / "design"), "--out", str(tmp_path / "fem"),
                 "--no-progress"]) == 0
    summary = json.loads((tmp_path / "fem" / "simulation.json").read_text())
    assert_matches_schema(tmp_path / "fem" / "simulation.json", "simulation")
    assert_matches_schema(tmp_path / "design" / "summary.json", "summary")
    assert summary["mesh"]["layers"] == 2 and summary["mesh"]["prisms"] == 2 * 72
    assert summary["path_used"] == "from-target" and summary["steps"]["accepted"] == 0
    assert summary["shape_error"]["rms"] < 1e-5 and summary["passed"]


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_exact_thickness_reaches_the_discrete_target_to_round_off(tmp_path):
    """With G = sqrt(C(Z)) at every integration point the target prisms are a stress-free
    state of the growth: the grown base vertices are the target's to round-off."""
    case, _ = _case(tmp_path, simulation='order = 2\npath = "from-target"')
    case.write_text(case.read_text() + '\n[design]\nthickness_order = "exact"\n')
    assert main(["simulate", str(case), "--out", str(tmp_path / "fem"), "--no-progress"]) == 0
    summary = json.loads((tmp_path / "fem" / "simulation.json").read_text())
    assert_matches_schema(tmp_path / "fem" / "simulation.json", "simulation")
    assert summary["growth"]["thickness_order"] == "exact"
    assert summary["shape_error"]["max"] < 1e-12 and summary["energy"]["distortion"] < 1e-14


def _held_plate(tmp_path, loads: str, n: int = 9, order: int = 3, path: str = "direct"):
    """A flat square plate (side 2, 2h = 0.02) grown into itself, clamped along its boundary."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
    plate = obj_text(np.column_stack([theta, np.zeros(len(theta))]), faces)
    (tmp_path / "plate.obj").write_text(plate)
    (tmp_path / "case.toml").write_text(
        'name = "plate"\n[reference]\nmesh = "plate.obj"\n[target]\nmesh = "plate.obj"\n[shell]\nthickness = 0.02\n'
        f'[simulation]\norder = {order}\npath = "{path}"\npoisson_ratio = 0.3\n'
        f'[simulation.supports]\nclamped = ["boundary"]\n[simulation.loads]\n{loads}\n')
    return tmp_path / "case.toml"


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_clamped_plate_under_its_weight_and_under_pressure(tmp_path):
    """A clamped square plate, side a = 2: its own weight q = rho g t (grown free, mounted, then
    loaded) and the same pressure on the top face (held and loaded from the start) bend it alike;
    the centre deflection is Timoshenko's 0.00126 q a^4 / D (thin plate, D = E t^3 / 12 (1 - nu^2)),
    to the prisms' resolution."""
    import growshell as gs

    E, nu, t, rho, g = 906512.0, 0.3, 0.02, 0.2, 9.81   # w / t = 0.06: linear
    weight = gs.simulate(gs.load_case(_held_plate(tmp_path / "w", f"gravity = [0.0, 0.0, {-g}]\ndensity = {rho}",
                                                  path="compressible-start")))
    q = rho * g * t
    pressure = gs.simulate(gs.load_case(_held_plate(tmp_path / "p", f'pressure = {q}\npressure_face = "top"')))
    centre = np.argmin(np.linalg.norm(weight.target_positions[:, :2], axis=1))
    w_weight = weight.base_positions[centre, 2] - weight.target_positions[centre, 2]
    w_pressure = pressure.base_positions[centre, 2] - pressure.target_positions[centre, 2]
    D = E * t ** 3 / (12 * (1 - nu ** 2))
    plate = 0.00126 * q * 2.0 ** 4 / D
    assert w_weight == pytest.approx(-plate, rel=0.05)
    assert w_pressure == pytest.approx(w_weight, rel=0.01)
    assert weight.summary["supports"]["described"] == ["every boundary loop (1)"]
    # the weight: grown free, mounted at s = 1, then loaded; the pressure: held and loaded all along
    assert weight.summary["loads"]["ramp"].startswith("after") and "mounted" in weight.summary["supports"]
    assert pressure.summary["loads"]["ramp"].startswith("with the growth")
