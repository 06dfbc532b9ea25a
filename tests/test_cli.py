"""The command line: outputs of ``growshell design`` and the one-line error contract."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from growshell.cli.main import main
from growshell.cli.examples import bundled_examples

GOOD = """\
name = "melon"
[domain]
theta1 = [0.0, "pi"]
theta2 = [0.0, 4.0]
[reference]
position = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
[target]
position = ["4*cos(2*theta1)*cos(9*pi/40*(theta2-2))", "4*sin(2*theta1)*cos(9*pi/40*(theta2-2))", "-4*cos(pi/40*(9*theta2+2))"]
[shell]
thickness = 0.02
"""

G_COLUMNS = ["theta1", "theta2"] + [f"G{k}_{a}{b}" for k in (0, 1) for a in "xyz" for b in "xyz"]


def run_cli(capsys, *argv):
    status = main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture(scope="module")
def melon_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("melon")
    case = root / "melon.toml"
    case.write_text(GOOD)
    out = root / "out"
    assert main(["-q", "design", str(case), "--out", str(out), "--grid", "21", "11"]) == 0
    return out


def test_design_writes_every_output(melon_run):
    names = {p.name for p in melon_run.iterdir()}
    expected = {"growth.csv", "growth.npz", "summary.json", "base_surfaces.vtu", "abaqus",
                "growth_functions.png", "surfaces.png", "check_residuals.png"}
    assert expected <= names
    assert not [p for p in melon_run.parent.iterdir() if p.name.startswith(".out")]


def test_growth_csv_columns_and_values(melon_run):
    with open(melon_run / "growth.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == G_COLUMNS + ["lambda1_0", "lambda1_1", "lambda2_0", "lambda2_1"]
    assert len(rows) == 1 + 21 * 11
    table = np.array(rows[1:], dtype=float)
    # first row: theta = (0, 0); lambda1_0 = 8 cos(9 pi/40 (0 - 2)) (Eq:ExampleSphere)
    assert table[0, 0] == 0 and table[0, 1] == 0
    assert table[0, 20] == pytest.approx(8 * np.cos(9 * np.pi / 40 * -2), rel=1e-15)
    assert table[1, 1] == pytest.approx(0.4) and table[11, 0] == pytest.approx(np.pi / 20)
    npz = np.load(melon_run / "growth.npz")
    assert npz["G0"].shape == (21, 11, 3, 3)
    assert np.array_equal(npz["G0"].reshape(-1, 9), table[:, 2:11])


def test_summary_json(melon_run):
    summary = json.loads((melon_run / "summary.json").read_text())
    assert summary["case"] == "melon" and summary["scheme"] == "special"
    assert summary["equation"] == "Eq:GT1"
    assert summary["growth_functions"]["lambda1_0"]["text"] == "8*cos(pi*(9*theta2/40 - 9/20))"
    assert "latex" in summary["growth_functions"]["lambda2"]
    assert summary["checks"]["metric"]["order0"] < 1e-12 and summary["checks"]["metric"]["passed"]
    assert summary["passed"] is True and "growth.csv" in summary["files"]


def test_abaqus_tables_in_reference_frame(melon_run):
    """In {ghat1, ghat2, n} the special-case G0 is diag(lambda1_0/sqrt(E_r), lambda2_0/sqrt(G_r), 1)."""
    rows = np.loadtxt(melon_run / "abaqus" / "G0_11.csv", delimiter=",", skiprows=1)
    theta2 = np.linspace(0, 4, 11)
    assert np.allclose(rows[:, 1:], 8 * np.cos(9 * np.pi / 40 * (theta2 - 2)) / 4, atol=1e-14)
    off = np.loadtxt(melon_run / "abaqus" / "G0_12.csv", delimiter=",", skiprows=1)
    assert np.allclose(off[:, 1:], 0, atol=1e-14)


def test_examples_list_and_write(tmp_path, capsys):
    status, out, _ = run_cli(capsys, "examples")
    assert status == 0
    assert {line.split()[0] for line in out.splitlines()} == set(bundled_examples())
    assert len(bundled_examples()) == 7
    status, out, _ = run_cli(capsys, "examples", "--all", "--out", str(tmp_path))
    assert status == 0 and len(list(tmp_path.glob("*.toml"))) == 7
    (tmp_path / "sweet-melon.toml").write_text("# edited\n")
    status, _, err = run_cli(capsys, "examples", "sweet-melon", "--out", str(tmp_path))
    assert status == 2 and "sweet-melon.toml exists and differs from the bundled example" in err
    status, _, err = run_cli(capsys, "examples", "banana")
    assert status == 2 and "unknown example 'banana'" in err


def _replace(text, old, new):
    assert old in text
    return text.replace(old, new)


BAD = {
    "toml-syntax": (lambda t: t.replace("thickness = 0.02", "thickness = = 0.02"), "TOML syntax error: Invalid value (at line 10"),
    "missing-table": (lambda t: t.split("[shell]")[0], "shell"),
    "unknown-key": (lambda t: t + "colour = 3\n", "colour"),
    "unknown-table": (lambda t: t + "[extra]\na = 1\n", "extra"),
    "unknown-symbol": (lambda t: _replace(t, '"theta2"]', '"theta3"]'), "reference.position[2]"),
    "unknown-function": (lambda t: _replace(t, '"4*sin(theta1)"', '"4*sine(theta1)"'), "reference.position[1]"),
    "python-code": (lambda t: _replace(t, '"4*sin(theta1)"', '"__import__(\'os\').system(\'true\')"'),
                    "reference.position[1]"),
    "two-components": (lambda t: _replace(t, '["4*cos(theta1)", "4*sin(theta1)", "theta2"]',
                                          '["4*cos(theta1)", "4*sin(theta1)"]'), "reference.position"),
    "negative-thickness": (lambda t: _replace(t, "0.02", "-0.02"), "shell.thickness"),
    "text-thickness": (lambda t: _replace(t, "0.02", '"thin"'), "shell.thickness"),
    "reversed-domain": (lambda t: _replace(t, 'theta2 = [0.0, 4.0]', 'theta2 = [4.0, 0.0]'), "domain.theta2"),
    "infinite-domain": (lambda t: _replace(t, 'theta2 = [0.0, 4.0]', 'theta2 = [0.0, inf]'), "domain.theta2"),
    "huge-exponent": (lambda t: _replace(t, '"theta2"]', '"theta2**10**10**10"]'), "reference.position[2]"),
    "complex-values": (lambda t: _replace(t, '"theta2"]', '"sqrt(theta2 - 10)"]'), "reference.position"),
    "singular-target": (lambda t: _replace(t, "9*pi/40*(theta2-2))\", \"4*sin(2*theta1)*cos(9*pi/40*(theta2-2))",
                                           "9*pi/40*(theta2-2))\", \"4*cos(2*theta1)*cos(9*pi/40*(theta2-2))"),
                        "target.position"),
    "not-curvature-lines": (lambda t: _replace(t, '"theta2"]', '"theta2 + theta1"]'), "reference.position"),
    "too-thick": (lambda t: _replace(_replace(t, '"4*cos(theta1)", "4*sin(theta1)"', '"4*sin(theta1)", "4*cos(theta1)"'),
                                     "0.02", "5.0"), "shell.thickness"),
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_input_is_one_line_exit_2_and_no_output(kind, tmp_path, capsys):
    mutate, field = BAD[kind]
    case = tmp_path / f"{kind}.toml"
    case.write_text(mutate(GOOD))
    out = tmp_path / "out"
    status, stdout, err = run_cli(capsys, "design", str(case), "--out", str(out), "--grid", "11", "11")
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("growshell: error:"), err
    assert field in lines[0], lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == [case.name]


def test_missing_case_file(tmp_path, capsys):
    status, _, err = run_cli(capsys, "design", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o"))
    assert status == 2 and "nope.toml" in err and len(err.strip().splitlines()) == 1


def test_debug_shows_the_traceback(tmp_path):
    case = tmp_path / "bad.toml"
    case.write_text(GOOD.replace("0.02", "-1"))
    with pytest.raises(Exception, match="shell.thickness"):
        main(["--debug", "design", str(case), "--out", str(tmp_path / "o")])


def test_general_case_outputs(tmp_path, capsys):
    """The Cereus (analytic map): eta columns, the Omega_r* figure, G_1 printed as Eq:G1e1."""
    case = tmp_path / "cereus.toml"
    case.write_text(bundled_examples()["cereus-forbesii-spiralis"])
    out = tmp_path / "out"
    status, _, err = run_cli(capsys, "-q", "design", str(case), "--out", str(out), "--grid", "21", "11")
    assert status == 0, err
    with open(out / "growth.csv") as fh:
        header = next(csv.reader(fh))
    assert header == G_COLUMNS + ["eta1", "eta2"]
    assert (out / "parameter_domains.png").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scheme"] == "general" and summary["equation"] == "Eq:GT2"
    assert summary["change_of_variables"] == "analytic"
    assert "cosh(pi*(eta1 - eta2))" in summary["growth_functions"]["G1"]["text"]
    for check in ("metric", "stress_free", "QG", "eta_net"):
        assert summary["checks"][check]["passed"], check
