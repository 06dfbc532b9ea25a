"""Random case files through ``growshell design``: a complete output or one error line, never a crash.

Each example writes a case file built from the whitelist of :mod:`growshell.expressions`
(random formulas, surfaces of revolution around the usual cylinder, random domains and
thicknesses, including degenerate, singular, NaN-producing and huge inputs) and runs
``growshell -q design CASE --out DIR --grid 9 9 --no-figures`` in-process.  Each run must
end in one of two ways, within :data:`SECONDS` seconds:

- exit 0 and every output docs/outputs.md lists for ``design`` (figures aside);
- exit 2, exactly one stderr line starting ``growshell: error: `` naming the case file, and
  no output directory (nor any temporary sibling of it).

``benchmarks/fuzz_cases.py N`` runs N examples and prints the outcomes and the slowest cases.
"""

from __future__ import annotations

import contextlib
import io
import re
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from growshell.cli.main import main
from growshell.expressions import FUNCTIONS

ROOT = Path(__file__).resolve().parents[1]

#: CPU seconds one design run may take (grid 9 x 9, no figures; the process's CPU time, so that
#: other jobs on the machine, pytest-xdist's other worker included, count little): a bound on
#: runaways, not a benchmark.  The slowest case known (a sphere through its pole from a cylinder,
#: 2h = 1) takes 9.5 s idle, 12 s beside three busy loops and 22 s beside some fifteen jobs on
#: 2 cores; a runaway simplification runs without end.
SECONDS = 60.0

#: examples of the default suite and of CI's slow step (deterministic: derandomize=True)
EXAMPLES = 12
EXAMPLES_SLOW = 300

NUMBERS = ["0", "1", "2", "4", "0.5", "-1", "1e-300", "1e300", "123456789012345678901234567890", "pi",
           "2**64", "(-1)", "1/3"]
SYMBOLS = ["theta1", "theta2"]

# ------------------------------------------------------------------------------- formulas
leaves = st.sampled_from(SYMBOLS + NUMBERS)


def _combine(children):
    unary = st.builds(lambda f, a: f"{f}({a})", st.sampled_from(sorted(FUNCTIONS)), children)
    binary = st.builds(lambda a, op, b: f"({a}{op}{b})", children, st.sampled_from(["+", "-", "*", "/"]), children)
    power = st.builds(lambda a, e: f"({a})**{e}", children, st.sampled_from(["2", "3", "-1", "0.5", "64", "(-2)"]))
    return unary | binary | power


formulas = st.recursive(leaves, _combine, max_leaves=6)
profiles = st.recursive(st.sampled_from(["theta2", "1", "2", "4", "0.5"]), _combine, max_leaves=4).map(
    lambda f: f.replace("theta1", "theta2"))


def revolution(radius: str, height: str) -> list[str]:
    """A surface of revolution about the z axis: an orthogonal net of curvature lines."""
    return [f"({radius})*cos(theta1)", f"({radius})*sin(theta1)", height]


def mostly(usual, unusual, share: int = 8):
    """``usual`` in ``share`` out of 10 draws, else ``unusual``."""
    return st.integers(0, 9).flatmap(lambda k: usual if k < share else unusual)


CYLINDER = revolution("4", "theta2")
references = mostly(st.just(CYLINDER),
                    st.sampled_from([["theta1", "theta2", "0"], revolution("2", "theta2"),
                                     ["4*sin(theta1)", "4*cos(theta1)", "theta2"]])
                    | st.lists(formulas, min_size=3, max_size=3))
def _number(*values):
    return st.sampled_from([str(v) for v in values])


#: families of admissible targets with random coefficients (most designs succeed)
admissible = (st.builds(lambda R, a, k, b: revolution(f"{R} + {a}*sin({k}*theta2)", f"{b}*theta2"),
                        _number(2, 4, 8), _number(0, 0.5, 1, 3, -4), _number(1, 2, 5), _number(0.5, 1, 2, -1))
              | st.builds(lambda R, c: revolution(f"{R}*cos({c}*(theta2-2))", f"-{R}*sin({c}*(theta2-2))"),
                          _number(2, 4), _number("9*pi/40", 0.3, 0.7))
              | st.builds(lambda R, t: [f"{R}*cos(theta1 + {t}*theta2)", f"{R}*sin(theta1 + {t}*theta2)", "theta2"],
                          _number(2, 4), _number(0.1, 0.5, 1)))
targets = mostly(
             st.builds(revolution, profiles, profiles)
           | st.builds(lambda r: revolution(r, "theta2"), profiles)
           | st.sampled_from([["theta2*cos(theta1)", "theta2*sin(theta1)", "theta2"],   # the cone: apex at theta2 = 0
                              ["4*cos(theta1)", "4*cos(theta1)", "theta2"],             # singular everywhere
                              revolution("4*sin(theta2)", "-4*cos(theta2)")])             # a sphere with poles
           | st.lists(formulas, min_size=3, max_size=3),
           admissible, share=7)
