"""Tests of growshell.case: the TOML case file schema and its one-line errors."""

from __future__ import annotations

import dataclasses
import math
from importlib import resources

import pytest
import sympy

from growshell.api import bundled_examples, example_names, load_example
from growshell.case import (Case, ChangeOfVariables, Domain, SimulationSettings, load_case,
                            parse_case)
from growshell.errors import CaseFileError, ExpressionError
from growshell.expressions import THETA1, THETA2
from growshell.mesh_case import MeshCase
from growshell.mesh_examples import MESH_EXAMPLES, mesh_example_files

from case_texts import MELON

pi = sympy.pi

GOOD = MELON

OPTIONAL = """\
[change_of_variables]
eta1 = "asinh(2*theta1)/pi + theta2"
eta2 = "-asinh(2*theta1)/pi + theta2"
[simulation]
elements = [40, 16, 1]
order = 3
youngs_modulus = 906512.0
poisson_ratio = 0.4995
incompressible = false
path = "compressible-start"
initial_poisson_ratio = 0.3
max_steps = 50
tolerance = 1e-8
path_order = 4
path_thickness_factor = 10
load = "stretch"
"""


def fails(text, *parts, source="case.toml", error=CaseFileError):
    """Parse ``text``; expect ``error`` with a one-line message containing ``parts``."""
    with pytest.raises(error) as info:
        parse_case(text, source)
    message = str(info.value)
    assert message.startswith(f"{source}: ") and "\n" not in message, message
    for part in parts:
        assert part in message, message
    return message


def sub(old, new, text=GOOD):
    assert old in text, old
    return text.replace(old, new, 1)


# --- valid files ------------------------------------------------------------------------

def test_minimal_case():
    case = parse_case(GOOD, "melon.toml")
    assert case.name == "sweet-melon" and case.source == "melon.toml"
    assert case.domain == Domain((0.0, math.pi), (0.0, 4.0), (0, pi), (0, 4))
    assert case.reference == (4 * sympy.cos(THETA1), 4 * sympy.sin(THETA1), THETA2)
    assert case.target[0] == 4 * sympy.cos(2 * THETA1) * sympy.cos(9 * pi / 40 * (THETA2 - 2))
    assert case.target[2] == -4 * sympy.cos(pi / 40 * (9 * THETA2 + 2))
    assert case.thickness == 0.02
    assert case.change_of_variables is None and case.simulation is None
    assert isinstance(case.reference, tuple) and isinstance(case.domain.theta1, tuple)


def test_optional_tables():
    case = parse_case(GOOD + OPTIONAL)
    assert case.source == "<string>"
    assert case.change_of_variables == ChangeOfVariables(
        sympy.asinh(2 * THETA1) / pi + THETA2, -sympy.asinh(2 * THETA1) / pi + THETA2)
    assert case.simulation == SimulationSettings(
        elements=(40, 16, 1), order=3, youngs_modulus=906512.0, poisson_ratio=0.4995,
        incompressible=False, path="compressible-start", initial_poisson_ratio=0.3,
        max_steps=50, tolerance=1e-8, path_order=4, path_thickness_factor=10.0, load="stretch")
    assert isinstance(case.simulation.youngs_modulus, float)


def test_simulation_keys_are_all_optional():
    case = parse_case(GOOD + "[simulation]\norder = 2\n")
    assert case.simulation == SimulationSettings(order=2)
    assert case.simulation.given == {"order"}
    assert case.simulation.elements is None and case.simulation.path == "compressible-start"
    assert parse_case(GOOD + "[simulation]\n").simulation == SimulationSettings()
    assert parse_case(GOOD + "[simulation]\nyoungs_modulus = 3\n").simulation.youngs_modulus == 3.0


