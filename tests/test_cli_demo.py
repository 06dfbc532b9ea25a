"""``growshell demo``: the main job in one command (growshell.cli.demo).

The simulation is :mod:`simulation_stub`'s in the default tests (the layout, the verdict's exit
status, the refusals and Ctrl-C need no NGSolve), on the quarter cylinder grown by 10 %
(``WIDER_CYLINDER_CASE``, a design in about a second) offered as one more bundled example; one
slow test runs its real simulation, and test_readme the README's own command on the sweet melon.
"""

from __future__ import annotations

import json

import pytest
from simulation_stub import stub_simulation

import growshell.growth.checks as design_checks
from growshell import api
from growshell.cli.main import build_parser, main
from growshell.cli.verdict import EXIT_FAILED
from growshell.errors import GrowshellError
from growshell.io import MARKER
from growshell.references import WIDER_CYLINDER_CASE

FAST = ["--grid", "21", "21"]


@pytest.fixture
def wider(monkeypatch):
    """``wider-cylinder`` as a bundled example beside the real ones: a design in about a second."""
    real = api.example_files
    monkeypatch.setattr(api, "example_files",
                        lambda name: {f"{name}.toml": WIDER_CYLINDER_CASE} if name == "wider-cylinder" else real(name))
    return "wider-cylinder"


def _last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


def _entries(directory) -> list[str]:
    return sorted(p.relative_to(directory).as_posix() for p in directory.iterdir())


def test_the_default_example_is_the_sweet_melon():
    assert build_parser().parse_args(["demo", "--out", "runs/demo"]).example == "sweet-melon"


def test_demo_writes_the_case_file_the_design_and_the_simulation_into_one_directory(wider, tmp_path, capsys,
                                                                                    monkeypatch):
    given = stub_simulation(monkeypatch)
    out = tmp_path / "runs" / "demo"
    assert main(["demo", wider, "--out", str(out), *FAST]) == 0
    assert _entries(out) == [MARKER, "design", "fem", "wider-cylinder.toml"]
    assert (out / "wider-cylinder.toml").read_text() == WIDER_CYLINDER_CASE
    summary = json.loads((out / "design" / "summary.json").read_text())
    assert summary["case"] == "wider-cylinder" and summary["passed"] is True
    assert summary["source"] == str(out / "wider-cylinder.toml")  # where it is now, not the temporary directory
    assert json.loads((out / "fem" / "simulation.json").read_text())["passed"] is True
    # the design simulated is the one written, on the grid asked for
    (design,) = given
    assert design.G0.shape[:2] == (21, 21) and design.case.name == "wider-cylinder"
    marker = json.loads((out / MARKER).read_text())
    assert marker["command"] == "demo" and "wider-cylinder.toml" in marker["files"]
    assert "design/growth.csv" in marker["files"] and "fem/simulation.json" in marker["files"]
    err = capsys.readouterr().err
    # progress as simulate reports it (log lines: stderr is no terminal here), then the verdict
    assert "wider-cylinder: design PASSED" in err and "wider-cylinder: growth" in err
    assert _last_line(err).startswith("growshell: wider-cylinder: PASSED: ")
    assert f"wrote {out} (case file, design/, fem/) in " in _last_line(err)
    assert sorted(p.name for p in out.parent.iterdir()) == ["demo"]  # no temporary sibling left


def test_a_failed_simulation_exits_3_with_its_outputs_written(wider, tmp_path, capsys, monkeypatch):
    stub_simulation(monkeypatch, passed=False)
    out = tmp_path / "demo"
    assert main(["-q", "demo", wider, "--out", str(out), *FAST]) == EXIT_FAILED
    assert json.loads((out / "fem" / "simulation.json").read_text())["passed"] is False
    err = capsys.readouterr().err
    assert _last_line(err).startswith("growshell: wider-cylinder: FAILED: ")
    assert "growth" not in err  # -q: no progress


def test_a_design_that_fails_its_checks_is_written_and_not_simulated(wider, tmp_path, capsys, monkeypatch):
    given = stub_simulation(monkeypatch)
    real = design_checks.metric_check

    def broken(*args, **kwargs):
        return {**real(*args, **kwargs), "order1": 3.0e-3}

    monkeypatch.setattr(design_checks, "metric_check", broken)
    out = tmp_path / "demo"
    assert main(["-q", "demo", wider, "--out", str(out), *FAST]) == EXIT_FAILED
    assert given == [] and _entries(out) == [MARKER, "design", "wider-cylinder.toml"]
    assert json.loads((out / "design" / "summary.json").read_text())["passed"] is False
    last = _last_line(capsys.readouterr().err)
    assert "FAILED: self-check 'metric' failed" in last and "not simulated" in last


