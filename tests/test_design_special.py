"""The special case (Eq:GT1) against the paper's printed growth functions and identities."""

from __future__ import annotations

import functools
from importlib import resources

import numpy as np
import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st

from growshell.case import parse_case
from growshell.errors import DegenerateSurfaceError, GrowshellError, NotCurvatureLineNetError, ShellTooThickError
from growshell.expressions import THETA2 as t2
from growshell.growth import Z
from growshell.growth.design import design

pi, sqrt, sin, cos = sympy.pi, sympy.sqrt, sympy.sin, sympy.cos
R = sympy.Rational

#: The paper's printed growth functions lambda_alpha = lambda_alpha^(0) + Z lambda_alpha^(1)
#: (Eq:ExampleSphere to Eq:ExampleApple), for R0 = 4.
PAPER = {
    "sweet-melon": (8 * cos(R(9, 40) * pi * (t2 - 2)), R(9, 40) * pi * (Z + 4)),
    "morning-glory": (
        R(1, 2) * (t2 + 1) * (4 - 4 * (2 * t2 - 7) * Z / ((t2 + 1) * sqrt(4 * t2 * (t2 - 7) + 53)) - Z),
        sqrt(t2 * (t2 - 7) + R(53, 4)) - 4 * Z / (4 * t2 * (t2 - 7) + 53),
    ),
    "trachea": (
        -R(1, 20) * (Z - 4) * sin(2 * pi * t2) + 4
        + Z * (5 * sqrt(2) / sqrt(pi**2 * cos(4 * pi * t2) + pi**2 + 50) - 1),
        R(1, 5) * sqrt(2) * sqrt(pi**2 * cos(4 * pi * t2) + pi**2 + 50)
        + 20 * pi**2 * Z * sin(2 * pi * t2) / (pi**2 * cos(4 * pi * t2) + pi**2 + 50),
    ),
    "apple": (
        -3 * sqrt(2) * Z * cos(pi * t2 / 2) / sqrt(5 * cos(pi * t2) + 13) - 2 * (Z - 4) * cos(pi * t2 / 4) ** 2,
        pi * (sqrt(5 * cos(pi * t2) + 13) / sqrt(2) - 6 * Z / (5 * cos(pi * t2) + 13)),
    ),
}


def example(name: str) -> str:
    return (resources.files("growshell") / "examples" / f"{name}.toml").read_text()


#: the paper's first-order scheme: the property tests of G0, G1 need no exact growth (exact: the default)
FIRST_ORDER = '[design]\nthickness_order = "first"\n'


def case_text(reference, target, theta1=(0.0, "pi"), theta2=(0.0, 4.0), thickness=0.02, name="t"):
    fmt = lambda v: f'"{v}"' if isinstance(v, str) else repr(v)  # noqa: E731
    return (
        f'name = "{name}"\n[domain]\ntheta1 = [{fmt(theta1[0])}, {fmt(theta1[1])}]\n'
        f"theta2 = [{fmt(theta2[0])}, {fmt(theta2[1])}]\n"
        f"[reference]\nposition = {list(reference)!r}\n".replace("'", '"')
        + f"[target]\nposition = {list(target)!r}\n".replace("'", '"')
        + f"[shell]\nthickness = {thickness}\n"
    )


@pytest.fixture(scope="module", params=sorted(PAPER))
def paper_design(request):
    return request.param, design(parse_case(example(request.param), source=request.param), grid=(41, 41))


def test_growth_functions_equal_the_papers_exactly(paper_design):
    name, result = paper_design
    lambda1, lambda2 = PAPER[name]
    assert result.scheme == "special"
    assert sympy.simplify(result.functions.lambda1 - lambda1) == 0
    assert sympy.simplify(result.functions.lambda2 - lambda2) == 0


def test_checks_are_at_round_off(paper_design):
    name, result = paper_design
    checks = result.checks
    assert checks["metric"]["order0"] < 1e-12 and checks["metric"]["order1"] < 1e-10
    assert checks["stress_free"]["C0_minus_I"] < 1e-12 and checks["stress_free"]["C1"] < 1e-10
    assert result.passed


