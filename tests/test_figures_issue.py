"""The figures' labels, colour bars, resolution and colour scales (issue item 8, "Figures")."""

from __future__ import annotations

import struct
import warnings
from types import SimpleNamespace

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def no_missing_glyphs():
    """Fail if a label (λ₁, log₁₀, −16, ...) needs a glyph the font lacks."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    assert not [w for w in caught if "Glyph" in str(w.message)]


def saddle_grid(n1=21, n2=17, bump=1e-3):
    """A target saddle on an (n1, n2) grid and a grown surface ``bump`` off it, both (n1 n2, 3)."""
    u, v = np.meshgrid(np.linspace(-1, 1, n1), np.linspace(-1, 1, n2), indexing="ij")
    target = np.stack([u, v, 0.3 * (u**2 - v**2)], axis=-1).reshape(-1, 3)
    grown = target.copy()
    grown[:, 2] += bump * (np.sin(3 * u) * np.cos(2 * v)).ravel()
    return grown, target


def grid_faces(n1, n2):
    idx = np.arange(n1 * n2).reshape(n1, n2)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])


def shape_error(grown, target):
    distance = np.linalg.norm(grown - target, axis=1)
    diagonal = float(np.linalg.norm(target.max(axis=0) - target.min(axis=0)))
    rms, mx = float(np.sqrt(np.mean(distance**2))) / diagonal, float(distance.max()) / diagonal
    return distance, SimpleNamespace(rms=rms, max=mx, bbox_diagonal=diagonal)


def mesh_design(n=13):
    """What ``growth_stretches.png`` reads of a MeshDesign: target mesh, per-face stretches, name."""
    _, target = saddle_grid(n, n)
    faces = grid_faces(n, n)
    centre = target[faces].mean(axis=1)
    stretches = {"lambda1": 1.0 + 0.2 * centre[:, 0] ** 2, "lambda2": 1.0 + 0.002 * centre[:, 1] ** 2}
    return SimpleNamespace(target=SimpleNamespace(vertices=target, faces=faces), case=SimpleNamespace(name="saddle"),
                           principal=lambda where: stretches)


def mesh_simulation(n=13):
    """What ``shape_error.png`` reads of a MeshSimulation."""
    grown, target = saddle_grid(n, n)
    faces = grid_faces(n, n)
    distance, err = shape_error(grown, target)
    design = SimpleNamespace(reference=SimpleNamespace(faces=faces), case=SimpleNamespace(name="saddle"),
                             target=SimpleNamespace(vertices=target, faces=faces, diagonal=err.bbox_diagonal))
    return SimpleNamespace(design=design, base_positions=grown, distance=distance, shape_error=err)


def grid_simulation(n1=21, n2=17):
    """What ``final_shape.png`` reads of a formula Simulation: a close fit (1e-3 of the size)."""
    grown, target = saddle_grid(n1, n2)
    distance, err = shape_error(grown, target)
    return SimpleNamespace(base_shape=(n1, n2), base_positions=grown, target_positions=target, distance=distance,
                           shape_error=err, summary={"shape_error": {"rms": err.rms, "max": err.max}})


def assert_3d_panels_readable(fig, expected_panels):
    """Every 3D panel has axes labelled x, y, z and a labelled colour bar clear of its z-axis ticks."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.name == "3d"]
    bars = [ax for ax in fig.axes if ax.name != "3d"]
    assert len(panels) == len(bars) == expected_panels
    for ax, bar in zip(panels, bars):
        assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x", "y", "z")
        assert bar.get_ylabel().strip()
        # mplot3d draws the z-axis tick labels and label outside the panel's box, to its right
        zaxis = ax.zaxis.get_tightbbox(renderer)
        assert zaxis.width > 0
        colour_bar = bar.get_window_extent(renderer)
        assert zaxis.x1 < colour_bar.x0, f"z-axis labels end at x = {zaxis.x1:.0f} px, the colour bar starts " \
                                         f"at {colour_bar.x0:.0f} px"


def test_growth_stretches_figure_labels_axes_and_colour_bars():
    from growshell.plot.figures import stretch_figure

    fig = stretch_figure(mesh_design())
    assert_3d_panels_readable(fig, 2)
    labels = [ax.get_ylabel() for ax in fig.axes if ax.name != "3d"]
    assert all("principal growth stretch" in label for label in labels)
    assert "λ₁" in labels[0] and "λ₂" in labels[1]


def test_shape_error_figure_labels_axes_and_keeps_the_colour_bar_off_the_z_ticks():
    from growshell.plot.simulation import shape_error_figure

    fig = shape_error_figure(mesh_simulation())
    assert_3d_panels_readable(fig, 1)
    assert "distance to the target" in [ax for ax in fig.axes if ax.name != "3d"][0].get_ylabel()


def test_mesh_figures_are_written_at_the_figures_resolution(tmp_path):
    from growshell.plot.figures import DPI, save_figure, stretch_figure
    from growshell.plot.simulation import shape_error_figure

    save_figure(stretch_figure(mesh_design()), tmp_path / "growth_stretches.png")
    save_figure(shape_error_figure(mesh_simulation()), tmp_path / "shape_error.png")
    assert png_size(tmp_path / "growth_stretches.png") == (11 * DPI, round(4.8 * DPI))
    assert png_size(tmp_path / "shape_error.png") == (7 * DPI, round(5.5 * DPI))


