"""Growth exact in the thickness (``[design] thickness_order = "exact"``)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import sympy

import growshell as gs
from growshell.cli.main import main
from growshell.expressions import Z
from growshell.growth.design_files import GROWTH_Z_COLUMNS


def _case(name, thickness=None, extra='thickness_order = "exact"'):
    text = gs.bundled_examples()[name]
    if thickness is not None:
        text = text.replace("thickness = 0.02", f"thickness = {thickness}")
    return gs.parse_case(text + f"\n[design]\n{extra}\n", source=f"{name}.toml")


@pytest.mark.parametrize("name, kind", [("morning-glory", "symbolic"), ("trachea", "symbolic"),
                                        ("cereus-forbesii-spiralis", "numeric")])
def test_metric_identity_at_every_z(name, kind):
    """G^T G equals the target shell metric at Z = 0, h, 2h (and between) to round-off, on a
    shell thick enough (2h = 0.08) that the first-order design misses it at O(Z^2)."""
    design = gs.design(_case(name, 0.08, 'thickness_order = "exact"\nz_samples = 5'), grid=(31, 31))
    check = design.checks["metric_exact"]
    assert design.exact.kind == kind and check["passed"]
    assert set(check) >= {"Z=0", "Z=0.04", "Z=0.08"}
    assert max(v for k, v in check.items() if k.startswith("Z=")) < 1e-13
    # the first-order design's G0 + Z G1 misses the metric at 2h by O(Z^2)
    from growshell.growth.exact_thickness import metric_through_thickness

    first = metric_through_thickness(lambda t1, t2, z: design.G0 + z[..., None, None] * design.G1, design.reference,
                                     design.target, design.theta1, design.theta2, [0.08])
    assert first["0.08"] > 1e-6


@pytest.mark.parametrize("name", ["morning-glory", "cereus-forbesii-spiralis"])
def test_first_order_expansion_for_a_thickened_path_shell(name):
    """``ExactGrowth.first_order`` is ``G(0) + Z dG/dZ(0)`` (symbolic and numeric), and it is
    what a path shell c times thicker grows by: at c Z with c 2h |kappa| > 1 the exact root is
    that of a folded target shell (|1 - kappa c Z| instead of 1 - kappa c Z), far from it."""
    from growshell.fem.model.growth_field import GrowthField
    from growshell.fem.problem import GrowthProblem

    design = gs.design(_case(name, 0.08), grid=(21, 21))
    exact = design.exact
    T1, T2 = design.grid
    zero, d = 0 * T1, 1e-6
    slope = (exact.G(T1, T2, zero + d) - exact.G(T1, T2, zero - d)) / (2 * d)
    for Zv in (0.0, 0.08, 0.8):
        assert np.allclose(exact.first_order(T1, T2, zero + Zv), exact.G(T1, T2, zero) + Zv * slope, atol=1e-6)
    if name == "cereus-forbesii-spiralis":   # measured: 1.70 apart; det > 0 for the folded root, < 0 expanded
        folded, expanded = exact.G(T1, T2, zero + 0.8), exact.first_order(T1, T2, zero + 0.8)
        assert np.nanmax(np.abs(folded - expanded)) > 1.0
        assert np.nanmin(np.linalg.det(folded)) > 0 > np.nanmin(np.linalg.det(expanded))
    case = design.case
    problem = GrowthProblem(reference=case.reference, target=case.target,
                            domain=(tuple(case.domain.theta1), tuple(case.domain.theta2)), thickness=0.08,
                            growth_exact=exact.G, growth_thickened=exact.first_order)
    field = GrowthField.from_problem(problem)
    far = zero + 0.8                                      # c = 10: 2h c max|kappa| = 2.5 (Cereus), 0.8
    assert np.allclose(field.thickened(T1, T2, far), exact.first_order(T1, T2, far))
    assert np.allclose(field(T1, T2, zero + 0.04), exact.G(T1, T2, zero + 0.04))


def test_exact_growth_functions_expand_to_the_papers():
    """lambda_alpha(Z) is rational in Z and its Taylor expansion is Eq:GF1 / Eq:GF3."""
    design = gs.design(_case("morning-glory"), grid=(11, 11))
    exact, first = design.exact.functions, design.functions
    for alpha in ("1", "2"):
        lam = exact[f"lambda{alpha}(Z)"]
        series = sympy.series(lam, Z, 0, 2).removeO()
        target = getattr(first, f"lambda{alpha}_0") + Z * getattr(first, f"lambda{alpha}_1")
        for t2 in (0.3, 1.7, 3.1):
            values = {sympy.Symbol("theta2", real=True): t2}
            diff = (series - target).subs({s: t2 for s in series.free_symbols | target.free_symbols if s.name == "theta2"})
            assert abs(complex(sympy.N(diff.subs({Z: 0.01})))) < 1e-12, values
    # the Cartesian G(0) and dG/dZ(0) are the first-order design's
    T1, T2 = design.grid
    G = design.exact.G
    assert np.allclose(G(T1, T2, 0 * T1), design.G0, atol=1e-12)
    d = 1e-6
    assert np.allclose((G(T1, T2, 0 * T1 + d) - G(T1, T2, 0 * T1 - d)) / (2 * d), design.G1, atol=1e-6)


def test_growth_z_table_and_summary(tmp_path):
    case = tmp_path / "mg.toml"
    case.write_text(gs.bundled_examples()["morning-glory"] + '\n[design]\nthickness_order = "exact"\nz_samples = 4\n')
    assert main(["-q", "design", str(case), "--out", str(tmp_path / "d"), "--grid", "9", "7", "--no-figures"]) == 0
    with open(tmp_path / "d" / "growth_z.csv") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == GROWTH_Z_COLUMNS
    table = np.array(rows[1:], float)
    Zs = np.unique(table[:, 2])
    assert np.allclose(Zs, sorted({0.0, 0.02 / 3, 0.01, 2 * 0.02 / 3, 0.02}))  # 4 samples plus h
    assert table.shape == (9 * 7 * len(Zs), 12)
    growth = np.loadtxt(tmp_path / "d" / "growth.csv", delimiter=",", skiprows=1)
    at0 = table[table[:, 2] == 0.0]
    assert np.allclose(at0[:, 3:], growth[:, 2:11], atol=1e-12)  # growth.csv keeps G0
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert summary["thickness_order"] == "exact" and summary["exact_growth"] == "symbolic"
    assert "exact: lambda1(Z)" in summary["growth_functions"]
    assert "[design]" in (tmp_path / "d" / "case.toml").read_text()


@pytest.mark.parametrize("extra, message", [('thickness_order = "second"', "design.thickness_order: expected one of"),
                                            ("z_samples = 2", "design.z_samples: expected an integer in 3..1001"),
                                            ("layers = 2", "unknown key 'layers' in [design]")])
def test_design_table_errors(extra, message):
    with pytest.raises(gs.GrowshellError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _case("sweet-melon", extra=extra)


def test_exact_is_the_default():
    """Every bundled formula example designs exact in Z unless it says otherwise (the designs
    themselves: tests/test_thickness_default.py)."""
    assert all(gs.parse_case(text, name).thickness_order == "exact" for name, text in gs.bundled_examples().items())