def test_numeric_growth_functions_match_the_printed_ones(paper_design):
    name, result = paper_design
    T1, T2 = result.grid
    for alpha, printed in zip(("1", "2"), PAPER[name]):
        f0 = sympy.lambdify((t2,), printed.subs(Z, 0), "numpy")(T2)
        f1 = sympy.lambdify((t2,), sympy.diff(printed, Z), "numpy")(T2)
        assert np.allclose(result.fields[f"lambda{alpha}_0"], f0, atol=1e-12)
        # the apple's lambda1_1 has a removable singularity at theta2 = 0, 2, 4 (limits)
        assert np.allclose(result.fields[f"lambda{alpha}_1"], f1, atol=1e-8)


def test_growth_tensor_is_the_identity_for_the_identity_target():
    text = case_text(["4*cos(theta1)", "4*sin(theta1)", "theta2"], ["4*cos(theta1)", "4*sin(theta1)", "theta2"])
    result = design(parse_case(text), grid=(9, 9))
    assert np.allclose(result.G0, np.eye(3), atol=1e-14) and np.allclose(result.G1, 0, atol=1e-14)


def test_plate_rolled_into_a_cylinder():
    """Plate -> cylinder of radius 2 with n_t pointing to the axis: L/E = +1/2.

    The shell lies inside the cylinder, so its theta1-fibres shrink through the
    thickness: lambda1 = 1 + Z (0 - 1/2) (Eq:GF3 with kappa1 = 0 for the plate).
    """
    text = case_text(["theta1", "theta2", "0"], ["2*sin(theta1/2)", "2*cos(theta1/2)", "theta2"],
                     theta1=(0.0, 3.0), theta2=(0.0, 1.0))
    result = design(parse_case(text), grid=(11, 5))
    f = result.functions
    # x,1 x x,2 = (-sin(t/2), -cos(t/2), 0) = -x/2: the normal points to the axis
    assert sympy.simplify(f.lambda1_0 - 1) == 0 and sympy.simplify(f.lambda2_0 - 1) == 0
    assert sympy.simplify(f.lambda1_1 + R(1, 2)) == 0 and f.lambda2_1 == 0
    assert result.checks["metric"]["order1"] < 1e-12


def test_non_curvature_line_reference_is_rejected():
    text = case_text(["4*cos(theta1)", "4*sin(theta1)", "theta2 + theta1"], ["theta1", "theta2", "0"])
    with pytest.raises(NotCurvatureLineNetError, match=r"reference.position: not an orthogonal net of curvature lines"):
        design(parse_case(text), grid=(9, 9))


def test_shell_too_thick_for_the_reference_curvature():
    # inward normal: kappa = +1/4, so 1 - Z/4 < 0 for 2h = 5
    text = case_text(["4*sin(theta1)", "4*cos(theta1)", "theta2"], ["4*sin(theta1)", "4*cos(theta1)", "theta2"],
                     thickness=5.0)
    with pytest.raises(ShellTooThickError, match=r"shell.thickness: 2h = 5 is too thick .* reference"):
        design(parse_case(text), grid=(9, 9))


def _rotation_from_quaternion(q):
    """The exact rational rotation matrix of the integer quaternion q = (w, x, y, z) (Cayley)."""
    w, x, y, z = (sympy.Integer(v) for v in q)
    n = w * w + x * x + y * y + z * z
    return sympy.Matrix([
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ]) / n


small = st.fractions(min_value=-1, max_value=1, max_denominator=4)


@settings(max_examples=2, deadline=None)
@given(a=st.fractions(2, 5, max_denominator=3), b=small, c=st.fractions(1, 2, max_denominator=3),
       d=st.fractions(1, 2, max_denominator=3))
