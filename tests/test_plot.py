"""Tests of growshell.plot: what each figure function draws (axes, titles, labels, colour bars,
the data) on the matplotlib Figure it writes (the ``saved_figures`` fixture of conftest.py), and
that the file is that figure as a PNG image."""

from __future__ import annotations

import struct
import warnings

import numpy as np
import pytest
from matplotlib import colormaps
from matplotlib.colors import Normalize, to_hex

from growshell.plot import (
    plot_check_residuals,
    plot_growth_functions,
    plot_parameter_domains,
    plot_surfaces_3d,
)
from growshell.plot.figures import DPI, RESIDUAL_DPI

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path) -> tuple[int, int]:
    """Width and height of a PNG file, checking its signature and header chunk."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def assert_png_of(path, fig, dpi=DPI):
    """``path`` is a PNG image of ``fig`` (its size in inches at ``dpi``)."""
    assert png_size(path) == tuple(round(inches * dpi) for inches in fig.get_size_inches())


def figure_panels(fig):
    """The axes of ``fig`` that draw data, in order (colour bars left out)."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def colour_bars(fig):
    return [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]


def by_rows(colours):
    """RGBA rows (n, 4) in a fixed order: compares colours regardless of mplot3d's depth sorting."""
    colours = np.asarray(colours)
    return colours[np.lexsort(colours.T[::-1])]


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


def test_growth_functions_draw_each_field_on_its_own_colour_scale(tmp_path, grid, saved_figures):
    t1, t2, T1, T2 = grid
    fields = {"λ₁ at Z = 0": 1 + 0.1 * T1, "λ₂ at Z = 0": np.ones_like(T1),
              "λ₁ at Z = 2h": np.sin(T1) * T2, "λ₂ at Z = 2h": np.where(T2 > 1.5, np.nan, T2)}
    out = plot_growth_functions(tmp_path / "growth.png", t1, t2, fields, "Growth functions")
    assert out == tmp_path / "growth.png"
    fig = saved_figures["growth.png"]
    assert_png_of(out, fig)
    assert fig.get_suptitle() == "Growth functions"
    maps = figure_panels(fig)
    assert [ax.get_title() for ax in maps] == ["λ₁ at Z = 0", "λ₂ at Z = 0\n(constant 1)", "λ₁ at Z = 2h",
                                               "λ₂ at Z = 2h"]
    assert [ax.get_subplotspec().get_geometry() for ax in maps] == [(2, 2, k, k) for k in range(4)]
    assert len(colour_bars(fig)) == 4
    for ax, values in zip(maps, fields.values()):
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("θ¹", "θ²")
        (mesh,) = ax.collections
        assert mesh.colorbar is not None and mesh.colorbar.ax in colour_bars(fig)
        drawn = mesh.get_array()
        assert drawn.shape == values.shape
        np.testing.assert_array_equal(np.ma.getmaskarray(drawn), np.isnan(values))  # NaN left blank
        np.testing.assert_array_equal(drawn.compressed(), values[np.isfinite(values)])
        finite = values[np.isfinite(values)]
        if finite.min() < finite.max():
            assert (mesh.norm.vmin, mesh.norm.vmax) == (finite.min(), finite.max())
        else:  # a constant field: one mid-scale colour on a +-5 % scale
            assert (mesh.norm.vmin, mesh.norm.vmax) == pytest.approx((0.95, 1.05))
    # smooth (Gouraud) over the grid points; with a hole, cell by cell around them
    np.testing.assert_array_equal(maps[0].collections[0].get_coordinates(), np.stack([T1, T2], axis=-1))
    assert maps[3].collections[0].get_coordinates().shape == (len(t1) + 1, len(t2) + 1, 2)


def test_growth_functions_rejects_wrong_shape(tmp_path, grid):
    t1, t2, T1, _ = grid
    with pytest.raises(ValueError, match="shape"):
        plot_growth_functions(tmp_path / "g.png", t1, t2, {"f": T1.T}, "")


