"""Growth histories (``[growth_path]``, ``path = "blend"``): reading, checks, per-step design."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from growshell.case import parse_case
from growshell.errors import GrowshellError
from growshell.expressions import S
from growshell.geometry import ParametricSurface
from growshell.growth.history import StepGrowth, history_of
from growshell.growth.metric_design import metric_expansion, stretch_growth

CYLINDER = '["4*cos(theta1)", "4*sin(theta1)", "theta2"]'
APPLE_TARGET = '["8*cos(theta1)*cos(pi*theta2/4)**2", "8*sin(theta1)*cos(pi*theta2/4)**2", "-6*sin(pi*theta2/2)"]'
#: The apple's ellipse family of the issue: the cylinder as s -> 0 (sin(x)/s), Eq:ExampleApple at s = 1.
APPLE_PATH = ('["(4 - 4*s*cos(s*pi*(theta2-2)/2))*cos(theta1)", "(4 - 4*s*cos(s*pi*(theta2-2)/2))*sin(theta1)", '
              '"2*(1-s) + (1-s)*sin(s*pi*(theta2-2)/2)/(s*pi/2) + 6*s*sin(s*pi*(theta2-2)/2)"]')


def case_text(target: str, path: str | None = None, simulation: str = "", theta1: str = '"2*pi"') -> str:
    text = (f'name = "h"\n[domain]\ntheta1 = [0.0, {theta1}]\ntheta2 = [0.0, 4.0]\n'
            f'[reference]\nposition = {CYLINDER}\n[target]\nposition = {target}\n[shell]\nthickness = 0.02\n')
    if path is not None:
        text += f"[growth_path]\nposition = {path}\n"
    return text + (f"[simulation]\n{simulation}\n" if simulation else "")


def apple_case(**kw):
    return parse_case(case_text(APPLE_TARGET, APPLE_PATH, **kw), "apple.toml")


APPLE = apple_case()


# ------------------------------------------------------------------ the case file
def test_a_growth_path_selects_the_designed_path_unless_another_is_given():
    assert apple_case().simulation.path == "designed"
    assert apple_case(simulation='path = "compressible-start"').simulation.path == "compressible-start"
    assert parse_case(case_text(APPLE_TARGET), "a.toml").growth_path is None


def test_designed_without_a_growth_path_is_a_one_line_error():
    with pytest.raises(GrowshellError, match=r'^a\.toml: simulation\.path: "designed" needs a \[growth_path\]'):
        parse_case(case_text(APPLE_TARGET, simulation='path = "designed"'), "a.toml")


def test_growth_path_formulas_take_s_and_nothing_else():
    with pytest.raises(GrowshellError, match=r"growth_path\.position\[0\]"):
        parse_case(case_text(APPLE_TARGET, '["t*theta1", "0", "0"]'), "a.toml")


def test_the_case_file_written_from_the_fields_keeps_the_growth_path():
    from growshell.growth.design_files import case_toml

    case = replace(apple_case(), text="")
    assert parse_case(case_toml(case), case.source) == case


# ------------------------------------------------------------------ checks of the history
def test_the_bundled_tendril_history_everts_the_cylinder_into_the_printed_tube():
    """The printed tendril's n_t points into the tube: its history turns the cylinder inside out.
    x_0 is the cylinder turned by 90 degrees and moved by 2 e_x (a rigid motion), x_1 the target
    symbolically, and every sampled member regular and thin (1 - kappa Z > 0), with positive growth."""
    from growshell.api import load_example

    history = history_of(load_example("pumpkin-tendril"))
    checks = history.checks
    assert checks["start"]["max_misfit"] < 1e-12 and "rotation by 90 degrees" in checks["start"]["motion"]
    assert checks["end"]["equal"] == "symbolically"
    assert checks["min_regularity"] > 0.5 and checks["max_thickness_curvature"] < 0.1
    assert 0 < checks["principal_growth_stretch_min"] < 1 < checks["principal_growth_stretch_max"] < 10
    # half way the tube is turned over: its normal points to the other side of the theta1 loops
    T1, T2 = np.meshgrid(np.linspace(0, 2 * np.pi, 9), np.linspace(0, 8, 5), indexing="ij")
    ends = [history.family.sample(s, T1, T2) for s in (1e-6, 1.0)]
    sides = [np.sign(np.einsum("...i,...i->...", m.n, m.r - m.r[:-1].mean(axis=0, keepdims=True)))
             for m in ends]
    assert np.all(sides[0][:-1] > 0) and np.mean(sides[1][:-1] < 0) > 0.9


def test_the_bundled_cereus_history_unrolls_and_twists_the_half_cylinder_into_the_helicoid():
    """Circular arcs of curvature (1 - s)/4 turned about their first point: x_0 the half cylinder
    itself, x_1 the helicoid as the limit of the arcs (0/0 at s = 1), every member regular."""
    from growshell.api import load_example

    case = load_example("cereus-forbesii-spiralis")
    history = history_of(case)
    checks = history.checks
    assert checks["start"]["max_misfit"] < 1e-12 and checks["start"]["motion"] == "the identity"
    assert checks["end"]["equal"] == "symbolically" and not history.special
    assert checks["min_regularity"] > 0.8 and checks["max_thickness_curvature"] < 0.1
    assert 0.1 < checks["principal_growth_stretch_min"] < 1 < checks["principal_growth_stretch_max"] < 8
    T1, T2 = np.meshgrid(np.linspace(0, np.pi, 7), np.linspace(0, 4, 5), indexing="ij")
    end = history.family.sample(1.0, T1, T2)
    assert np.abs(end.r - ParametricSurface(case.target).evaluate(T1, T2).r).max() < 1e-14
    # just before the end the formula itself (the arcs nearly straight) is next to the helicoid
    assert np.abs(history.family.sample(1 - 1e-7, T1, T2).r - end.r).max() < 1e-5


def test_the_bundled_tendril_outside_history_bends_the_shrinking_tube_without_turning_it_over():
    from growshell.api import load_example

    history = history_of(load_example("pumpkin-tendril-outside"))
    checks = history.checks
    assert checks["start"]["max_misfit"] < 1e-12 and "rotation by 90 degrees" in checks["start"]["motion"]
    assert checks["end"]["equal"] == "symbolically"
    assert checks["min_regularity"] > 0.8 and checks["max_thickness_curvature"] < 0.03
    # the normal keeps pointing out of the tube: the same side of the theta1 loops at both ends
    T1, T2 = np.meshgrid(np.linspace(0, 2 * np.pi, 9), np.linspace(0, 8, 5), indexing="ij")
    for s in (1e-6, 0.5, 1.0):
        m = history.family.sample(s, T1, T2)
        side = np.sign(np.einsum("...i,...i->...", m.n, m.r - m.r[:-1].mean(axis=0, keepdims=True)))
        assert np.all(side[:-1] > 0), s


def test_the_apple_family_starts_at_the_cylinder_through_its_removable_singularity():
    history = history_of(apple_case())
    assert [str(c) for c in history.start] == ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
    assert history.motion.is_identity
    assert history.checks["end"]["equal"] == "symbolically"
    assert history.special  # surfaces of revolution in meridian coordinates: Eq:GT1 per step
    # sampled just above s = 0 the formulas agree with their limit
    T1, T2 = np.meshgrid(np.linspace(0, 6, 7), np.linspace(0, 4, 9), indexing="ij")
    near = history.family.sample(1e-7, T1, T2).r
    at = history.family.sample(0.0, T1, T2).r
    assert np.abs(near - at).max() < 1e-6


def test_the_rigid_motion_of_the_start_is_found_and_reported():
    # x_0 is the cylinder turned by 90 degrees about z and lifted by 1; x_1 the target
    path = '["-(1+s)*4*sin(theta1)", "(1+s)*4*cos(theta1)", "(1+s)*theta2 + 1 - s"]'
    target = '["-8*sin(theta1)", "8*cos(theta1)", "2*theta2"]'
    history = history_of(parse_case(case_text(target, path), "r.toml"))
    assert history.motion.angle_degrees == pytest.approx(90.0, abs=1e-9)
    assert np.allclose(history.motion.translation, [0, 0, 1], atol=1e-9)
    assert "rotation by 90 degrees" in history.motion.describe()
    aligned = ParametricSurface(tuple(c.subs(S, 0) for c in history.aligned_position))
    T1, T2 = np.meshgrid(np.linspace(0, 6, 5), np.linspace(0, 4, 5), indexing="ij")
    reference = ParametricSurface(history.start).evaluate(T1, T2).r  # x_0 ...
    assert not np.allclose(reference, aligned.evaluate(T1, T2).r)
    cylinder = np.stack([4 * np.cos(T1), 4 * np.sin(T1), T2], -1)
    assert np.abs(aligned.evaluate(T1, T2).r - cylinder).max() < 1e-9  # ... moved back onto the reference


def test_a_history_that_does_not_end_at_the_target_names_the_component_and_theta():
    path = APPLE_PATH.replace("6*s*sin", "5*s*sin")
    with pytest.raises(GrowshellError) as caught:
        history_of(parse_case(case_text(APPLE_TARGET, path), "a.toml"))
    message = str(caught.value)
    assert message.startswith("a.toml: growth_path.position[2]: at s = 1 the history differs from target.position[2]")
    assert "theta = (" in message and "\n" not in message


def test_a_history_that_does_not_start_at_the_reference_is_an_error():
    path = '["(5 + s)*cos(theta1)", "(5 + s)*sin(theta1)", "theta2"]'
    target = '["6*cos(theta1)", "6*sin(theta1)", "theta2"]'
    with pytest.raises(GrowshellError, match=r"growth_path\.position: at s = 0 the history is not the reference "
                                             r"up to a rigid motion"):
        history_of(parse_case(case_text(target, path), "a.toml"))


def test_a_history_without_a_limit_at_zero_is_an_error():
    path = '["4*cos(theta1)/s", "4*sin(theta1)", "theta2"]'
    with pytest.raises(GrowshellError, match=r"growth_path\.position\[0\]: no finite limit as s -> 0"):
        history_of(parse_case(case_text(APPLE_TARGET, path), "a.toml"))


#: The cylinder unrolled into a plane strip (y = 0) by circular arcs of curvature (1 - s)/4:
#: ``sin(k t)/k`` is 0/0 at s = 1, where the history ends at the strip (its limit).
UNROLL = ('["4 - 8*sin((1 - s)*theta1/2)**2/(1 - s)", "4*sin((1 - s)*theta1)/(1 - s)", "theta2"]')
STRIP = '["4", "4*theta1", "theta2"]'


def test_a_history_ending_in_a_removable_singularity_ends_at_its_limit():
    case = parse_case(case_text(STRIP, UNROLL, theta1='"pi"'), "a.toml")
    history = history_of(case)
    assert history.checks["end"] == {"equal": "symbolically"}
    T1, T2 = np.meshgrid(np.linspace(0, math.pi, 7), np.linspace(0, 4, 5), indexing="ij")
    end = history.family.sample(1.0, T1, T2)
    strip = ParametricSurface(case.target).evaluate(T1, T2)
    assert np.allclose(end.r, strip.r, atol=1e-14) and np.allclose(end.r11, 0.0, atol=1e-14)
    near = history.family.sample(1.0 - 1e-6, T1, T2)  # the formula itself just before the end
    assert np.allclose(near.r, strip.r, atol=1e-4)
    G = StepGrowth(history, case.reference, T1, T2, np.zeros_like(T1))(1.0)
    # unrolled isometrically: no growth of the base surface (Z = 0), det G = 1
    assert np.all(np.isfinite(G)) and np.allclose(np.linalg.det(G), 1.0, atol=1e-12)


def test_a_history_without_a_limit_at_one_is_an_error():
    path = '["4*cos(theta1)/(1 - s)", "4*sin(theta1)", "theta2"]'
    with pytest.raises(GrowshellError, match=r"growth_path\.position\[0\]: no finite limit as s -> 1 "
                                             r"\(the history must end at the target\)"):
        history_of(parse_case(case_text(APPLE_TARGET, path), "a.toml"))


def test_a_history_singular_at_some_s_names_that_s_and_theta():
    # the radius 4 (1 - 2 s) passes through zero at s = 1/2: the normal turns over there
    path = '["4*(1 - 2*s)*cos(theta1)", "4*(1 - 2*s)*sin(theta1)", "theta2"]'
    target = '["-4*cos(theta1)", "-4*sin(theta1)", "theta2"]'
    with pytest.raises(GrowshellError) as caught:
        history_of(parse_case(case_text(target, path), "a.toml"))
    message = str(caught.value)
    assert message.startswith("a.toml: growth_path.position: the member x_s at s = 0.5 is singular")
    assert "theta = (" in message and "\n" not in message


def test_the_straight_blend_of_the_apple_breaks_where_the_meridian_stops():
    """Zero meridian speed at s = 1/(1 + 3 pi) on theta2 = 0 (and 4)."""
    case = parse_case(case_text(APPLE_TARGET), "apple.toml")
    with pytest.raises(GrowshellError) as caught:
        history_of(case, "blend")
    message = str(caught.value)
    s = float(re.search(r"at s = ([0-9.]+)", message).group(1))
    assert s == pytest.approx(1 / (1 + 3 * math.pi), abs=1e-5)
    assert message.startswith('apple.toml: simulation.path = "blend": the member x_s')
    assert re.search(r"theta = \([0-9.e+-]+, (0|4)\)", message)


def test_a_regular_blend_is_offered():
    target = '["cos(theta1)*(20+sin(2*pi*theta2))/5", "sin(theta1)*(20+sin(2*pi*theta2))/5", "2*(2+theta2)"]'
    history = history_of(parse_case(case_text(target), "trachea.toml"), "blend")
    assert history.kind == "blend" and history.special and history.checks["min_regularity"] > 0.9


# ------------------------------------------------------------------ the growth of each step
def _points(n=200, seed=1):
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 4, n), rng.uniform(0, 0.02, n)


def test_uniform_growth_family_gives_the_uniform_stretch_at_every_step():
    """x_s = k s(theta), k = 1 + s (g - 1): the hoop stretch of Eq:GT1 is (4k + Z)/(4 + Z) to first
    order in Z, k(1 + Z (1/(4k) - 1/4)); the axial stretch k (straight generators); n -> n."""
    g = 1.5
    path = '["(1 + s/2)*4*cos(theta1)", "(1 + s/2)*4*sin(theta1)", "(1 + s/2)*theta2"]'
    target = '["6*cos(theta1)", "6*sin(theta1)", "1.5*theta2"]'
    case = parse_case(case_text(target, path), "u.toml")
    history = history_of(case)
    t1, t2, z = _points()
    growth = StepGrowth(history, case.reference, t1, t2, z)
    n = np.stack([np.cos(t1), np.sin(t1), np.zeros_like(t1)], -1)
    tangent = np.stack([-np.sin(t1), np.cos(t1), np.zeros_like(t1)], -1)
    axial = np.array([0.0, 0.0, 1.0])
    for s in (0.0, 0.25, 0.5, 1.0):
        k = 1 + s * (g - 1)
        hoop = k * (1 + z * (1 / (4 * k) - 1 / 4))
        expected = (hoop[:, None, None] * tangent[:, :, None] * tangent[:, None, :] + k * np.outer(axial, axial)
                    + n[:, :, None] * n[:, None, :])
        assert np.abs(growth(s) - expected).max() < 1e-12


def test_the_symbolic_eq_gt1_of_each_step_equals_the_stretch_design():
    case = apple_case()
    history = history_of(case)
    t1, t2, z = _points()
    t2 = np.where(np.abs(t2 - 2) < 0.05, 2.1, t2)  # away from the pole of s = 1
    symbolic = StepGrowth(history, case.reference, t1, t2, z)
    numeric = StepGrowth(replace(history, special=False), case.reference, t1, t2, z)
    for s in (0.05, 0.3, 0.7, 0.95):
        assert np.abs(symbolic(s) - numeric(s)).max() < 1e-11


def test_each_step_satisfies_the_metric_identity_to_first_order():
    """G_s^T G_s = C0 + Z C1 + O(Z^2), C the target shell metric of x_s (the built-in check)."""
    case = apple_case()
    history = history_of(case)
    t1, t2, _ = _points()
    reference = ParametricSurface(case.reference).evaluate(t1, t2)
    for s in (0.2, 0.6):
        C0, C1 = metric_expansion(reference, history.family.sample(s, t1, t2))
        for Zv in (1e-4, 2e-4):
            G = StepGrowth(history, case.reference, t1, t2, np.full_like(t1, Zv))(s)
            residual = np.swapaxes(G, -1, -2) @ G - (C0 + Zv * C1)
            assert np.abs(residual).max() < 50 * Zv ** 2


# ------------------------------------------------------------------ the stretch design
@pytest.mark.parametrize("name", ["sweet-melon", "morning-glory"])
def test_the_stretch_design_is_eq_gt1_on_curvature_line_nets(name):
    import growshell

    case = growshell.load_example(name)
    result = growshell.design(case, grid=(15, 15))
    T1, T2 = np.meshgrid(result.theta1, result.theta2, indexing="ij")
    U0, U1 = stretch_growth(ParametricSurface(case.reference).evaluate(T1, T2),
                            ParametricSurface(case.target).evaluate(T1, T2))
    assert np.abs(U0 - result.G0).max() < 1e-12 and np.abs(U1 - result.G1).max() < 1e-12


def test_the_stretch_design_has_the_metric_of_eq_gt2():
    import growshell

    case = growshell.load_example("cereus-forbesii-spiralis")
    result = growshell.design(case, grid=(15, 15))
    T1, T2 = np.meshgrid(result.theta1, result.theta2, indexing="ij")
    U0, U1 = stretch_growth(ParametricSurface(case.reference).evaluate(T1, T2),
                            ParametricSurface(case.target).evaluate(T1, T2))
    G0, G1 = result.G0, result.G1
    GT = np.swapaxes
    assert np.abs(GT(G0, -1, -2) @ G0 - U0 @ U0).max() < 1e-12
    assert np.abs(GT(G0, -1, -2) @ G1 + GT(G1, -1, -2) @ G0 - (U0 @ U1 + U1 @ U0)).max() < 1e-12
    assert np.abs(U0 - G0).max() > 0.1  # Eq:GT2 holds a rotation; the stretch has none


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=3, max_size=3), st.lists(st.floats(-5, 5), min_size=3, max_size=3))
def test_the_stretch_design_does_not_see_a_rigid_motion_of_the_target(axis, shift):
    """U0, U1 depend on the target's metric and curvature only: rigid-motion invariance."""
    import sympy

    w = np.asarray(axis)
    angle = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / (angle or 1.0)
    R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    case = APPLE
    moved = sympy.Matrix(R.tolist()) * sympy.Matrix(case.target) + sympy.Matrix(shift)
    t1, t2 = np.linspace(0.1, 6, 9), np.linspace(0.3, 1.7, 9)
    ref = ParametricSurface(case.reference).evaluate(t1, t2)
    a = stretch_growth(ref, ParametricSurface(case.target).evaluate(t1, t2))
    b = stretch_growth(ref, ParametricSurface(tuple(moved)).evaluate(t1, t2))
    assert np.abs(a[0] - b[0]).max() < 1e-9 and np.abs(a[1] - b[1]).max() < 1e-9