def test_random_surfaces_of_revolution_match_eq_gfrevo(a, b, c, d):
    """u = a + b sin(c theta2), v = d theta2: Eq:GFRevo with R0 = 4, and the metric check."""
    u, v = f"({a} + ({b})*sin(({c})*theta2))", f"({d})*theta2"
    text = case_text(["4*cos(theta1)", "4*sin(theta1)", "theta2"],
                     [f"{u}*cos(theta1)", f"{u}*sin(theta1)", v], theta1=(0.0, 3.0), theta2=(0.0, 2.0))
    result = design(parse_case(text + FIRST_ORDER), grid=(7, 21))
    a, b, c, d = (float(x) for x in (a, b, c, d))
    T2 = result.grid[1]
    uu = a + b * np.sin(c * T2)
    du, ddu = b * c * np.cos(c * T2), -b * c * c * np.sin(c * T2)
    dv, ddv = d, 0.0
    speed2 = du**2 + dv**2
    assert np.allclose(result.fields["lambda1_0"], np.abs(uu), rtol=1e-12)
    assert np.allclose(result.fields["lambda2_0"], np.sqrt(speed2), rtol=1e-12)
    assert np.allclose(result.fields["lambda1_1"], -np.abs(uu) / 4 + dv / np.sqrt(speed2), atol=1e-11)
    assert np.allclose(result.fields["lambda2_1"], uu * (du * ddv - dv * ddu) / (np.abs(uu) * speed2), atol=1e-11)
    assert result.checks["metric"]["order0"] < 1e-12 and result.checks["metric"]["order1"] < 1e-10


TORUS = ["(3 + cos(theta2))*cos(theta1)", "(3 + cos(theta2))*sin(theta1)", "sin(theta2)"]
CYLINDER = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
MOTIONS = dict(q=st.tuples(*[st.integers(-2, 2)] * 4).filter(any), shift=st.tuples(*[st.integers(-3, 3)] * 3))


def _cylinder_to_torus(move_reference=None, move_target=None):
    """The design cylinder -> torus patch, with either surface moved by ``(Q, shift)``."""
    def moved(formulas, motion):
        if motion is None:
            return formulas
        Q, shift = motion
        return [" + ".join(f"({Q[i, j]})*({formulas[j]})" for j in range(3)) + f" + ({shift[i]})" for i in range(3)]

    text = case_text(moved(CYLINDER, move_reference), moved(TORUS, move_target), theta1=(0.0, 3.0), theta2=(0.0, 3.0))
    return design(parse_case(text + FIRST_ORDER), grid=(9, 9))


_unmoved = functools.lru_cache(maxsize=None)(_cylinder_to_torus)


def _assert_same_checks_and_stretches(d0, d1):
    assert d1.passed and d1.checks["metric"]["order1"] < 1e-9
    for key in ("principal_growth_stretch_min", "principal_growth_stretch_max"):
        assert d1.checks["validity"][key] == pytest.approx(d0.checks["validity"][key], rel=1e-12)


@settings(max_examples=1, deadline=None)
@given(**MOTIONS)
def test_rigid_motion_of_the_target_leaves_the_growth_tensor_unchanged(q, shift):
    d0, d1 = _unmoved(), _cylinder_to_torus(move_target=(_rotation_from_quaternion(q), shift))
    assert np.allclose(d0.G0, d1.G0, atol=1e-11) and np.allclose(d0.G1, d1.G1, atol=1e-10)
    _assert_same_checks_and_stretches(d0, d1)


@settings(max_examples=2, deadline=None)
@given(**MOTIONS)
def test_rigid_motion_of_the_reference_rotates_the_growth_tensor(q, shift):
    """Moving the reference by x -> Q x + c gives Q G Q^T: the same stretches, the metric check passing."""
    Q = _rotation_from_quaternion(q)
    d0, d1 = _unmoved(), _cylinder_to_torus(move_reference=(Q, shift))
    Qn = np.array(Q, dtype=float)
    np.testing.assert_allclose(d1.G0, Qn @ d0.G0 @ Qn.T, atol=1e-11)
    np.testing.assert_allclose(d1.G1, Qn @ d0.G1 @ Qn.T, atol=1e-10)
    _assert_same_checks_and_stretches(d0, d1)