def test_surfaces_3d_draw_each_surface_with_its_net(tmp_path, grid, saved_figures):
    _, _, T1, T2 = grid
    plate = np.stack([T1, T2, np.zeros_like(T1)], axis=-1)
    surfaces = {"reference": plate, "cylinder": cylinder(T1, T2), "sphere patch": sphere_patch()}
    out = plot_surfaces_3d(tmp_path / "surfaces.png", surfaces, "Surfaces", net_lines=6,
                           color_by={"cylinder": T1 * T2}, color_label="λ₁")
    fig = saved_figures["surfaces.png"]
    assert_png_of(out, fig)
    assert fig.get_suptitle() == "Surfaces"
    views = figure_panels(fig)
    assert [(ax.name, ax.get_title()) for ax in views] == [("3d", name) for name in surfaces]
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["θ¹-curves", "θ²-curves"]
    for ax, points in zip(views, surfaces.values()):
        assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x", "y", "z")
        # six theta1-curves (blue, theta2 fixed, both ends included), then six theta2-curves (red)
        first, second = ax.lines[:6], ax.lines[6:]
        assert len(second) == 6 and {line.get_color() for line in first} == {"tab:blue"}
        assert {line.get_color() for line in second} == {"tab:red"}
        for line, curve in ((first[0], points[:, 0]), (first[-1], points[:, -1]),
                            (second[0], points[0, :]), (second[-1], points[-1, :])):
            np.testing.assert_array_equal(np.column_stack(line.get_data_3d()), curve)
    # equal scales: the plate's own ranges, its flat z padded to 2 % of its extent pi
    assert views[0].get_xlim() == pytest.approx((0.0, np.pi)) and views[0].get_ylim() == pytest.approx((0.0, 2.0))
    assert views[0].get_zlim() == pytest.approx((-0.01 * np.pi, 0.01 * np.pi))
    # only the cylinder is coloured by the field, with the one colour bar over the field's range
    (bar,) = colour_bars(fig)
    assert bar.get_ylabel() == "λ₁" and bar.get_ylim() == pytest.approx((0.0, 2 * np.pi))
    field = T1 * T2
    expected = colormaps["viridis"](Normalize(field.min(), field.max())(field[:-1, :-1])).reshape(-1, 4)
    np.testing.assert_allclose(by_rows(views[1].collections[0].get_facecolor()), by_rows(expected))
    assert len(np.unique(views[0].collections[0].get_facecolor()[:, :3].round(6), axis=0)) <= 2  # one shaded hue


def test_parameter_domains_draw_each_region_with_its_net_and_boundary(tmp_path, grid, saved_figures):
    _, _, T1, T2 = grid
    panel_data = {"Ω_r": (T1, T2), "Ω_r*": (T1 + 0.3 * np.sin(T2), T2 * np.cos(T1 / 4))}
    out = plot_parameter_domains(tmp_path / "domains.png", panel_data, [("θ¹", "θ²"), ("η¹", "η²")])
    fig = saved_figures["domains.png"]
    assert_png_of(out, fig)
    axes = figure_panels(fig)
    assert [(ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) for ax in axes] == [("Ω_r", "θ¹", "θ²"),
                                                                                  ("Ω_r*", "η¹", "η²")]
    for ax, (X, Y), names in zip(axes, panel_data.values(), (("θ¹", "θ²"), ("η¹", "η²"))):
        assert [t.get_text() for t in ax.get_legend().get_texts()] == [f"{names[0]}-curves", f"{names[1]}-curves"]
        colours = [line.get_color() for line in ax.lines]
        # every column of the 21 x 11 grid (11 < 16 net lines) in blue, 16 of its 21 rows in red
        assert (colours.count("tab:blue"), colours.count("tab:red"), colours.count("black")) == (11, 16, 1)
        boundary = np.column_stack(ax.lines[-1].get_data())
        expected = np.column_stack([np.concatenate([X[:, 0], X[-1, :], X[::-1, -1], X[0, ::-1]]),
                                    np.concatenate([Y[:, 0], Y[-1, :], Y[::-1, -1], Y[0, ::-1]])])
        np.testing.assert_array_equal(boundary, expected)
        (region,) = ax.patches  # the filled region, within the boundary's range
        np.testing.assert_allclose(region.get_path().vertices.min(axis=0), [X.min(), Y.min()])
        np.testing.assert_allclose(region.get_path().vertices.max(axis=0), [X.max(), Y.max()])
    out = plot_parameter_domains(tmp_path / "one.png", {"Ω_r": (T1, T2)}, {"Ω_r": ("θ¹", "θ²")})
    (ax,) = figure_panels(saved_figures["one.png"])
    assert (ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) == ("Ω_r", "θ¹", "θ²")
    assert_png_of(out, saved_figures["one.png"])


