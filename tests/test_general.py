"""The general case (Eq:FG0, Eq:G1, Eq:QG, Eq:GT2): bundled examples, the paper's formulas, errors."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest
import sympy

from growshell.case import parse_case
from growshell.errors import ChangeOfVariablesError, GrowshellError, UmbilicPointError
from growshell.expressions import THETA1, THETA2
from growshell.growth import Z
from growshell.growth.design import design
from growshell.growth.general import _parts, deformation_F0, growth_tensor, intermediate_growth, rotation_Q

pi, sqrt, cosh, asinh = sympy.pi, sympy.sqrt, sympy.cosh, sympy.asinh
eta1, eta2 = sympy.symbols("eta1 eta2", real=True)
CHECKS = ("eta_net", "QG", "stress_free", "metric")
R32 = sympy.Rational(3, 2)


def example(name: str) -> str:
    return (resources.files("growshell") / "examples" / f"{name}.toml").read_text()


def as_printed(text: str) -> str:
    """A bundled case without its ``[growth_path]`` (the last table): the paper's case as printed."""
    return text.split("\n[growth_path]")[0] + "\n"


def without_map(text: str) -> str:
    return text.split("[change_of_variables]")[0]


def with_map(text: str, e1: str, e2: str) -> str:
    return without_map(text) + f'[change_of_variables]\neta1 = "{e1}"\neta2 = "{e2}"\n'


@pytest.fixture(scope="module")
def cereus():
    return design(parse_case(example("cereus-forbesii-spiralis"), source="cereus.toml"), grid=(41, 41))


@pytest.fixture(scope="module")
def tendril():
    # the printed tendril designed alone (its bundled eversion history is checked in test_history)
    return design(parse_case(as_printed(example("pumpkin-tendril")), source="tendril.toml"), grid=(101, 101))


RESIDUALS = {"eta_net": ("max_F_relative", "max_M_relative"), "QG": ("residual", "Q_orthogonality"),
             "stress_free": ("C0_minus_I", "C1"), "metric": ("order0", "order1")}


def worst(d) -> float:
    return max(d.checks[check][key] for check, keys in RESIDUALS.items() for key in keys)


def test_cereus_analytic_map_at_round_off(cereus):
    d = cereus
    assert d.scheme == "general" and d.passed and d.change_of_variables.kind == "analytic"
    assert d.G0.shape == d.G1.shape == (41, 41, 3, 3)
    assert set(d.fields) == {"eta1", "eta2"} and set(d.surfaces) == {"reference", "target", "intermediate"}
    assert all(d.checks[k]["passed"] for k in CHECKS)
    assert worst(d) < 1e-12
    assert d.checks["stress_free"]["min_det_A0"] > 0.999
    json.dumps(d.checks)
    # eta on the grid is the case file's map; S_i is the cylinder at eta (Eq:SiSpiral)
    T1, T2 = d.grid
    np.testing.assert_allclose(d.fields["eta1"], np.arcsinh(2 * T1) / np.pi + T2, atol=1e-14)
    e1 = d.fields["eta1"]
    np.testing.assert_allclose(d.surfaces["intermediate"][..., 0], 4 * np.cos(e1), atol=1e-12)


def test_cereus_symbolic_tensors_match_numeric(cereus):
    G0s, G1s = cereus.G0_symbolic, cereus.G1_symbolic
    assert G0s.shape == G1s.shape == (3, 3)
    assert G0s.free_symbols <= {THETA1, THETA2} and G1s.free_symbols <= {THETA1, THETA2}
    T1, T2 = cereus.grid
    for sym, num in ((G0s, cereus.G0), (G1s, cereus.G1)):
        f = sympy.lambdify((THETA1, THETA2), sym, "numpy")
        for i, j in ((0, 0), (7, 31), (40, 40), (20, 3)):
            np.testing.assert_allclose(np.array(f(T1[i, j], T2[i, j]), float), num[i, j], atol=1e-12)


def test_cereus_G1_matches_paper_Eq_G1e1(cereus):
    """The paper's Eq:G1e1, compared by exact SymPy simplification of the difference to 0."""
    c = cosh(pi * (eta1 - eta2))
    quartic = sqrt(cosh(pi * (eta1 - eta2) / 2) ** 4)
    paper = {
        "g1(eta) (x) g^1(eta)": sqrt(c + 1) / 8 - Z * (16 * pi * quartic + c**2 + 2 * c + 1) / (32 * (c + 1) ** R32),
        "g2(eta) (x) g^2(eta)": sqrt(c + 1) / 2 + 2 * pi * Z * quartic / (c + 1) ** R32,
    }
    ours = cereus.symbolic_general.G1_functions
    assert cereus.symbolic_general.G1_variables == "eta" and set(ours) == set(paper)
    for key, expr in paper.items():
        assert ours[key].free_symbols <= {eta1, eta2, Z}
        assert sympy.simplify((ours[key] - expr).rewrite(sympy.exp)) == 0
    assert cereus.symbolic_general.G1_text.startswith("G_1 = [")



