"""FE of a shell on its mid-surface (``[shell] placement = "middle"``, -h <= Z <= h): the prisms
and the box span the interval, the grown surface Z = 0 is measured inside them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from growshell.cli.main import main
from growshell.mesh_examples import obj_text, parameter_mesh, sample

from schema_check import assert_matches_schema

SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")
TUBE = """name = "tube"
[domain]
theta1 = [0.0, "pi"]
theta2 = [0.0, 1.0]
[reference]
position = ["cos(theta1)", "sin(theta1)", "theta2"]
[target]
position = ["1.25*cos(theta1)", "1.25*sin(theta1)", "theta2"]
[shell]
thickness = 0.1
placement = "middle"
[simulation]
"""


def _saddle(tmp_path, simulation: str) -> object:
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (7, 7))
    (tmp_path / "plate.obj").write_text(obj_text(np.column_stack([theta, np.zeros(len(theta))]), faces))
    (tmp_path / "saddle.obj").write_text(obj_text(sample(SADDLE, theta), faces))
    case = tmp_path / "case.toml"
    case.write_text('name = "saddle"\n[reference]\nmesh = "plate.obj"\n[target]\nmesh = "saddle.obj"\n'
                    f'[shell]\nthickness = 0.1\nplacement = "middle"\n[simulation]\n{simulation}\n')
    return case


def _simulate(case, out) -> dict:
    assert main(["simulate", str(case), "--out", str(out), "--no-progress"]) == 0
    assert_matches_schema(out / "simulation.json", "simulation")
    return json.loads((out / "simulation.json").read_text())


@pytest.mark.needs_ngsolve
@pytest.mark.slow
@pytest.mark.parametrize("layers", [1, 2])
def test_mid_surface_prisms_reach_the_target_to_round_off(tmp_path, layers):
    """The exact growth at every integration point makes the target prisms ``x + Z n_t``, Z in
    [-h, h], stress-free: the grown mid-surface (inside one layer, or a vertex layer of two) is the
    target mesh to round-off."""
    summary = _simulate(_saddle(tmp_path, f'order = 2\nlayers = {layers}\npath = "from-target"'), tmp_path / "fem")
    assert summary["placement"] == "middle" and summary["z_interval"] == pytest.approx([-0.05, 0.05])
    assert summary["passed"] and summary["shape_error"]["max"] < 1e-12
    assert summary["energy"]["distortion"] < 1e-14


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_mid_surface_plate_grows_into_the_saddle_by_the_default_path(tmp_path):
    """The default path (a compressible shell five times thicker about its mid-surface, then
    thinned and made incompressible) ends at the target."""
    summary = _simulate(_saddle(tmp_path, "order = 2"), tmp_path / "fem")
    assert summary["thickness_continuation"]["thickness_factor_used"] > 1.0
    assert summary["passed"] and summary["shape_error"]["rms"] < 1e-6


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_mid_surface_tube_grows_to_the_wider_tube(tmp_path):
    """A half tube of radius 1 on its mid-surface (2h = 0.1) grown into radius 1.25: the box spans
    Z in [-h, h]; the grown mid-surface is the target up to the discretisation (order 3)."""
    case = tmp_path / "tube.toml"
    case.write_text(TUBE + 'order = 3\nelements = [6, 2, 1]\npath = "from-target"\n')
    summary = _simulate(case, tmp_path / "fem")
    assert summary["placement"] == "middle" and summary["z_interval"] == pytest.approx([-0.05, 0.05])
    assert summary["passed"] and summary["shape_error"]["rms"] < 1e-5
