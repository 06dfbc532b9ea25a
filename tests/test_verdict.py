"""Every judging command ends with PASSED or FAILED (the error and the tolerance), also with -q,
and a failed verdict exits 3 (growshell.cli.verdict, the designs' and simulations' verdicts)."""

from __future__ import annotations

import pytest

import growshell.growth.checks as design_checks
import growshell.growth.mesh_design as mesh_design
from growshell.cli.main import main
from growshell.cli.verdict import EXIT_FAILED
from growshell.fem.measurement.shape_error import simulation_verdict
from growshell.growth.validity import design_verdict
from growshell.references import WIDER_CYLINDER_CASE


def _last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


def test_a_passing_design_says_passed_even_quiet(tmp_path, capsys):
    case = tmp_path / "wider.toml"
    case.write_text(WIDER_CYLINDER_CASE)
    assert main(["-q", "design", str(case), "--out", str(tmp_path / "d"), "--grid", "9", "9", "--no-figures"]) == 0
    last = _last_line(capsys.readouterr().err)
    assert last.startswith("growshell: wider-cylinder: PASSED: ") and "tolerance 1e-08" in last
    assert f"wrote {tmp_path / 'd'}" in last


def test_a_failed_self_check_exits_3_and_writes_the_design(tmp_path, capsys, monkeypatch):
    """A design whose check failed once exited 0 (mesh) or 2 with nothing written (formula)."""
    real = design_checks.metric_check

    def broken(*args, **kwargs):
        out = dict(real(*args, **kwargs))
        out["order1"] = 3.0e-3  # a design that misses G^T G = C at first order
        return out

    monkeypatch.setattr(design_checks, "metric_check", broken)
    case = tmp_path / "wider.toml"
    case.write_text(WIDER_CYLINDER_CASE)
    out = tmp_path / "d"
    assert main(["-q", "design", str(case), "--out", str(out), "--grid", "9", "9", "--no-figures"]) == EXIT_FAILED
    last = _last_line(capsys.readouterr().err)
    assert last.startswith("growshell: wider-cylinder: FAILED: self-check 'metric' failed: order1 = 0.003 > tolerance 1e-08")
    assert (out / "summary.json").is_file()
    # simulate refuses to verify a design that failed its own checks: exit 3, nothing written
    assert main(["-q", "simulate", str(case), "--design", str(out), "--out", str(tmp_path / "fem")]) == EXIT_FAILED
    assert "FAILED: self-check 'metric' failed" in _last_line(capsys.readouterr().err)
    assert not (tmp_path / "fem").exists()


def test_a_failed_mesh_check_exits_3(tmp_path, capsys, monkeypatch):
    real = mesh_design.metric_identity

    def broken(*args, **kwargs):
        return {**real(*args, **kwargs), "order0": 1e-3, "passed": False}

    monkeypatch.setattr(mesh_design, "metric_identity", broken)
    assert main(["examples", "plate-saddle", "--out", str(tmp_path / "ex")]) == 0
    capsys.readouterr()
    code = main(["-q", "design", str(tmp_path / "ex" / "plate-saddle.toml"), "--out", str(tmp_path / "d"),
                 "--no-figures"])
    assert code == EXIT_FAILED
    assert "plate-saddle: FAILED: self-check 'metric' failed: order0 = 0.001" in _last_line(capsys.readouterr().err)


def test_design_verdict_names_the_largest_residual():
    checks = {"metric": {"order0": 1e-16, "order1": 3e-15, "tolerance": 1e-8, "passed": True},
              "validity": {"min_growth_function_lambda": 1.2}}
    assert design_verdict(checks) == ("PASSED: 1 self-check within its tolerance (largest residual 3.00e-15 in "
                                      "'metric', tolerance 1e-08)")
    checks["metric"].update(order1=2e-6, passed=False)
    assert design_verdict(checks) == "FAILED: self-check 'metric' failed: order1 = 2e-06 > tolerance 1e-08"


def test_a_smallest_value_in_a_passed_check_is_a_margin_not_its_largest_residual():
    # the general case's stress-free check: C0 - I, C1 and the smallest det A0 (about 1)
    checks = {"stress_free": {"C0_minus_I": 2.4e-15, "C1": 1.6e-15, "min_det_A0": 0.9999999999999987,
                              "tolerance": 1e-8, "passed": True}}
    assert design_verdict(checks) == ("PASSED: 1 self-check within its tolerance (largest residual 2.40e-15 in "
                                      "'stress_free', tolerance 1e-08)")


@pytest.mark.parametrize("rms, converged, expected", [
    (9.5e-6, True, "PASSED: shape error RMS 9.50e-06 <= tolerance 5e-04 (max 2.40e-05)"),
    (6.34e-4, True, "FAILED: shape error RMS 6.34e-04 > tolerance 5e-04 (max 2.40e-05)"),
    (9.5e-6, False, "FAILED: the final solve did not converge; shape error RMS 9.50e-06 <= tolerance 5e-04"),
])
def test_simulation_verdict(rms, converged, expected):
    summary = {"shape_error": {"rms": rms, "max": 2.4e-5}, "tolerance": 5e-4, "converged": converged,
               "passed": converged and rms <= 5e-4}
    assert simulation_verdict(summary).startswith(expected)