def test_cereus_F0_matches_paper_Eq_F0e1(cereus):
    """Eq:F0e1 (the paper's F0 of the helicoid) from Eq:FG0 with the case file's map."""
    T1, T2 = cereus.grid
    ref = cereus.reference.evaluate(T1, T2)
    tgt = cereus.target.evaluate(T1, T2)
    eta, J, si, parts = _parts(cereus.reference, cereus.change_of_variables.coordinates, ref, tgt, T1, T2)
    R0 = 4.0
    root = np.sqrt(1 + 4 * T1**2)[..., None, None]
    outer = lambda a, b: a[..., :, None] * b[..., None, :]  # noqa: E731
    g_up1, g_up2 = ref.g1 / R0**2, ref.g2
    for Zv in (0.0, 0.01, 0.02):
        paper = (2 / (np.pi * root) * outer(si.g1, g_up1) + (1 + Zv / R0) * outer(si.g1, g_up2)
                 - 2 / (np.pi * (Zv / R0 + 1) * root) * outer(si.g2, g_up1) + outer(si.g2, g_up2)
                 + outer(si.n, ref.n))
        np.testing.assert_allclose(deformation_F0(parts, Zv), paper, atol=1e-12)
        # Eq:QG with the exact Eq:GT2 and Eq:G1
        left = intermediate_growth(parts, Zv) @ deformation_F0(parts, Zv)
        np.testing.assert_allclose(left, rotation_Q(parts) @ growth_tensor(parts, Zv), atol=1e-12)


def test_G_exact_expands_to_G0_G1(cereus, tendril):
    for d in (cereus, tendril):
        T1, T2 = d.grid
        i, j = slice(3, None, 9), slice(5, None, 11)
        G_exact = d.G_exact
        np.testing.assert_allclose(G_exact(T1[i, j], T2[i, j], 0.0), d.G0[i, j], atol=1e-9)
        h = 1e-5
        slope = (G_exact(T1[i, j], T2[i, j], h) - G_exact(T1[i, j], T2[i, j], -h)) / (2 * h)
        np.testing.assert_allclose(slope, d.G1[i, j], atol=1e-6)


def test_tendril_numeric_map(tendril):
    d = tendril
    assert d.scheme == "general" and d.passed and d.change_of_variables.kind == "numeric"
    assert all(d.checks[k]["passed"] for k in CHECKS)
    assert max(d.checks["metric"]["order0"], d.checks["metric"]["order1"]) <= 1e-8
    assert d.checks["seam"]["passed"] and d.change_of_variables.periodic == (True, False)
    assert d.symbolic_general is None and d.G0_symbolic is None
    assert "seed line" in d.change_of_variables.normalisation
    assert np.all(np.diff(d.fields["eta2"][50, :]) > 0)  # eta2 increases along theta2 ...
    assert np.all(np.diff(d.fields["eta1"][:, 50]) > 0)  # ... and eta1 along theta1
    json.dumps(d.checks)


def test_cereus_numeric_equals_analytic(cereus):
    """Without the map the numeric eta differ from the paper's by constants; G is the same."""
    d = design(parse_case(without_map(example("cereus-forbesii-spiralis"))), grid=(41, 41))
    assert d.change_of_variables.kind == "numeric" and d.passed
    shift = np.arcsinh(np.pi) / np.pi
    np.testing.assert_allclose(d.fields["eta1"], cereus.fields["eta1"] - shift, atol=1e-9)
    np.testing.assert_allclose(d.fields["eta2"], cereus.fields["eta2"] + shift, atol=1e-9)
    np.testing.assert_allclose(d.G0, cereus.G0, atol=1e-8)
    np.testing.assert_allclose(d.G1, cereus.G1, atol=1e-8)


def test_identity_map_reproduces_special_case():
    """With eta = theta on a curvature-line net, Eq:GT2 reduces to Eq:GT1."""
    text = ('name = "cone"\n[domain]\ntheta1 = [0.0, "pi"]\ntheta2 = [0.0, 4.0]\n'
            '[reference]\nposition = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]\n'
            '[target]\nposition = ["(2 + theta2/4)*cos(theta1)", "(2 + theta2/4)*sin(theta1)", "theta2"]\n'
            '[shell]\nthickness = 0.02\n')
    special = design(parse_case(text), grid=(21, 21))
    general = design(parse_case(with_map(text, "theta1", "theta2")), grid=(21, 21))
    assert special.scheme == "special" and general.scheme == "general"
    np.testing.assert_allclose(general.G0, special.G0, atol=1e-12)
    np.testing.assert_allclose(general.G1, special.G1, atol=1e-12)


