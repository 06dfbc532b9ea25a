"""Tests of growshell.plot: every figure function writes a real PNG image."""

from __future__ import annotations

import struct
import warnings

import numpy as np
import pytest

from growshell.plot import (
    plot_check_residuals,
    plot_growth_functions,
    plot_parameter_domains,
    plot_surfaces_3d,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path) -> tuple[int, int]:
    """Width and height of a PNG file, checking its signature and header chunk."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(autouse=True)
def no_missing_glyphs():
    """Fail if a label (θ¹, λ₁, η², ...) needs a glyph the font lacks."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    assert not [w for w in caught if "Glyph" in str(w.message)]


@pytest.fixture
def grid():
    t1 = np.linspace(0.0, np.pi, 21)
    t2 = np.linspace(0.0, 2.0, 11)
    T1, T2 = np.meshgrid(t1, t2, indexing="ij")
    return t1, t2, T1, T2


def cylinder(T1, T2):
    return np.stack([np.cos(T1), np.sin(T1), T2], axis=-1)


def sphere_patch(n1=15, n2=17):
    U, V = np.meshgrid(np.linspace(0.3, 1.2, n1), np.linspace(0.0, np.pi, n2), indexing="ij")
    return np.stack([np.sin(U) * np.cos(V), np.sin(U) * np.sin(V), np.cos(U)], axis=-1)


def test_growth_functions_png(tmp_path, grid):
    t1, t2, T1, T2 = grid
    fields = {"λ₁ at Z = 0": 1 + 0.1 * T1, "λ₂ at Z = 0": np.ones_like(T1),
              "λ₁ at Z = 2h": np.sin(T1) * T2, "λ₂ at Z = 2h": np.where(T2 > 1.5, np.nan, T2)}
    out = plot_growth_functions(tmp_path / "growth.png", t1, t2, fields, "Growth functions")
    assert out == tmp_path / "growth.png"
    width, height = png_size(out)
    assert width >= 1000 and height >= 800  # 2 x 2 panels at 150 dpi


def test_growth_functions_rejects_wrong_shape(tmp_path, grid):
    t1, t2, T1, _ = grid
    with pytest.raises(ValueError, match="shape"):
        plot_growth_functions(tmp_path / "g.png", t1, t2, {"f": T1.T}, "")


def test_surfaces_3d_png(tmp_path, grid):
    _, _, T1, T2 = grid
    plate = np.stack([T1, T2, np.zeros_like(T1)], axis=-1)
    surfaces = {"reference": plate, "cylinder": cylinder(T1, T2), "sphere patch": sphere_patch()}
    out = plot_surfaces_3d(tmp_path / "surfaces.png", surfaces, "Surfaces", net_lines=6,
                           color_by={"cylinder": T1 * T2}, color_label="λ₁")
    width, height = png_size(out)
    assert width == 3 * height and height >= 600  # three 4.6-inch panels at 150 dpi


def test_parameter_domains_png(tmp_path, grid):
    _, _, T1, T2 = grid
    panels = {"Ω_r": (T1, T2), "Ω_r*": (T1 + 0.3 * np.sin(T2), T2 * np.cos(T1 / 4))}
    out = plot_parameter_domains(tmp_path / "domains.png", panels, [("θ¹", "θ²"), ("η¹", "η²")])
    width, height = png_size(out)
    assert width > height > 300
    out = plot_parameter_domains(tmp_path / "one.png", {"Ω_r": (T1, T2)}, {"Ω_r": ("θ¹", "θ²")})
    assert png_size(out)[0] > 300


def test_check_residuals_png(tmp_path, grid):
    t1, t2, T1, _ = grid
    rng = np.random.default_rng(0)
    residuals = {"metric": 1e-15 * rng.random(T1.shape), "C0": np.zeros_like(T1), "C1": 1e-9 * T1}
    out = plot_check_residuals(tmp_path / "residuals.png", t1, t2, residuals)
    width, height = png_size(out)
    assert width >= 1000 and height >= 800


def test_change_of_variables_png(tmp_path):
    from growshell.plot import plot_change_of_variables

    theta1, theta2 = np.linspace(0, 3, 21), np.linspace(0, 4, 17)
    T1, T2 = np.meshgrid(theta1, theta2, indexing="ij")
    path = plot_change_of_variables(tmp_path / "cv.png", theta1, theta2, T1 + T2, T2 - 0.3 * T1)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


@pytest.mark.parametrize("value, expected", [(2.5, (2.375, 2.625)), (-0.3129, (-0.328545, -0.297255)),
                                             (0.0, (-0.05, 0.05))])
def test_a_constant_field_gets_a_five_percent_colour_scale(value, expected):
    from growshell.plot.figures import _norm

    field = np.full((5, 4), value) * (1 + 1e-13 * np.arange(20).reshape(5, 4))  # round-off, not a variation
    norm = _norm(field)
    assert (norm.vmin, norm.vmax) == pytest.approx(expected)
    varying = _norm(np.linspace(1.0, 1.001, 20))  # a real variation keeps its own range
    assert (varying.vmin, varying.vmax) == pytest.approx((1.0, 1.001))


def test_design_growth_functions_png_shows_dimensionless_stretches(tmp_path):
    from growshell.case import parse_case
    from growshell.growth.design import design
    from growshell.io.design_output import growth_stretch_panels

    text = ('name = "f"\n[domain]\ntheta1 = [0.0, "pi"]\ntheta2 = [0.0, 4.0]\n'
            '[reference]\nposition = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]\n'
            '[target]\nposition = ["(2 + theta2/4)*cos(theta1)", "(2 + theta2/4)*sin(theta1)", "theta2"]\n'
            '[shell]\nthickness = 0.02\n')
    result = design(parse_case(text), grid=(5, 9))
    panels = growth_stretch_panels(result)
    T2 = result.grid[1]
    # the parallel of radius 2 + theta2/4 from one of radius 4; the meridian sqrt(1 + 1/16)
    np.testing.assert_allclose(panels["λ₁/|g_r1| at Z = 0 (along θ¹)"], (2 + T2 / 4) / 4, rtol=1e-12)
    np.testing.assert_allclose(panels["λ₂/|g_r2| at Z = 0 (along θ²)"], np.sqrt(17 / 16), rtol=1e-12)
    assert len(panels) == 4
    # G is the growth tensor: the reference's metric coefficient G_r is not named in a title
    assert not [name for name in panels if "G_r" in name or "√" in name]
    plot_growth_functions(tmp_path / "g.png", result.theta1, result.theta2, panels, "stretches")
    assert png_size(tmp_path / "g.png")[0] >= 1000
