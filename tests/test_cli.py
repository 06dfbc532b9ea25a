"""The command line: outputs of ``growshell design`` and the one-line error contract."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from growshell.cli.main import main
from growshell.cli.examples import bundled_examples

from case_texts import MELON

GOOD = MELON.replace('name = "sweet-melon"', 'name = "melon"')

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


def test_abaqus_readme_names_the_frame_once(melon_run):
    first = (melon_run / "abaqus" / "README.txt").read_text().splitlines()[0]
    assert first.startswith("Growth tensor components in the reference orthonormal {ghat1, ghat2, n} frame,")
    assert first.count("frame") == 1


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
    from growshell.mesh_examples import MESH_EXAMPLES

    assert {line.split()[0] for line in out.splitlines()} == set(bundled_examples()) | set(MESH_EXAMPLES)
    assert len(bundled_examples()) == 9 and len(MESH_EXAMPLES) == 4
    status, out, _ = run_cli(capsys, "examples", "--all", "--out", str(tmp_path))
    assert status == 0 and len(list(tmp_path.glob("*.toml"))) == 13 and len(out.splitlines()) == 13 + 6  # + meshes
    # a mesh example brings its meshes (the formula reference of the melon needs none)
    assert len(list(tmp_path.glob("*.obj"))) == 6
    (tmp_path / "sweet-melon.toml").write_text("# edited\n")
    status, _, err = run_cli(capsys, "examples", "sweet-melon", "--out", str(tmp_path))
    assert status == 2 and "sweet-melon.toml exists, differs from the bundled example and was not written" in err
    status, _, err = run_cli(capsys, "examples", "banana")
    assert status == 2 and "unknown example 'banana'" in err


def _replace(text, old, new):
    assert old in text
    return text.replace(old, new)


BAD = {
    "toml-syntax": (lambda t: t.replace("thickness = 0.02", "thickness = = 0.02"), "TOML syntax error: Invalid value (at line 10"),
    "missing-table": (lambda t: t.split("[shell]")[0], "missing table [shell]"),
    "unknown-key": (lambda t: t + "colour = 3\n", "unknown key 'colour' in [shell]"),
    "unknown-table": (lambda t: t + "[extra]\na = 1\n", "unknown top-level table [extra]"),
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
    prefix = f"growshell: error: {case}: "
    assert len(lines) == 1 and lines[0].startswith(prefix), err
    assert lines[0].removeprefix(prefix).startswith(field), lines[0]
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


# ------------------------------------------------------------------------------- the error boundary
@pytest.fixture
def melon_case(tmp_path):
    case = tmp_path / "melon.toml"
    case.write_text(GOOD)
    return case


def _design_raising(monkeypatch, error):
    import growshell.growth.design as growth_design

    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(growth_design, "design", fail)


def _only_the_case_left(case):
    assert [p.name for p in case.parent.iterdir()] == [case.name]


@pytest.mark.parametrize("command", ["design", "simulate"])
@pytest.mark.parametrize("out", [".", "..", "runs/.."])
def test_out_must_name_a_directory(command, out, melon_case, capsys, monkeypatch):
    monkeypatch.chdir(melon_case.parent)
    status, _, err = run_cli(capsys, command, melon_case.name, "--out", out, "--grid", "5", "5")
    assert status == 2
    assert err.strip().splitlines() == [f"growshell: error: melon.toml: --out {out}: the output directory needs a "
                                        "name of its own (growshell writes a new directory there)"]
    _only_the_case_left(melon_case)


def test_solver_error_names_the_case_file(melon_case, capsys, monkeypatch):
    from growshell.errors import ConvergenceError

    _design_raising(monkeypatch, ConvergenceError("growth did not finish within max_steps = 1 (s = 0.25)"))
    status, _, err = run_cli(capsys, "design", str(melon_case), "--out", str(melon_case.parent / "o"))
    assert status == 2
    assert err.strip() == f"growshell: error: {melon_case}: growth did not finish within max_steps = 1 (s = 0.25)"


def test_message_with_the_prefix_is_not_prefixed_twice_and_is_one_line(melon_case, capsys, monkeypatch):
    from growshell.errors import GrowshellError

    _design_raising(monkeypatch, GrowshellError(f"{melon_case}: target.position: singular\n  at theta2 = 0"))
    status, _, err = run_cli(capsys, "design", str(melon_case), "--out", str(melon_case.parent / "o"))
    assert status == 2
    assert err.strip() == f"growshell: error: {melon_case}: target.position: singular; at theta2 = 0"


@pytest.mark.parametrize("error", [np.linalg.LinAlgError("Singular matrix"), ZeroDivisionError("division by zero"),
                                   FloatingPointError("overflow"), OverflowError("math range error"),
                                   MemoryError("Unable to allocate 75 GiB")])
def test_numeric_failure_is_the_cases_one_line_error(error, melon_case, capsys, monkeypatch):
    _design_raising(monkeypatch, error)
    status, _, err = run_cli(capsys, "design", str(melon_case), "--out", str(melon_case.parent / "o"))
    assert status == 2
    assert err.strip() == (f"growshell: error: {melon_case}: the computation broke down on this case's data "
                           f"({type(error).__name__}: {error}); check the formulas and the domain for singular or "
                           "huge values")
    _only_the_case_left(melon_case)
    with pytest.raises(type(error)):
        main(["--debug", "design", str(melon_case), "--out", str(melon_case.parent / "o")])


def test_a_bug_is_exit_1_with_one_line_and_a_traceback_with_debug(melon_case, capsys, monkeypatch):
    _design_raising(monkeypatch, TypeError("unsupported operand"))
    status, _, err = run_cli(capsys, "design", str(melon_case), "--out", str(melon_case.parent / "o"))
    assert status == 1
    assert err.strip() == ("growshell: internal error: TypeError: unsupported operand "
                           "(a bug in growshell; --debug shows the traceback)")
    with pytest.raises(TypeError, match="unsupported operand"):
        main(["--debug", "design", str(melon_case), "--out", str(melon_case.parent / "o")])


def test_python_warnings_do_not_reach_stderr(melon_case, capsys, monkeypatch):
    import warnings

    import growshell.growth.design as growth_design

    def warn_then_fail(*args, **kwargs):
        warnings.warn("invalid value encountered in sqrt", RuntimeWarning)
        raise growth_design.GrowshellError("target.position: not finite")

    monkeypatch.setattr(growth_design, "design", warn_then_fail)
    status, _, err = run_cli(capsys, "-q", "design", str(melon_case), "--out", str(melon_case.parent / "o"))
    assert status == 2 and err.strip() == f"growshell: error: {melon_case}: target.position: not finite"


def test_ctrl_c_exits_130_and_leaves_no_output(melon_case, capsys, monkeypatch):
    """Interrupted while the outputs are being written: nothing is left behind."""
    import growshell.growth.design_files as design_output

    def write_then_interrupt(design, directory, figures=True):
        (Path(directory) / "growth.csv").write_text("theta1\n")
        raise KeyboardInterrupt

    monkeypatch.setattr(design_output, "write_design", write_then_interrupt)
    status, out, err = run_cli(capsys, "design", str(melon_case), "--out", str(melon_case.parent / "o"),
                               "--grid", "5", "5", "--no-figures")
    assert status == 130
    assert err.strip().splitlines()[-1] == "growshell: interrupted; no output written"
    _only_the_case_left(melon_case)


def test_missing_subcommand_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as stop:
        main([])
    assert stop.value.code == 2 and "COMMAND" in capsys.readouterr().err


# ------------------------------------------------------------------------------- progress
from growshell.cli import progress as progress_module  # noqa: E402

#: fake events of a compressible-start run (simulate_growth's progress events): 3 growth steps, the transfer with two
#: Newton iterations, 2 thickness steps, the final solve with three Newton iterations
EVENTS = ([(s, {"phase": "growth", "step": k, "newton": 4, "value": s}) for k, s in enumerate((0.2, 0.6, 1.0), 1)]
          + [(1.0, {"phase": "transfer", "step": 3})]
          + [(1.0, {"phase": "transfer", "newton_iteration": k, "correction": 10.0 ** -k, "energy_change": None})
             for k in (1, 2)]
          + [(1.0, {"phase": "thickness", "step": k, "newton": 3, "value": v}) for k, v in ((4, 2.0), (5, 1.0))]
          + [(1.0, {"phase": "final", "done": False, "step": 5})]
          + [(1.0, {"phase": "final", "newton_iteration": k, "correction": 10.0 ** -k, "energy_change": -10.0 ** -k})
             for k in (1, 2, 3)]
          + [(1.0, {"phase": "final", "done": True, "step": 5, "newton": 3})])
LOAD_STEPS, PHASES_SEEN = 6, 4  # growth 3, transfer 1, thickness 2


class _Clock:
    def __init__(self, step):
        self.now, self.step = 0.0, step

    def __call__(self):
        self.now += self.step
        return self.now


def _log_lines(caplog, renderer):
    with caplog.at_level("DEBUG", logger="growshell.cli.progress"):
        for s, info in EVENTS:
            renderer(s, info)
        renderer.close()
    return [(r.levelname, r.getMessage()) for r in caplog.records]


def test_log_progress_quick_run_is_one_line_per_phase(caplog):
    """Events 1 s apart: the phase lines and the end of the final solve; the rest is DEBUG (-v)."""
    records = _log_lines(caplog, progress_module.LogProgress("melon", heartbeat=10.0, clock=_Clock(1.0)))
    assert not any("\r" in m for _, m in records)
    info = [m for level, m in records if level == "INFO"]
    assert info == ["melon: growth", "melon: transfer to the final mesh", "melon: thickness continuation",
                    "melon: final solve", "melon: final solve: done, 3 Newton iterations"]
    debug = [m for level, m in records if level == "DEBUG"]
    assert len(debug) == LOAD_STEPS + 5  # every load step and Newton iteration
    assert "melon: growth: s = 0.600, step 2, 4 Newton iterations" in debug
    assert "melon: final solve: Newton iteration 3, correction 1.00e-03, energy change -1.00e-03" in debug


def test_log_progress_slow_run_shows_every_step_and_newton_iteration(caplog):
    """Events 10 s apart (a 4-minute final solve): each is one line, so the run never looks hung."""
    records = _log_lines(caplog, progress_module.LogProgress("melon", heartbeat=10.0, clock=_Clock(10.0)))
    info = [m for level, m in records if level == "INFO"]
    # every event but the one that opens its phase (the phase line stands for it)
    opening = 3  # growth step 1, the transfer step, thickness step 4
    assert len(info) == PHASES_SEEN + LOAD_STEPS - opening + 5 + 1 and not any("\r" in m for m in info)
    assert "melon: final solve: Newton iteration 1, correction 1.00e-01, energy change -1.00e-01" in info
    assert "melon: transfer to the final mesh: Newton iteration 2, correction 1.00e-02" in info


class _FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_terminal_progress_one_frame_per_event():
    pytest.importorskip("tqdm")
    stream = _FakeTerminal()
    renderer = progress_module.progress_renderer("melon", stream=stream)
    assert isinstance(renderer, progress_module.TerminalProgress)
    for s, info in EVENTS:
        renderer(s, info)
    renderer.close()
    frames = [f for f in stream.getvalue().split("\r") if f.strip()]
    assert len(frames) <= len(EVENTS) + 2  # the opening frame, one per event, the closing one
    assert len(set(frames)) == len(frames), "a frame written twice"
    assert "final solve" in frames[-1] and "100%" in frames[-1]
    assert any("Newton iteration 2, correction 1.00e-02, energy change -1.00e-02" in f for f in frames)


def test_renderer_for_a_file_is_log_lines_and_none_when_off():
    assert isinstance(progress_module.progress_renderer("m", stream=io.StringIO()),
                      progress_module.LogProgress)
    assert progress_module.progress_renderer("m", enabled=False) is None


def test_apple_pole_is_admitted_with_one_warning_line(tmp_path, capsys):
    """The apple's target collapses theta2 = 2 to a point: design warns and succeeds."""
    case = tmp_path / "apple.toml"
    case.write_text(bundled_examples()["apple"])
    status, _, err = run_cli(capsys, "-q", "design", str(case), "--out", str(tmp_path / "out"), "--grid", "9", "9",
                             "--no-figures")
    assert status == 0, err
    pole = [line for line in err.splitlines() if "has a pole" in line]
    assert len(pole) == 1 and "theta2 = 2" in pole[0], err
    assert (tmp_path / "out" / "growth.npz").is_file()