NOT_LINES = r"^c\.toml: change_of_variables\.eta{0}: the curves eta{0} = const are not lines of curvature"


@pytest.mark.parametrize("e1, e2, match", [
    ("asinh(theta1)/pi + theta2", "-asinh(2*theta1)/pi + theta2", NOT_LINES.format(1)),
    ("asinh(2*theta1)/pi + theta2", "theta2", NOT_LINES.format(2)),
    ("-asinh(2*theta1)/pi + theta2", "asinh(2*theta1)/pi + theta2", r"Jacobian .* is negative .*swap"),
    ("asinh(2*theta1)/pi + theta2", "2*asinh(2*theta1)/pi + 2*theta2", r"Jacobian .* vanishes"),
    ("sqrt(theta1 - 1)", "theta2", r"change_of_variables\.eta1: not a finite real number"),
    ("exp(exp(3*theta1))", "theta2", r"^c\.toml: change_of_variables\.eta1: not a finite real number"),
    ("1e300*(asinh(2*theta1)/pi + theta2)", "-asinh(2*theta1)/pi + theta2", r"^c\.toml: change_of_variables: "),
])
def test_wrong_analytic_map_is_rejected(e1, e2, match):
    case = parse_case(with_map(example("cereus-forbesii-spiralis"), e1, e2), source="c.toml")
    with pytest.raises(GrowshellError, match=match) as info:
        design(case, grid=(21, 21))
    assert "\n" not in str(info.value)


def _general_case(target, theta1=(0.0, 1.0), theta2=(0.5, 1.5)):
    return parse_case(
        f'name = "x"\n[domain]\ntheta1 = [{theta1[0]}, {theta1[1]}]\ntheta2 = [{theta2[0]}, {theta2[1]}]\n'
        '[reference]\nposition = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]\n'
        f"[target]\nposition = {json.dumps(target)}\n[shell]\nthickness = 0.02\n")


def test_sphere_target_is_umbilic():
    sphere = ["2*sin(theta2)*cos(theta1 + theta2)", "2*sin(theta2)*sin(theta1 + theta2)", "2*cos(theta2)"]
    case = _general_case(sphere)
    with pytest.raises(UmbilicPointError, match="target.position: every point is umbilic.*sphere"):
        design(case, grid=(11, 11))


def test_plane_target_is_umbilic():
    with pytest.raises(UmbilicPointError, match="plane"):
        design(_general_case(["theta1 + theta2/2", "theta2", "0"]), grid=(11, 11))


def test_curvature_lines_leaving_into_undefined_target():
    """Leaves of a helicoid-like target leave through theta2 = 0.5 where sqrt(theta2 - 0.45) ends."""
    target = ["2*theta1/pi*sin(pi*theta2)", "2*theta1/pi*cos(pi*theta2)", "theta2 + sqrt(theta2 - 0.45)/10"]
    case = _general_case(target, theta1=(0.0, np.pi), theta2=(0.5, 4.0))
    with pytest.raises(ChangeOfVariablesError, match="not a finite regular surface .*Omega_r\\* cannot be formed"):
        design(case, grid=(21, 21))


def test_ellipsoid_umbilic_in_domain():
    ellipsoid = ["3*sin(theta2)*cos(theta1 + theta2/2)", "2*sin(theta2)*sin(theta1 + theta2/2)", "cos(theta2)"]
    case = _general_case(ellipsoid, theta1=(-0.9, 0.9), theta2=(0.2, 1.2))
    with pytest.raises(UmbilicPointError, match="umbilic point in the domain near theta"):
        design(case, grid=(41, 41))


def test_tendril_is_designed_inside_out(tendril):
    # Eq:ParaTendril's normal x,1 x x,2 points into the tube, the cylinder's out of it: the
    # designed shell is the reference turned over, and the design says so
    assert tendril.checks["validity"]["inside_out_fraction"] == 1.0
    assert any("turned inside out" in w for w in tendril.checks["warnings"])


def test_tendril_with_reversed_orientation_is_not_inside_out():
    # the same tube with theta1 -> -theta1: the shell lies outside the tube, like the cylinder's
    text = as_printed(example("pumpkin-tendril")).replace('"sin(theta1)+theta2"', '"-sin(theta1)+theta2"')
    assert "-sin(theta1)+theta2" in text
    d = design(parse_case(text, source="flipped.toml"), grid=(41, 41))
    assert d.checks["validity"]["inside_out_fraction"] == 0.0
    assert not any("inside out" in w for w in d.checks.get("warnings", []))