domains = mostly(st.sampled_from(['[0.0, "pi"]', '[0.0, "2*pi"]', "[0.0, 4.0]", "[-1.0, 1.0]", "[0.5, 3.0]", "[0, 1]"]),
                 st.builds("[{}, {}]".format, st.sampled_from(
                     ["0", "1", "-4", "1e-12", "1e300", "-1e300", "inf", "nan", '"pi/2"', '"2*pi"', '"1/0"', '"log(0)"',
                      "1e-300", '"theta1"', "true"]), st.sampled_from(["0", "1", "4", "1e-300", "1e300", '"pi"'])))
thicknesses = mostly(st.sampled_from(["0.02", "0.2", "1"]),
                     st.sampled_from(["3", "100", "0", "-0.02", "1e-300", "1e300", "nan", '"0.02"', "[1]"]))


def _toml_list(items: list[str]) -> str:
    return "[" + ", ".join(f'"{item}"' for item in items) + "]"


@st.composite
def case_files(draw) -> str:
    """The text of a random case file (some with a [change_of_variables] table)."""
    lines = ['name = "fuzz"', "[domain]",
             f"theta1 = {draw(domains)}", f"theta2 = {draw(domains)}",
             "[reference]", f"position = {_toml_list(draw(references))}",
             "[target]", f"position = {_toml_list(draw(targets))}",
             "[shell]", f"thickness = {draw(thicknesses)}"]
    if draw(st.integers(0, 9)) == 0:
        lines += ["[change_of_variables]", f'eta1 = "{draw(formulas)}"', f'eta2 = "{draw(formulas)}"']
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- one run
def design_outputs() -> set[str]:
    """The files the table "Outputs of `growshell design`" of docs/outputs.md lists, figures aside."""
    text = (ROOT / "docs" / "outputs.md").read_text()
    section = text.split("## Outputs of `growshell design`", 1)[1].split("\n## ", 1)[0]
    names = set()
    for row in re.findall(r"^\| (.*) \|$", section, flags=re.M):
        first_column = row.split(" | ", 1)[0]
        for name in re.findall(r"`([\w./]+\.\w+)`", first_column):
            if "_ij" in name:
                names |= {name.replace("ij", f"{i}{j}") for i in "123" for j in "123"}
            elif not name.endswith(".png"):
                names.add(name)
    return names


def run_design(text: str) -> tuple[int, str, float, set[str]]:
    """Run ``growshell -q design`` on ``text``; return (status, stderr, seconds, files left)."""
    with tempfile.TemporaryDirectory() as root:
        case = Path(root) / "fuzz.toml"
        case.write_text(text, encoding="utf-8")
        stderr = io.StringIO()
        start = time.process_time()   # CPU seconds of this process: a loaded machine does not count
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            status = main(["-q", "design", str(case), "--out", str(Path(root) / "out"),
                           "--grid", "9", "9", "--no-figures"])
        seconds = time.process_time() - start
        files = {str(p.relative_to(root)) for p in Path(root).rglob("*")} - {"fuzz.toml"}
        return status, stderr.getvalue(), seconds, files


def outcome(text: str) -> tuple[str, float, str]:
    """Classify one run: ("ok" | "error" | "FAILED: why", seconds, stderr)."""
    status, err, seconds, files = run_design(text)
    case = re.escape(str(Path("fuzz.toml")))
    if "Traceback" in err:
        return "FAILED: traceback", seconds, err
    if status == 0:
        missing = {f"out/{name}" for name in design_outputs()} - files
        return ("FAILED: incomplete output " + ", ".join(sorted(missing)) if missing else "ok"), seconds, err
    lines = err.strip().splitlines()
    if status == 3:   # written, and failed its own self-checks: the last line is the verdict
        missing = {f"out/{name}" for name in design_outputs()} - files
        if missing:
            return "FAILED: incomplete output of a failed design " + ", ".join(sorted(missing)), seconds, err
        if not lines or not re.match(r"growshell: \S+: FAILED: self-check '\w+' failed", lines[-1]):
            return "FAILED: exit 3 without the verdict naming the failed self-check", seconds, err
        return "failed verdict", seconds, err
    if status != 2:
        return f"FAILED: exit {status}", seconds, err
    errors = [line for line in lines if line.startswith("growshell: error: ")]
    if len(errors) != 1 or lines[-1] != errors[0] or not re.match(rf"growshell: error: \S*{case}: ", errors[0]):
        return "FAILED: not one error line naming the case file, at the end", seconds, err
    if not all(line.startswith("growshell: ") for line in lines):
        return "FAILED: stray lines on stderr", seconds, err
    if files:
        return "FAILED: output left behind " + ", ".join(sorted(files)), seconds, err
    return "error", seconds, err