def test_case_is_frozen_and_hashable():
    case = parse_case(GOOD + OPTIONAL)
    assert hash(case) == hash(parse_case(GOOD + OPTIONAL)) and case == parse_case(GOOD + OPTIONAL)
    with pytest.raises(dataclasses.FrozenInstanceError):
        case.thickness = 1.0
    assert {case: 1}[case] == 1
    assert [f.name for f in dataclasses.fields(Case)] == [
        "name", "source", "domain", "reference", "target", "thickness",
        "change_of_variables", "simulation", "growth_path", "thickness_order", "z_samples", "stretch_range",
        "text", "placement"]


def test_constant_formulas_and_numbers():
    text = sub('theta2 = [0.0, 4.0]', 'theta2 = [-1, "2*pi + 1/2"]')
    text = sub("thickness = 0.02", 'thickness = "1/50"', text)
    case = parse_case(sub('"theta2"]', '2]', text))
    assert case.domain.theta2 == (-1.0, 2 * math.pi + 0.5)
    assert case.domain.theta2_exact == (-1, 2 * pi + sympy.Rational(1, 2))
    assert case.thickness == 0.02 and case.reference[2] == 2


def test_load_case_names_the_file_as_given(tmp_path, monkeypatch):
    (tmp_path / "melon.toml").write_text(GOOD, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert load_case("melon.toml").source == "melon.toml"
    assert load_case(tmp_path / "melon.toml").source == str(tmp_path / "melon.toml")
    (tmp_path / "bad.toml").write_text(sub("0.02", "-0.1"))
    with pytest.raises(CaseFileError, match=r"^bad.toml: shell.thickness: "):
        load_case("bad.toml")


def test_the_bundled_examples_are_the_formula_files_and_the_mesh_examples():
    files = sorted(f.name.removesuffix(".toml") for f in resources.files("growshell.examples").iterdir()
                   if f.name.endswith(".toml"))
    assert files and files == list(bundled_examples())
    assert MESH_EXAMPLES and not set(MESH_EXAMPLES) & set(bundled_examples())
    assert example_names() == sorted([*bundled_examples(), *MESH_EXAMPLES])
    assert {"sweet-melon", "apple", "plate-saddle", "sweet-melon-mesh"} <= set(example_names())


def test_the_shared_melon_text_is_the_bundled_sweet_melon():
    """``case_texts.MELON`` (GOOD here) is the bundled case less its comments and growth history."""
    bundled, minimal = load_example("sweet-melon"), parse_case(GOOD)
    assert (minimal.name, minimal.domain, minimal.reference, minimal.target, minimal.thickness) == (
        bundled.name, bundled.domain, bundled.reference, bundled.target, bundled.thickness)
    assert bundled.growth_path is not None and minimal.growth_path is None


@pytest.mark.parametrize("name", example_names())
def test_every_bundled_example_loads_with_its_name(name, tmp_path):
    """Formula examples from their file in the package, mesh examples from the files written
    for them (case file and meshes)."""
    if name in MESH_EXAMPLES:
        case = load_example(name, tmp_path)
        assert isinstance(case, MeshCase) and case.name == name
        assert {p.name for p in tmp_path.iterdir()} >= set(mesh_example_files(name)) >= {f"{name}.toml"}
        reference, target = case.meshes()
        assert reference.n_faces == target.n_faces > 0
        return
    with resources.as_file(resources.files("growshell.examples") / f"{name}.toml") as path:
        assert path.is_file()
        case = load_case(path)
    assert isinstance(case, Case) and case.name == name and case.source == str(path)
    assert case.thickness > 0 and len(case.target) == 3


# --- unreadable files -------------------------------------------------------------------

def test_unreadable_files(tmp_path):
    with pytest.raises(CaseFileError, match="nope.toml: cannot read case file"):
        load_case(tmp_path / "nope.toml")
    with pytest.raises(CaseFileError, match="cannot read case file"):
        load_case(tmp_path)
    (tmp_path / "latin1.toml").write_bytes(GOOD.replace("sweet", "s\xfc\xdf").encode("latin-1"))
    with pytest.raises(CaseFileError, match="not a UTF-8 text file"):
        load_case(tmp_path / "latin1.toml")
    (tmp_path / "huge.toml").write_text(GOOD + "#" * 2_000_000)
    with pytest.raises(CaseFileError, match="too large"):
        load_case(tmp_path / "huge.toml")


def test_byte_order_mark_is_accepted(tmp_path):
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    assert load_case(tmp_path / "bom.toml").name == "sweet-melon"


# --- bad files --------------------------------------------------------------------------

BAD = {
    "toml-syntax": (sub("thickness = 0.02", "thickness = = 0.02"),
                    "TOML syntax error: Invalid value (at line 10, column 13)"),
    "toml-duplicate": (GOOD + "[shell]\nthickness = 1\n", "TOML syntax error:", "line 11"),
    "missing-name": (sub('name = "sweet-melon"\n', ""), "missing key 'name'"),
    "name-spaces": (sub('"sweet-melon"', '"sweet melon"'), "name: expected", "'sweet melon'"),
    "name-empty": (sub('"sweet-melon"', '""'), "name: expected", "found ''"),
    "name-dots": (sub('"sweet-melon"', '".."'), "name: expected"),
    "name-slash": (sub('"sweet-melon"', '"../x"'), "name: expected"),
    "name-number": (sub('"sweet-melon"', '3'), "name: expected", "found 3"),
    "unknown-top-key": (sub("[domain]", "colour = 3\n[domain]"), "unknown top-level key 'colour'"),
    "unknown-table": (GOOD + "[extra]\na = 1\n", "unknown top-level table [extra] (allowed: name, "
                      "[domain], [reference], [target], [shell], [change_of_variables], [growth_path], [design], "
                      "[simulation])"),
    "material-reserved": (GOOD + "[material]\nmodel = 1\n", "[material] is reserved"),
    "unknown-key": (sub("thickness = 0.02", "thickness = 0.02\nfoo = 1"),
                    "case.toml: unknown key 'foo' in [shell] (allowed: thickness, placement)"),
    "unknown-sim-key": (GOOD + "[simulation]\nsteps = 3\n", "unknown key 'steps' in [simulation]",
                        "max_steps"),
    "missing-table": (GOOD.split("[shell]")[0], "missing table [shell]"),
    "missing-target": (sub("[target]\n", "[nothing]\n"), "unknown top-level table [nothing]"),
    "missing-key": (sub("thickness = 0.02", ""), "missing key 'thickness' in [shell]"),
    "table-not-table": (sub('[shell]\nthickness = 0.02\n', '').replace("[domain]", "shell = 0.02\n[domain]"),
                        "shell: expected a table [shell], found 0.02"),
    "missing-eta2": (GOOD + '[change_of_variables]\neta1 = "theta1"\n',
                     "missing key 'eta2' in [change_of_variables]"),
    "position-two": (sub('["4*cos(theta1)", "4*sin(theta1)", "theta2"]',
                         '["4*cos(theta1)", "4*sin(theta1)"]'),
                     "reference.position: expected a list of 3 formulas"),
    "position-string": (sub('["4*cos(theta1)", "4*sin(theta1)", "theta2"]', '"theta1"'),
                        "reference.position: expected a list of 3", "found 'theta1'"),
    "position-bool": (sub('"theta2"]', 'true]'), "reference.position[2]:", "found true"),
    "position-table": (sub('"theta2"]', '{a = 1}]'), "reference.position[2]:", "found a dict"),
    "domain-reversed": (sub("theta2 = [0.0, 4.0]", "theta2 = [4.0, 0.0]"),
                        "domain.theta2: reversed or empty interval [4.0, 0.0]"),
    "domain-empty": (sub('theta1 = [0.0, "pi"]', 'theta1 = ["pi", 3.141592653589793]'),
                     "domain.theta1: reversed or empty interval"),
    "domain-three": (sub("theta2 = [0.0, 4.0]", "theta2 = [0.0, 2.0, 4.0]"),
                     "domain.theta2: expected a list of two numbers [lo, hi], found [0.0, 2.0, 4.0]"),
    "domain-number": (sub("theta2 = [0.0, 4.0]", "theta2 = 4.0"), "domain.theta2: expected a list"),
    "domain-missing": (sub("theta2 = [0.0, 4.0]\n", ""), "missing key 'theta2' in [domain]"),
    "domain-symbol": (sub('"pi"]', '"2*theta1"]'), "domain.theta1[1]: symbol 'theta1' is not allowed"),
    "domain-infinite": (sub("theta2 = [0.0, 4.0]", "theta2 = [0.0, inf]"),
                        "domain.theta2[1]:", "not a finite real number"),
    "domain-bool": (sub("theta2 = [0.0, 4.0]", "theta2 = [false, 4.0]"),
                    "domain.theta2[0]:", "found false"),
    "thickness-negative": (sub("0.02", "-0.1"),
                           "case.toml: shell.thickness: expected a positive number, found -0.1"),
    "thickness-zero": (sub("0.02", "0"), "shell.thickness: expected a positive number, found 0"),
    "thickness-bool": (sub("0.02", "true"), "shell.thickness: expected a positive number, found true"),
    "thickness-list": (sub("0.02", "[0.02]"), "shell.thickness: expected a positive number"),
    "thickness-formula": (sub("0.02", '"-1/50"'), "shell.thickness: expected a positive number",
                          "'-1/50' (= -0.02)"),
    "thickness-nan": (sub("0.02", "nan"), "shell.thickness:", "not a finite real number"),
    "elements-two": (GOOD + "[simulation]\nelements = [40, 16]\n", "simulation.elements: expected a "
                     "list of 3 positive integers"),
    "elements-zero": (GOOD + "[simulation]\nelements = [40, 0, 1]\n",
                      "simulation.elements[1]: expected a positive integer, found 0"),
    "elements-float": (GOOD + "[simulation]\nelements = [40.0, 16, 1]\n",
                       "simulation.elements[0]: expected a positive integer, found 40.0"),
    "order-zero": (GOOD + "[simulation]\norder = 0\n", "simulation.order: expected an integer in 1..10, found 0"),
    "order-float": (GOOD + "[simulation]\norder = 2.5\n", "simulation.order:", "found 2.5"),
    "order-bool": (GOOD + "[simulation]\norder = true\n", "simulation.order:", "found true"),
    "young-negative": (GOOD + "[simulation]\nyoungs_modulus = -1.0\n",
                       "simulation.youngs_modulus: expected a positive number, found -1.0"),
    "young-string": (GOOD + '[simulation]\nyoungs_modulus = "1e6"\n',
                     "simulation.youngs_modulus:", "found '1e6'"),
    "young-inf": (GOOD + "[simulation]\nyoungs_modulus = inf\n", "simulation.youngs_modulus:"),
    "poisson-half": (GOOD + "[simulation]\npoisson_ratio = 0.5\n",
                     "simulation.poisson_ratio: expected a number in (-1, 0.5), found 0.5"),
    "poisson-minus-one": (GOOD + "[simulation]\ninitial_poisson_ratio = -1\n",
                          "simulation.initial_poisson_ratio:", "found -1"),
    "incompressible-string": (GOOD + '[simulation]\nincompressible = "yes"\n',
                              "simulation.incompressible: expected true or false, found 'yes'"),
    "path-unknown": (GOOD + '[simulation]\npath = "fast"\n', "simulation.path: expected one of "
                     "'compressible-start', 'direct', 'from-target', 'designed', 'blend', found 'fast'"),
    "load-unknown": (GOOD + '[simulation]\nload = "quadratic"\n', "simulation.load: expected one of "
                     "'linear', 'stretch', found 'quadratic'"),
    "path-order-zero": (GOOD + "[simulation]\npath_order = 0\n", "simulation.path_order: expected an integer in 1..10, found 0"),
    "path-thickness-below-one": (GOOD + "[simulation]\npath_thickness_factor = 0.5\n",
                                 "simulation.path_thickness_factor: expected a number >= 1, found 0.5"),
    "max-steps-zero": (GOOD + "[simulation]\nmax_steps = 0\n", "simulation.max_steps:"),
    "tolerance-zero": (GOOD + "[simulation]\ntolerance = 0.0\n",
                       "simulation.tolerance: expected a number in (0, 1), found 0.0"),
    "shape-tolerance-negative": (GOOD + "[simulation]\nshape_tolerance = -1e-3\n",
                                 "simulation.shape_tolerance: expected a positive number, found -0.001"),
    "simulation-date": (GOOD + "[simulation]\ntolerance = 1979-05-27\n", "found a date"),
}

BAD_FORMULAS = {
    "unknown-symbol": (sub('"theta2"]', '"theta3"]'), "case.toml: reference.position[2]: unknown "
                       "symbol 'theta3' (allowed: theta1, theta2, pi)"),
    "unknown-function": (sub('"4*sin(theta1)"', '"4*sine(theta1)"'),
                         "reference.position[1]: unknown function 'sine'"),
    "python-code": (sub('"4*sin(theta1)"', '"__import__(\'os\').system(\'true\')"'),
                    "reference.position[1]:"),
    "syntax": (sub('"theta2"]', '"theta2 +"]'), "reference.position[2]: syntax error at column"),
    "huge-exponent": (sub('"theta2"]', '"theta2**10**10**10"]'), "reference.position[2]:",
                      "too large"),
    "eta-symbol": (GOOD + '[change_of_variables]\neta1 = "theta1"\neta2 = "eta1"\n',
                   "change_of_variables.eta2: unknown symbol 'eta1'"),
    "thickness-symbol": (sub("0.02", '"theta1/100"'), "shell.thickness: symbol 'theta1'"),
    "thickness-word": (sub("0.02", '"thin"'), "shell.thickness: unknown symbol 'thin'"),
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_case_files(kind):
    text, *parts = BAD[kind]
    fails(text, *parts)


@pytest.mark.parametrize("kind", sorted(BAD_FORMULAS))
def test_bad_formulas(kind):
    text, *parts = BAD_FORMULAS[kind]
    fails(text, *parts, error=ExpressionError)


def test_source_prefixes_every_message():
    assert fails(sub("0.02", "-0.1"), source="/some/dir/my case.toml").startswith(
        "/some/dir/my case.toml: shell.thickness:")


def test_parse_case_wants_text():
    with pytest.raises(TypeError):
        parse_case(GOOD.encode())


def test_simulation_table_and_keyword_settings_share_one_validation():
    """The case file and the Python API reject the same values with the same field name."""
    from growshell.errors import GrowshellError
    from growshell.settings import DEFAULTS, settings_from_case

    case = parse_case(GOOD + "[simulation]\norder = 3\nload = \"stretch\"\n")
    s = settings_from_case(case.simulation, elements=(4, 2, 1))
    assert (s.order, s.load, s.elements, s.path) == (3, "stretch", (4, 2, 1), DEFAULTS.path)
    assert s.given == {"order", "load", "elements"}
    assert settings_from_case(None) == DEFAULTS and settings_from_case({"order": 2}).order == 2
    with pytest.raises(GrowshellError, match=r"^simulation\.order: expected an integer in 1\.\.10, found 0$"):
        settings_from_case(None, order=0)
    fails(GOOD + "[simulation]\norder = 0\n", "case.toml: simulation.order: expected an integer in 1..10, found 0")
    with pytest.raises(GrowshellError, match=r"^simulation\.sideways: unknown setting"):
        settings_from_case(None, sideways=1)
    with pytest.raises(GrowshellError, match=r"^simulation\.final_formulation: expected \"mixed\""):
        settings_from_case(None, incompressible=True, final_formulation="displacement")