def test_a_mesh_example_is_written_with_its_meshes(tmp_path, monkeypatch):
    stub_simulation(monkeypatch)
    out = tmp_path / "demo"
    assert main(["-q", "demo", "plate-saddle", "--out", str(out)]) == 0
    files = api.example_files("plate-saddle")
    assert _entries(out) == sorted([MARKER, "design", "fem", *files])
    for name, text in files.items():
        assert (out / name).read_text() == text
    summary = json.loads((out / "design" / "summary.json").read_text())
    assert summary["source"] == str(out / "plate-saddle.toml") and summary["passed"] is True


def test_a_rerun_replaces_its_own_output_and_nothing_else(wider, tmp_path, capsys, monkeypatch):
    stub_simulation(monkeypatch)
    out = tmp_path / "demo"
    assert main(["-q", "demo", wider, "--out", str(out), *FAST]) == 0
    assert main(["-q", "demo", wider, "--out", str(out), *FAST]) == 0
    # another command's output: only with --force
    case = tmp_path / "wider.toml"
    case.write_text(WIDER_CYLINDER_CASE)
    design_out = tmp_path / "design"
    assert main(["-q", "design", str(case), "--out", str(design_out), "--grid", "9", "9", "--no-figures"]) == 0
    capsys.readouterr()
    assert main(["-q", "demo", wider, "--out", str(design_out), *FAST]) == 2
    assert "use --force" in capsys.readouterr().err
    assert main(["-q", "demo", wider, "--out", str(design_out), "--force", *FAST]) == 0
    assert json.loads((design_out / MARKER).read_text())["command"] == "demo"


@pytest.mark.parametrize("where", ["user file", "current directory"])
def test_a_directory_growshell_did_not_write_is_refused_before_any_work(where, tmp_path, capsys, monkeypatch):
    given = stub_simulation(monkeypatch)
    monkeypatch.setattr(api, "design", lambda *a, **k: pytest.fail("designed before the refusal"))
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    argv = ["demo", "--out", str(out) if where == "user file" else "."]
    assert main([*argv, "--force"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("growshell: error: --out ")
    assert given == [] and _entries(tmp_path) == ["mine"] and _entries(out) == ["notes.txt"]


def test_an_unknown_example_is_one_line_and_nothing_written(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "melon", "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("growshell: error: demo: unknown example 'melon' (available: ") and "sweet-melon" in line
    assert not out.exists()


def test_without_ngsolve_nothing_is_designed_or_written(tmp_path, capsys, monkeypatch):
    def missing():
        raise GrowshellError("simulate needs NGSolve (pip install 'growshell[fem]'): No module named 'ngsolve'")

    monkeypatch.setattr(api, "require_fem", missing)
    monkeypatch.setattr(api, "design", lambda *a, **k: pytest.fail("designed without NGSolve"))
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 2
    assert "needs NGSolve" in capsys.readouterr().err
    assert not out.exists()


def test_ctrl_c_during_the_simulation_leaves_nothing(wider, tmp_path, capsys, monkeypatch):
    stub_simulation(monkeypatch)

    def interrupted(design, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(api, "simulate", interrupted)
    out = tmp_path / "demo"
    assert main(["demo", wider, "--out", str(out), *FAST]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert _entries(tmp_path) == []


@pytest.mark.slow
@pytest.mark.needs_ngsolve
def test_the_real_simulation_decides_the_exit_status(wider, tmp_path, capsys, monkeypatch):
    """The quarter cylinder grown by 10 % (G = 1.1 I) on 4 x 2 x 1 Q3, judged against a tolerance
    below its discretisation error: the simulation's own verdict, FAILED, is the exit status."""
    case = WIDER_CYLINDER_CASE + "[simulation]\nelements = [4, 2, 1]\norder = 3\nshape_tolerance = 1e-12\n"
    monkeypatch.setattr(api, "example_files", lambda name: {f"{name}.toml": case})
    out = tmp_path / "demo"
    assert main(["-q", "demo", wider, "--out", str(out), *FAST]) == EXIT_FAILED
    simulation = json.loads((out / "fem" / "simulation.json").read_text())
    assert simulation["final"]["converged"] and simulation["passed"] is False
    assert 0 < simulation["shape_error"]["rms"] < 1e-4  # the grown shell is right; the tolerance is not met
    assert _last_line(capsys.readouterr().err).startswith("growshell: wider-cylinder: FAILED: ")