# where a surface of revolution about the cylinder's axis has n = e_phi x t pointing towards the
# axis (its meridian runs against theta2's direction on the cylinder, z' < 0), the designed
# shell is the cylinder's turned over: the apple's outer halves, theta2 in [0, 1) and (3, 4]
EXPECTED_INSIDE_OUT = {"sweet-melon": None, "morning-glory": None, "trachea": 0.0, "apple": 0.5}


def test_inside_out_fraction_of_the_paper_examples(paper_design):
    name, result = paper_design
    fraction = result.checks["validity"]["inside_out_fraction"]
    expected = EXPECTED_INSIDE_OUT[name]
    warned = any("turned inside out" in w for w in result.checks.get("warnings", []))
    if expected is None:  # open in theta1 (Theta_0 = pi): no loops to compare
        assert fraction is None and not warned
    else:
        assert fraction == pytest.approx(expected, abs=0.03)
        # a designed growth history ([growth_path], the bundled apple's) turns the shell over
        # where the target needs it: no warning then
        assert warned == (expected > 0 and result.case.growth_path is None)


def test_the_apple_without_its_history_is_warned_that_it_turns_inside_out():
    text = example("apple").split("[growth_path]")[0]
    result = design(parse_case(text, source="apple.toml"), grid=(41, 41))
    assert result.checks["growth_history"]["blend"] == "singular"
    assert any("turned inside out" in w for w in result.checks["warnings"])


def test_inside_out_fraction_of_an_everted_cylinder():
    # the cylinder of radius 2 with theta1 reversed: the same surface, normal pointing inwards
    text = case_text(["4*cos(theta1)", "4*sin(theta1)", "theta2"], ["2*cos(theta1)", "-2*sin(theta1)", "theta2"],
                     theta1=(0.0, "2*pi"))
    result = design(parse_case(text, source="everted.toml"), grid=(41, 11))
    assert result.checks["validity"]["inside_out_fraction"] == 1.0
    assert any("reversing the target's orientation" in w for w in result.checks["warnings"])
    kept = design(parse_case(text.replace("-2*sin", "2*sin"), source="kept.toml"), grid=(41, 11))
    assert kept.checks["validity"]["inside_out_fraction"] == 0.0


def test_principal_growth_stretches_are_the_papers_lambda_over_the_reference_metric(paper_design):
    """Dimensionless stretches lambda_alpha / sqrt(E_r alpha) (cylinder R0 = 4: E_r = 16, G_r = 1)
    of the printed Eq:ExampleSphere to Eq:ExampleApple, away from the apple's pole."""
    name, result = paper_design
    T2 = result.grid[1]
    regular = ~np.isclose(T2, 2.0) if name == "apple" else np.ones(T2.shape, bool)
    validity = result.checks["validity"]
    for Zkey, Zvalue in (("Z=0", 0.0), ("Z=2h", 0.02)):
        stretches = [sympy.lambdify(t2, lam.subs(Z, Zvalue) / root)(T2) * np.ones(T2.shape)
                     for lam, root in zip(PAPER[name], (4, 1))]
        assert validity["principal_growth_stretch_min"][Zkey] == pytest.approx(
            min(float(np.min(s[regular])) for s in stretches), rel=1e-10)
        assert validity["principal_growth_stretch_max"][Zkey] == pytest.approx(
            max(float(np.max(s[regular])) for s in stretches), rel=1e-10)
    if name == "sweet-melon":  # the parallels at theta2 = 0, 4 shrink to 2 cos(9 pi/20) = 0.3129 (not 1.25)
        assert validity["principal_growth_stretch_min"]["Z=0"] == pytest.approx(2 * np.cos(9 * np.pi / 20), rel=1e-12)


def test_the_apples_pole_is_admitted_with_a_warning(paper_design, caplog):
    name, result = paper_design
    poles = [w for w in result.warnings if "pole" in w]
    if name != "apple":
        assert not poles
        return
    assert poles == ["target has a pole (a coordinate line collapsed to a point) at theta2 = 2; the growth "
                     "degenerates there (lambda = 0) and the checks skip it"]
    assert result.passed


