"""``growshell simulate`` from the command line: outputs, reuse of a design, errors, progress."""

from __future__ import annotations

import json

import numpy as np
import pytest

from growshell.cli.main import main
from growshell.references import WIDER_CYLINDER_CASE

from schema_check import assert_matches_schema

# a quarter cylinder grown uniformly by 10 %: Eq:GT1 gives G = 1.1 I exactly, and the
# grown shell is the reference scaled by 1.1 (up to the Q3 interpolation of the cylinder)
CASE = WIDER_CYLINDER_CASE + """\
[simulation]
elements = [4, 2, 1]
order = 3
"""


@pytest.fixture(scope="module")
def case_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("case") / "wider-cylinder.toml"
    path.write_text(CASE)
    return path


@pytest.mark.needs_ngsolve
@pytest.mark.slow
def test_simulate_reuses_a_design_and_writes_every_output(case_file, tmp_path, capsys):
    design_dir = tmp_path / "design"
    assert main(["-q", "design", str(case_file), "--out", str(design_dir), "--grid", "21", "11",
                 "--no-figures"]) == 0
    out = tmp_path / "fem"
    assert main(["simulate", str(case_file), "--design", str(design_dir), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    # per-step solver logs are DEBUG: the default output is the bar and one line per phase
    assert "final solve" in err and "growth: s = 0." not in err
    summary = json.loads((out / "simulation.json").read_text())
    assert_matches_schema(out / "simulation.json", "simulation")
    assert_matches_schema(design_dir / "summary.json", "summary")
    # a design read back from its files: the exact default's growth, the root of C(Z) from the case's surfaces
    assert summary["growth"]["kind"] == "exact" and summary["growth"]["thickness_order"] == "exact"
    assert summary["mesh"]["elements"] == [4, 2, 1] and summary["mesh"]["order"] == 3
    assert summary["final"]["converged"] and summary["shape_error"]["rms"] < 1e-4
    rows = np.loadtxt(out / "deformed_base.csv", delimiter=",", skiprows=1)
    assert rows.shape == (5 * 3, 5)
    for name in ("growth.pvd", "final_shape.png", "growth_stages.png"):
        assert (out / name).is_file()


@pytest.mark.needs_ngsolve  # simulate asks for NGSolve before it reads the design
def test_simulate_bad_design_dir_is_one_line_and_no_output(case_file, tmp_path, capsys):
    out = tmp_path / "fem"
    assert main(["simulate", str(case_file), "--design", str(tmp_path / "nothing"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "growth.npz" in err[0]
    assert not out.exists()


def test_simulate_bad_simulation_table(tmp_path, capsys):
    case = tmp_path / "bad.toml"
    case.write_text(CASE.replace("order = 3", "order = 0"))
    out = tmp_path / "fem"
    assert main(["simulate", str(case), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "simulation.order" in err[0]
    assert not out.exists()