def test_check_residuals_draw_log_magnitudes_clipped_at_round_off(tmp_path, grid, saved_figures):
    t1, t2, T1, _ = grid
    rng = np.random.default_rng(0)
    residuals = {"metric": 1e-15 * rng.random(T1.shape), "C0": np.zeros_like(T1), "C1": 1e-9 * T1}
    out = plot_check_residuals(tmp_path / "residuals.png", t1, t2, residuals)
    fig = saved_figures["residuals.png"]
    assert_png_of(out, fig, RESIDUAL_DPI)
    maps = figure_panels(fig)
    assert [ax.get_title() for ax in maps] == [f"log₁₀|{name}|  (max {np.abs(r).max():.2e})"
                                               for name, r in residuals.items()]
    assert maps[2].get_title() == "log₁₀|C1|  (max 3.14e-09)"
    assert len(colour_bars(fig)) == 3 and all("round-off" in bar.get_ylabel() for bar in colour_bars(fig))
    for ax, r in zip(maps, residuals.values()):
        (mesh,) = ax.collections
        np.testing.assert_allclose(mesh.get_array(), np.log10(np.maximum(np.abs(r), 1e-16)))
        assert mesh.get_coordinates().shape == (len(t1) + 1, len(t2) + 1, 2)  # one cell per grid point
        assert mesh.norm.vmax - mesh.norm.vmin >= 1.0  # at least one decade
    # the exact zeros at the round-off floor, the linear C1 over its own decades
    assert np.all(maps[1].collections[0].get_array() == -16.0)
    assert maps[2].collections[0].norm.vmax == pytest.approx(np.log10(1e-9 * np.pi))


def test_change_of_variables_draws_the_eta_net_on_both_domains(tmp_path, saved_figures):
    from growshell.plot import plot_change_of_variables

    theta1, theta2 = np.linspace(0, 3, 21), np.linspace(0, 4, 17)
    T1, T2 = np.meshgrid(theta1, theta2, indexing="ij")
    eta1, eta2 = T1 + T2, T2 - 0.3 * T1
    path = plot_change_of_variables(tmp_path / "cv.png", theta1, theta2, eta1, eta2)
    fig = saved_figures["cv.png"]
    assert_png_of(path, fig)
    left, right = figure_panels(fig)
    assert (left.get_title(), left.get_xlabel(), left.get_ylabel()) == ("Ω_r with the η-net", "θ¹", "θ²")
    assert right.get_title().startswith("Ω_r* with the η-net") and (right.get_xlabel(), right.get_ylabel()) == (
        "η¹", "η²")
    for ax in (left, right):
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["η¹-curves", "η²-curves"]

    def levels(values):  # 16 levels strictly inside the range
        return np.linspace(values.min(), values.max(), 18)[1:-1]

    # left: the eta1-curves (eta2 = const) in blue, the eta2-curves (eta1 = const) in red, as level sets
    blue, red = left.collections
    np.testing.assert_allclose(blue.levels, levels(eta2))
    np.testing.assert_allclose(red.levels, levels(eta1))
    assert to_hex(blue.get_edgecolor()[0]) == to_hex("tab:blue") and to_hex(red.get_edgecolor()[0]) == to_hex("tab:red")
    # right: the same curves as axis-parallel lines across the region
    horizontal = [line for line in right.lines if line.get_color() == "tab:blue"]
    vertical = [line for line in right.lines if line.get_color() == "tab:red"]
    np.testing.assert_allclose([line.get_ydata()[0] for line in horizontal], levels(eta2))
    np.testing.assert_allclose([line.get_xdata()[0] for line in vertical], levels(eta1))
    assert all(list(line.get_xdata()) == [eta1.min(), eta1.max()] for line in horizontal)
    assert all(list(line.get_ydata()) == [eta2.min(), eta2.max()] for line in vertical)


@pytest.mark.parametrize("value, expected", [(2.5, (2.375, 2.625)), (-0.3129, (-0.328545, -0.297255)),
                                             (0.0, (-0.05, 0.05))])
def test_a_constant_field_gets_a_five_percent_colour_scale(value, expected):
    from growshell.plot.figures import _norm

    field = np.full((5, 4), value) * (1 + 1e-13 * np.arange(20).reshape(5, 4))  # round-off, not a variation
    norm = _norm(field)
    assert (norm.vmin, norm.vmax) == pytest.approx(expected)
    varying = _norm(np.linspace(1.0, 1.001, 20))  # a real variation keeps its own range
    assert (varying.vmin, varying.vmax) == pytest.approx((1.0, 1.001))


