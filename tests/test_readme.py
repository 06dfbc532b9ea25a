"""The README's commands: the main job runs as written, and CI runs the test command verbatim."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from growshell.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.*?)\n```", text, flags=re.S)


def test_ci_runs_the_readme_test_command():
    test_command = _bash_blocks()[1].strip()
    assert "pytest" in test_command
    assert test_command in (ROOT / ".ci" / "run").read_text()


def test_main_job_runs_as_written(tmp_path, monkeypatch):
    """Each ``.venv/bin/growshell ...`` step of the first command, run in a fresh directory."""
    monkeypatch.chdir(tmp_path)
    steps = [s.strip() for s in _bash_blocks()[0].split("&&")]
    growshell_steps = [shlex.split(s)[1:] for s in steps if s.startswith(".venv/bin/growshell ")]
    assert [s[0] for s in growshell_steps] == ["examples", "design", "simulate"]
    for argv in growshell_steps:
        if argv[0] == "simulate":
            pytest.importorskip("ngsolve")
        assert main(["-q", *argv]) == 0, argv
    summary = (tmp_path / "runs" / "sweet-melon" / "summary.json").read_text()
    assert '"passed": true' in summary
    # the grown sphere of radius 4: within 0.01 % of its bounding-box diagonal (issue target)
    simulation = json.loads((tmp_path / "runs" / "sweet-melon-fem" / "simulation.json").read_text())
    assert simulation["final"]["converged"]
    assert simulation["shape_error"]["rms"] < 1e-4 and simulation["growth"]["kind"] == "table"