def test_a_cone_apex_in_the_domain_is_one_error_line_naming_the_target_and_where():
    cone = ["theta2*cos(theta1)", "theta2*sin(theta1)", "theta2"]
    text = case_text(CYLINDER, cone, theta1=(0.0, "2*pi"), theta2=(0.0, 4.0))
    with pytest.raises(DegenerateSurfaceError, match=r"^cone.toml: target.position: singular point at theta2 = 0: "):
        design(parse_case(text, source="cone.toml"), grid=(21, 21))


def test_a_thick_shell_is_warned_about(caplog):
    radius2 = ["2*cos(theta1)", "2*sin(theta1)", "theta2"]
    first = '\n[design]\nthickness_order = "first"\n'
    thick = design(parse_case(case_text(radius2, radius2, thickness=3) + first), grid=(9, 9))
    expected = "shell.thickness: 2h max|kappa| = 1.5 for the reference at theta = ("
    assert thick.passed and [w[:len(expected)] for w in thick.warnings] == [expected]
    assert any(r.levelname == "WARNING" and expected in r.getMessage() for r in caplog.records)
    assert design(parse_case(case_text(radius2, radius2, thickness=3)), grid=(9, 9)).warnings == []  # exact
    thin = design(parse_case(case_text(radius2, radius2, thickness=0.19) + first), grid=(9, 9))
    assert thin.warnings == [] and thin.checks["validity"]["thickness_curvature_reference"] == pytest.approx(0.095)


@pytest.mark.parametrize("target, field", [
    (["exp(exp(theta1))*cos(theta1)", "4*sin(theta1)", "theta2"], "target.position"),
    (["1e300*cos(theta1)", "1e300*sin(theta1)", "1e300*theta2"], "target.position"),
    (["1e-300*cos(theta1)", "1e-300*sin(theta1)", "1e-300*theta2"], "target.position"),
    (["1", "2", "3"], "target.position"),
    (["theta1", "theta1", "theta1"], "target.position"),
    (["sqrt(theta2 - 2)*cos(theta1)", "sqrt(theta2 - 2)*sin(theta1)", "theta2"], "target.position"),
    (["log(theta1 - theta1)", "4*sin(theta1)", "theta2"], "target.position[0]"),
    (["asin(5)", "4*sin(theta1)", "theta2"], "target.position[0]"),
    (["1/0 + theta1", "4*sin(theta1)", "theta2"], "target.position[0]"),
])
def test_data_numpy_cannot_compute_with_is_one_error_line_naming_the_field(target, field):
    with pytest.raises(GrowshellError) as caught:
        design(parse_case(case_text(CYLINDER, target, theta1=(0.0, "2*pi")), source="c.toml"), grid=(9, 9))
    message = str(caught.value)
    assert message.startswith(f"c.toml: {field}: ") and "\n" not in message


def test_a_growth_tensor_that_overflows_names_the_target_and_where():
    from growshell.geometry import ParametricSurface
    from growshell.growth.validity import require_finite

    T1, T2 = np.meshgrid(np.linspace(0, 1, 3), np.linspace(0, 2, 5), indexing="ij")
    sample = ParametricSurface(tuple(sympy.sympify(c) for c in CYLINDER)).evaluate(T1, T2)
    G0, G1 = np.broadcast_to(np.eye(3), T1.shape + (3, 3)).copy(), np.zeros(T1.shape + (3, 3))
    regular = np.ones(T1.shape, bool)
    require_finite(G0, G1, sample, regular)
    G1[1, 3, 0, 0] = -np.inf  # as when lambda_alpha_1 overflows (acosh((4**pi)**cosh(theta2)) in a target)
    with pytest.raises(DegenerateSurfaceError, match=r"^target.position: the growth tensor is not a finite number "
                                                     r"at theta = \(0.5, 1.5\)"):
        require_finite(G0, G1, sample, regular)
    regular[1, 3] = False  # a pole: skipped
    require_finite(G0, G1, sample, regular)