# ------------------------------------------------------------------------------- known crashes
def _case(target: str, theta2: str = "[0.0, 4.0]") -> str:
    return (f'name = "known"\n[domain]\ntheta1 = [0.0, "pi"]\ntheta2 = {theta2}\n[reference]\n'
            f'position = {_toml_list(CYLINDER)}\n[target]\nposition = [{target}]\n[shell]\nthickness = 0.02\n')


#: Case files on which the fuzzing once found a crash or an error naming no field; each must
#: now end in a complete output or one error line naming a field of the case file.
FORMER_CRASHES = {
    "cone apex (LinAlgError in shape_operator)": _case('"theta2*cos(theta1)", "theta2*sin(theta1)", "theta2"'),
    "x,2 = 0 everywhere (LinAlgError)": _case('"4*cos(theta1)", "4*sin(theta1)", "1"'),
    "integer beyond int64 in asinh (TypeError in NumPy)": _case(
        '"4*cos(theta1)", "4*sin(theta1)", "theta2 + asinh(2**64)"'),
    "integer beyond int64 in tanh": _case('"4*cos(theta1)", "4*sin(theta1)", "theta2*tanh(10**20)"'),
    "sqrt(theta2**2): DiracDelta in the derivatives of Abs (NameError)": _case(
        '"sqrt(theta2**2)*cos(theta1)", "sqrt(theta2**2)*sin(theta1)", "theta2"', theta2="[1.0, 4.0]"),
    "a domain of width 1e300 (self-check overflow)": _case(
        '"sqrt(theta2+1)*cos(theta1)", "sqrt(theta2+1)*sin(theta1)", "theta2"', theta2="[0, 1e300]"),
    "a domain of width 1e300, general case (non-finite seed)": _case(
        '"2*cos(theta1 + theta2)", "2*sin(theta1 + theta2)", "theta2"', theta2="[0.5, 3.0]").replace(
        'theta1 = [0.0, "pi"]', "theta1 = [-4, 1e300]"),
}

#: what an error line says after ``<case file>: ``: a field of the case file (or the TOML syntax)
FIELD = re.compile(r"(domain|reference|target|shell|change_of_variables|simulation)\b[\w.\[\]]*: |TOML syntax error|"
                   r"case file ")


@pytest.mark.parametrize("text", list(FORMER_CRASHES.values()), ids=list(FORMER_CRASHES))
def test_former_crash_is_an_output_or_a_field_error(text):
    result, seconds, err = outcome(text)
    assert result == "ok" or (result == "error" and FIELD.search(err)), f"{result}: {err}"


def test_designs_with_big_integers_and_abs_are_exact():
    """``asinh(2**64)`` is a constant shift and ``sqrt(theta2**2)`` is ``theta2`` on [1, 4]: both design."""
    assert outcome(FORMER_CRASHES["integer beyond int64 in asinh (TypeError in NumPy)"])[0] == "ok"
    assert outcome(FORMER_CRASHES["sqrt(theta2**2): DiracDelta in the derivatives of Abs (NameError)"])[0] == "ok"


# ------------------------------------------------------------------------------- the property
def check_random_case(text: str) -> None:
    """A complete output or one error line naming a field, within :data:`SECONDS`."""
    result, seconds, err = outcome(text)
    assert not result.startswith("FAILED"), f"{result}\n--- case file\n{text}--- stderr\n{err}"
    assert result in ("ok", "failed verdict") or FIELD.search(err), f"the error names no field of the case file: {err}"
    assert seconds < SECONDS, f"{seconds:.1f} s\n{text}"
    event(result)


FUZZ = dict(derandomize=True, deadline=None, database=None,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@settings(max_examples=EXAMPLES, **FUZZ)
@given(case_files())
def test_random_case_is_a_complete_output_or_one_error_line(text):
    check_random_case(text)


@pytest.mark.slow
@settings(max_examples=EXAMPLES_SLOW, **FUZZ)
@given(case_files())
def test_many_random_cases(text):
    """The same property on more examples (CI's slow step; ``benchmarks/fuzz_cases.py N`` for more)."""
    check_random_case(text)


def test_readme_lists_the_design_outputs():
    assert {"growth.csv", "growth.npz", "summary.json", "base_surfaces.vtu", "abaqus/README.txt",
            "abaqus/G0_11.csv", "abaqus/G1_33.csv"} <= design_outputs()