def test_design_growth_functions_png_shows_dimensionless_stretches(tmp_path, saved_figures):
    from growshell.case import parse_case
    from growshell.growth.design import design
    from growshell.growth.design_files import growth_stretch_panels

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
    fig = saved_figures["g.png"]
    drawn = {ax.get_title(): ax.collections[0].get_array() for ax in figure_panels(fig)}
    assert [title.split("\n")[0] for title in drawn] == list(panels)  # constant fields: their value added
    for values, (name, expected) in zip(drawn.values(), panels.items()):
        np.testing.assert_array_equal(values, expected)
    assert fig.get_suptitle() == "stretches"


def test_compensation_history_draws_the_shape_error_and_the_gradient_per_iteration(tmp_path, saved_figures):
    from growshell.plot.compensation import plot_compensation

    # as compensation.json: the last iteration's gradient is never computed (NaN)
    history = [{"iteration": k, "rms": 1e-2 / 10 ** k, "max": 3e-2 / 10 ** k, "gradient_norm": g}
               for k, g in enumerate([0.5, 0.02, float("nan")])]
    out = plot_compensation(tmp_path / "compensation.png", {"history": history, "tolerance": 1e-4,
                                                            "reason": "tolerance reached"}, title="strip")
    fig = saved_figures["compensation.png"]
    assert_png_of(out, fig)
    assert fig.get_suptitle() == "strip: growth compensation (tolerance reached)"
    error, gradient = figure_panels(fig)
    assert (error.get_xlabel(), error.get_ylabel()) == ("iteration", "shape error / bbox diagonal")
    assert (gradient.get_xlabel(), gradient.get_ylabel()) == ("iteration", "|J^T r|")
    assert error.get_yscale() == gradient.get_yscale() == "log"
    rms, mx, tolerance = error.lines
    assert [t.get_text() for t in error.get_legend().get_texts()] == ["RMS", "max", "tolerance"]
    np.testing.assert_array_equal(rms.get_xdata(), [0, 1, 2])
    np.testing.assert_array_equal(rms.get_ydata(), [h["rms"] for h in history])
    np.testing.assert_array_equal(mx.get_ydata(), [h["max"] for h in history])
    assert list(tolerance.get_ydata()) == [1e-4, 1e-4]
    (line,) = gradient.lines  # the finite gradient norms only
    np.testing.assert_array_equal(line.get_xdata(), [0, 1])
    np.testing.assert_array_equal(line.get_ydata(), [0.5, 0.02])


def test_growth_stage_surfaces_are_refined_without_bending_at_a_seam_or_an_edge():
    """The stages' base grids are refined by bicubic splines for the figure.  A corrugated tube
    closed in theta1 (r = 1 + 0.2 cos 2 pi z, its seam sampled twice) keeps its radius to 1 % of
    the corrugation's amplitude everywhere, at the seam and at the open edges too (cubic
    ``ndimage.zoom`` with ``mode="nearest"`` bent both by 8 %)."""
    from growshell.plot.simulation import _closed_in_first, _refined

    t, z = np.linspace(0, 2 * np.pi, 14), np.linspace(0, 1, 17)
    T, Z = np.meshgrid(t, z, indexing="ij")
    r = 1 + 0.2 * np.cos(2 * np.pi * Z)
    tube = np.stack([r * np.cos(T), r * np.sin(T), Z], -1)
    assert _closed_in_first(tube) and not _closed_in_first(tube[:-1])
    fine = _refined(tube, closed=True)
    assert fine.shape == (64, 64, 3)
    zz = np.linspace(0, 1, 64)
    deviation = np.abs(np.hypot(fine[..., 0], fine[..., 1]) - (1 + 0.2 * np.cos(2 * np.pi * zz))) / 0.2
    assert deviation.max() < 0.01
    np.testing.assert_allclose(fine[0], fine[-1], atol=1e-12)       # the seam stays closed
    values = _refined(np.cos(2 * np.pi * Z), closed=True)           # a field refined alike
    assert values.shape == (64, 64) and np.abs(values - np.cos(2 * np.pi * zz)).max() < 0.01