def png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def residual_field():
    """Round-off noise (1e-16 .. 1e-15) with exact zeros and near-zeros (a cancellation down to
    1e-33, as at sweet-melon's poles) at a few points and one real residual of 1e-12."""
    t1, t2 = np.linspace(0.0, np.pi, 41), np.linspace(0.0, 4.0, 41)
    rng = np.random.default_rng(1)
    r = 10.0 ** rng.uniform(-16, -15, (41, 41))
    r[0, 20] = r[40, 20] = 0.0
    r[20, 20] = 1e-33
    r[10, 30] = 1e-12
    return t1, t2, r


def test_check_residuals_clips_exact_zeros_at_round_off_and_says_so():
    from growshell.plot.figures import ROUND_OFF, check_residuals_figure

    t1, t2, r = residual_field()
    fig = check_residuals_figure(t1, t2, {"metric check residual": r})
    mesh = fig.axes[0].collections[0]
    # the exact zeros no longer stretch the scale to log10 of the smallest nonzero value, or -300
    assert mesh.norm.vmin == pytest.approx(np.log10(ROUND_OFF))
    assert mesh.norm.vmax == pytest.approx(-12.0)
    assert np.nanmin(mesh.get_array()) == pytest.approx(-16.0)
    label = fig.axes[1].get_ylabel()
    assert "1e-16" in label and "round-off" in label
    # a floor of one's own: below it is clipped, above it kept
    fig = check_residuals_figure(t1, t2, {"r": r}, floor=1e-14)
    assert fig.axes[0].collections[0].norm.vmin == pytest.approx(-14.0)
    with pytest.raises(ValueError, match="floor"):
        check_residuals_figure(t1, t2, {"r": r}, floor=0.0)


def test_check_residuals_png_is_sharp(tmp_path):
    from growshell.plot import plot_check_residuals
    from growshell.plot.figures import DPI, RESIDUAL_DPI, check_residuals_figure

    t1, t2, r = residual_field()
    out = plot_check_residuals(tmp_path / "check_residuals.png", t1, t2, {"metric check residual": r})
    width, height = check_residuals_figure(t1, t2, {"r": r}).get_size_inches()
    assert RESIDUAL_DPI > DPI
    assert png_size(out) == (round(width * RESIDUAL_DPI), round(height * RESIDUAL_DPI))
    # each grid point its own cell: noise is not smeared by Gouraud interpolation
    mesh = check_residuals_figure(t1, t2, {"r": r}).axes[0].collections[0]
    assert mesh.get_coordinates().shape[:2] == (len(t1) + 1, len(t2) + 1)  # cell corners, not the points


def test_final_shape_draws_the_target_as_a_wireframe_over_a_close_fit():
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    from growshell.plot.simulation import TARGET_WIRE_COLOUR, final_shape_figure

    result = grid_simulation()
    fig = final_shape_figure(result, title="saddle")
    ax = fig.axes[0]
    wires = [c for c in ax.collections if isinstance(c, Line3DCollection)]
    assert len(wires) == 1
    wire = wires[0]
    assert np.allclose(wire.get_color()[0][:3], (0.0, 0.0, 0.0)) and TARGET_WIRE_COLOUR == "black"
    # the wireframe lies on the target and is drawn after (over) the grown surface
    points = np.concatenate([np.asarray(seg) for seg in wire._segments3d])
    target = result.target_positions
    assert np.min(np.linalg.norm(points[:, None] - target[None], axis=-1), axis=1).max() < 1e-12
    surface = [c for c in ax.collections if c is not wire][0]
    assert wire.get_zorder() > surface.get_zorder() and not ax.computed_zorder
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("target" in t and "wireframe" in t for t in legend)
    assert "target (black wireframe)" in ax.get_title()


def test_final_shape_png_is_the_grown_surface_coloured_by_its_distance(tmp_path, saved_figures):
    from growshell.plot.simulation import plot_final_shape

    result = grid_simulation()
    out = plot_final_shape(tmp_path / "final_shape.png", result, title="saddle")
    fig = saved_figures["final_shape.png"]
    assert png_size(out) == tuple(round(inches * fig.dpi) for inches in fig.get_size_inches())
    (ax,) = [a for a in fig.axes if a.name == "3d"]
    assert ax.get_title().startswith("saddle\ngrown (colour) vs target (black wireframe): RMS ")
    (bar,) = [a for a in fig.axes if a.name != "3d"]
    # the colour scale: 0 to the largest distance, in units of the bounding-box diagonal
    assert bar.get_ylabel() == "distance to target / bbox diagonal"
    assert bar.get_ylim() == pytest.approx((0.0, result.distance.max() / result.shape_error.bbox_diagonal))
    # one facet per grid cell of the grown surface; equal scales on a box around grown and target
    n1, n2 = result.base_shape
    assert len(ax.collections[0].get_facecolor()) == (n1 - 1) * (n2 - 1)
    box = np.vstack([result.base_positions, result.target_positions])
    centre, half = 0.5 * (box.min(axis=0) + box.max(axis=0)), 0.5 * np.max(box.max(axis=0) - box.min(axis=0))
    for limits, c in zip((ax.get_xlim(), ax.get_ylim(), ax.get_zlim()), centre):
        assert limits == pytest.approx((c - half, c + half))
