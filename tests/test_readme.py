"""The README's promises: its commands run as written, its flags exist, its snippet runs.

Only what needs NGSolve is skipped without the ``fem`` extra; the simulations are ``slow``.
"""

from __future__ import annotations

import ast
import contextlib
import importlib.util
import io
import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

import growshell
from growshell.cli.main import SUBCOMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
HAVE_NGSOLVE = importlib.util.find_spec("ngsolve") is not None


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)\n```", README, flags=re.S)


def _main_job_steps() -> list[list[str]]:
    steps = [s.strip() for s in _blocks("bash")[0].split("&&")]
    return [shlex.split(s)[1:] for s in steps if s.startswith(".venv/bin/growshell ")]


def test_ci_runs_the_readme_test_command_then_the_slow_tests():
    test_command = _blocks("bash")[1].strip()
    assert test_command.endswith("python -m pytest -q")
    ci = (ROOT / ".ci" / "run").read_text()
    assert test_command in ci
    assert ci.index(test_command) < ci.index('-m slow')


def test_default_selection_leaves_out_the_slow_tests():
    text = (ROOT / "pyproject.toml").read_text()
    (addopts,) = re.findall(r"^addopts = (.*)$", text, flags=re.M)
    assert '-m "not slow"' in addopts


def test_main_job_designs_as_written(tmp_path, monkeypatch):
    """The ``examples`` and ``design`` steps of the first command, in a fresh directory."""
    monkeypatch.chdir(tmp_path)
    steps = _main_job_steps()
    assert [s[0] for s in steps] == ["examples", "design", "simulate"]
    for argv in steps[:2]:
        assert main(["-q", *argv]) == 0, argv
    summary = json.loads((tmp_path / "runs" / "sweet-melon" / "summary.json").read_text())
    assert summary["passed"] is True and summary["case"] == "sweet-melon"
    # the rerun of the main job: an earlier output of the same command is replaced (README)
    assert main(["-q", *steps[1]]) == 0


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_NGSOLVE, reason="simulate needs NGSolve (growshell[fem])")
def test_main_job_simulates_as_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for argv in _main_job_steps():
        assert main(["-q", *argv]) == 0, argv
    # the grown sphere of radius 4: within 0.01 % of its bounding-box diagonal (issue target)
    simulation = json.loads((tmp_path / "runs" / "sweet-melon-fem" / "simulation.json").read_text())
    assert simulation["final"]["converged"]
    assert simulation["shape_error"]["rms"] < 1e-4 and simulation["growth"]["kind"] == "exact"  # read back


def _options(parser) -> set[str]:
    found = set()
    for action in parser._actions:
        found |= set(action.option_strings)
        for sub in getattr(action, "choices", None) or {}:
            if hasattr(action.choices[sub], "_actions"):
                found |= {f"{sub} {o}" for o in _options(action.choices[sub])}
    return found


def test_readme_commands_and_flags_exist_in_the_parser():
    usage = _blocks("text")[0]
    options = _options(build_parser())
    for line in usage.splitlines():
        words = line.split()
        command = words[1] if words[1] in SUBCOMMANDS else None
        for flag in re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line):
            wanted = f"{command} {flag}" if command else flag
            assert wanted in options, f"README flag {wanted!r} not in the parser"
    for flag in re.findall(r"`(--[a-z][\w-]*)", README):
        assert any(o.split()[-1] == flag for o in options), flag


def test_readme_error_example_is_what_the_command_prints(tmp_path, monkeypatch, capsys):
    (example,) = re.findall(r"`(growshell: error: cup\.toml: .*?)`", README, flags=re.S)
    melon = (ROOT / "src" / "growshell" / "examples" / "sweet-melon.toml").read_text()
    (tmp_path / "cup.toml").write_text(melon.replace("thickness = 0.02", "thickness = -0.02"))
    monkeypatch.chdir(tmp_path)
    assert main(["design", "cup.toml", "--out", "runs/cup"]) == 2
    assert capsys.readouterr().err.strip() == " ".join(example.split())
    assert [p.name for p in tmp_path.iterdir()] == ["cup.toml"]


def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"growshell {growshell.__version__}"


# ------------------------------------------------------------------------- the Python API snippet
def _snippet_statements() -> list[str]:
    (snippet,) = _blocks("python")
    tree = ast.parse(snippet)
    return [ast.get_source_segment(snippet, node) for node in tree.body]


def _missing_piece(statement: str) -> str | None:
    """What the statement needs that this installation lacks, or None."""
    if "simulate(" in statement and not HAVE_NGSOLVE:
        return "gs.simulate needs NGSolve (growshell[fem])"
    return None


def _run_snippet(statements: list[str]) -> tuple[dict, str | None]:
    """Run the statements in order up to the first one this installation cannot run.

    Returns the namespace (``_stdout``: what it printed) and why it stopped (None: it ran all).
    """
    namespace: dict = {}
    stopped = None
    with contextlib.redirect_stdout(io.StringIO()) as out:
        for statement in statements:
            missing = _missing_piece(statement)
            if missing:
                stopped = f"README snippet stops at {statement.split('#')[0].strip()!r}: {missing}"
                break
            exec(compile(statement, "README.md", "exec"), namespace)  # noqa: S102 - the README's own code
    namespace["_stdout"] = out.getvalue()
    return namespace, stopped


def test_readme_snippet_designs(tmp_path, monkeypatch):
    """The snippet up to ``gs.simulate``: the design of the sweet melon and its round trip."""
    monkeypatch.chdir(tmp_path)
    statements = _snippet_statements()
    first_simulation = next(k for k, s in enumerate(statements) if "simulate(" in s)
    ns, stopped = _run_snippet(statements[:first_simulation])
    design = ns["design"]
    assert design.G0.shape == (41, 41, 3, 3) and design.case.name == "sweet-melon"
    # Eq:ExampleSphere: lambda1_0 = 8 cos(9 pi/40 (theta2 - 2)), at theta = (0, 0)
    assert design.fields["lambda1_0"][0, 0] == pytest.approx(8 * np.cos(9 * np.pi / 40 * -2), rel=1e-14)
    if stopped:
        pytest.skip(stopped)
    assert np.array_equal(ns["same"].G0, design.G0) and np.array_equal(ns["same"].G1, design.G1)
    assert (tmp_path / "runs" / "melon-design" / "growth.npz").is_file()


@pytest.mark.slow
def test_readme_snippet_runs_whole(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ns, stopped = _run_snippet(_snippet_statements())
    if stopped:
        pytest.skip(stopped)
    sim = ns["sim"]
    # 10 x 5 x 1 Q4 (docs/benchmarks.md, mesh refinement: RMS 8.75e-5 at this mesh)
    assert sim.passed is True and sim.shape_error.rms < 2e-4
    assert ns["_stdout"].split()[0] == "True"
    assert (tmp_path / "runs" / "melon-fem" / "simulation.json").is_file()
