"""Figures of a forward simulation, formula and mesh cases (Agg canvas, no pyplot).

- :func:`final_shape_figure` / :func:`plot_final_shape` (``final_shape.png`` of a formula
  case): the grown base surface coloured by the distance to the target, the target drawn
  over it as a black wireframe;
- :func:`plot_growth_stages` (``growth_stages.png``): the base surface through the growth,
  coloured by the von Mises stress (cf. the paper's Fig. 4);
- :func:`shape_error_figure` (``shape_error.png`` of a mesh case): the grown base mesh
  coloured per face by the distance to the target.

The functions read the simulation result they are given (the attributes each docstring
names) and import nothing of :mod:`growshell.fem`; figures are made as in
:mod:`growshell.plot.figures` (:func:`~growshell.plot.figures.new_figure`,
:func:`~growshell.plot.figures.save_figure`, at ``DPI``).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D

from growshell.plot.figures import mesh_field_panel, new_figure, save_figure

__all__ = ["final_shape_figure", "plot_final_shape", "plot_growth_stages", "shape_error_figure",
           "TARGET_WIRES", "TARGET_WIRE_COLOUR"]

#: About how many lines of each family the target's wireframe in ``final_shape.png`` has.
TARGET_WIRES = 16
TARGET_WIRE_COLOUR = "black"


def _equal_axes(ax, pts: np.ndarray) -> None:
    """A cube around the points ``(n, 3)``: equal scales on x, y and z."""
    lo = pts.min(axis=0)
    hi = pts.max(axis=0)
    c = 0.5 * (lo + hi)
    r = 0.5 * float(np.max(hi - lo)) or 1.0
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))


def final_shape_figure(result, title: str = ""):
    """The figure of ``final_shape.png``: the grown base surface coloured by distance/diagonal,
    the target drawn over it as a wireframe (visible however close the fit), with a legend.

    ``result`` is a formula-case simulation: ``base_shape (n1, n2)``, ``base_positions`` and
    ``target_positions`` ``(n1 n2, 3)``, ``distance (n1 n2,)``, ``shape_error.bbox_diagonal``
    and ``summary["shape_error"]`` (``rms``, ``max``).
    """
    n1, n2 = result.base_shape
    P = result.base_positions
    Q = result.target_positions
    err = result.distance / result.shape_error.bbox_diagonal
    fig = new_figure(7.5, 6.2, layout=None)
    # fixed drawing order (surface, then wireframe): mplot3d's depth sorting of whole
    # collections would hide the target behind (or inside) a well-fitting grown surface
    ax = fig.add_subplot(111, projection="3d", computed_zorder=False)
    Pg, Qg, Eg = P.reshape(n1, n2, 3), Q.reshape(n1, n2, 3), err.reshape(n1, n2)
    norm = Normalize(vmin=0.0, vmax=max(float(err.max()), 1e-16))
    cmap = colormaps["viridis"]
    cell = 0.25 * (Eg[:-1, :-1] + Eg[1:, :-1] + Eg[:-1, 1:] + Eg[1:, 1:])
    ax.plot_surface(Pg[..., 0], Pg[..., 1], Pg[..., 2], facecolors=cmap(norm(cell)), linewidth=0,
                    shade=False, rstride=1, cstride=1, zorder=1)
    ax.plot_wireframe(Qg[..., 0], Qg[..., 1], Qg[..., 2], rcount=min(n1, TARGET_WIRES), ccount=min(n2, TARGET_WIRES),
                      color=TARGET_WIRE_COLOUR, linewidth=0.6, alpha=0.8, zorder=2)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.7, pad=0.1,
                 label="distance to target / bbox diagonal")
    _equal_axes(ax, np.vstack([P, Q]))
    se = result.summary["shape_error"]
    ax.set_title((title + "\n" if title else "") +
                 f"grown (colour) vs target (black wireframe): RMS {se['rms']:.2e}, max {se['max']:.2e}", fontsize=9)
    grown = Line2D([], [], marker="s", ls="", markersize=8, color=cmap(0.6))
    target = Line2D([], [], color=TARGET_WIRE_COLOUR, lw=0.8)
    ax.legend([grown, target], ["grown base surface (colour: distance)", "target (black wireframe, drawn on top)"],
              loc="upper left", fontsize=8, framealpha=0.85)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    return fig


def plot_final_shape(path, result, title: str = "") -> Path:
    """Write :func:`final_shape_figure` of ``result`` to ``path``."""
    return save_figure(final_shape_figure(result, title), path)


def _pick_stages(stages, count: int) -> list[int]:
    """Indices of about ``count`` stages spread over s in [0, 1], the last one included
    (every stage when there are no more: from-target has the start and the final state)."""
    if len(stages) <= count:
        return list(range(len(stages)))
    svals = np.array([st["s"] for st in stages])
    picks = []
    for target in np.linspace(0.0, 1.0, count):
        k = len(stages) - 1 if target == 1.0 else \
            int(np.argmin(np.abs(svals - target) + 1e-9 * np.arange(len(svals))[::-1]))
        if k not in picks:
            picks.append(k)
    return picks


def _grid_triangles(m1: int, m2: int) -> np.ndarray:
    """Two triangles per cell of an (m1, m2) grid of points (C order), shape (2 (m1-1)(m2-1), 3)."""
    idx = np.arange(m1 * m2).reshape(m1, m2)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])


def _closed_in_first(points: np.ndarray) -> bool:
    """Whether a grid of points ``(m1, m2, 3)`` closes in its first direction (its first and
    last rows coincide: a shell closed in theta1, sampled with the seam twice)."""
    scale = float(np.nanmax(np.abs(points))) if np.any(np.isfinite(points)) else 0.0
    return points.shape[0] > 3 and bool(np.allclose(points[0], points[-1], rtol=0.0, atol=1e-9 * max(scale, 1e-300)))


def _refined(grid: np.ndarray, points: int = 64, closed: bool = False) -> np.ndarray:
    """An (m1, m2, ...) grid interpolated by bicubic splines to about ``points`` per direction
    (NaN entries taken as 0), for smooth figures.  ``closed``: the first direction closes
    (rows 0 and m1 - 1 the same), and the spline runs on across the seam, which it would
    otherwise bend (cubic ``ndimage.zoom`` with ``mode="nearest"`` bent a corrugated tube by
    8 % of its amplitude at the seam and at its open edges)."""
    from scipy.interpolate import RectBivariateSpline

    g = np.nan_to_num(np.asarray(grid, float), nan=0.0)
    m1, m2 = g.shape[:2]
    flat = g.reshape(m1, m2, -1)
    u, v = np.arange(m1, dtype=float), np.arange(m2, dtype=float)
    if closed:
        pad = min(3, m1 - 2)
        flat = np.concatenate([flat[m1 - 1 - pad:m1 - 1], flat, flat[1:1 + pad]])
        u = np.arange(-pad, m1 + pad, dtype=float)
    uu = np.linspace(0.0, m1 - 1.0, max(m1, points))
    vv = np.linspace(0.0, m2 - 1.0, max(m2, points))
    kx, ky = min(3, len(u) - 1), min(3, m2 - 1)
    out = np.stack([RectBivariateSpline(u, v, flat[:, :, c], kx=kx, ky=ky, s=0)(uu, vv)
                    for c in range(flat.shape[2])], axis=-1)
    return out.reshape(len(uu), len(vv), *g.shape[2:])


def _shaded_surface(ax, points, values, norm, cmap, light=(0.3, -0.5, 0.8)) -> None:
    """A smooth surface of triangles coloured by ``values`` (per point) and shaded by the angle
    between the face normal and the direction ``light`` (both sides lit alike)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    m1, m2 = values.shape
    tri = _grid_triangles(m1, m2)
    P = points.reshape(-1, 3)
    corners = P[tri]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(normal, axis=1)
    keep = length > 0
    lit = np.asarray(light, float) / np.linalg.norm(light)
    shade = 0.45 + 0.55 * np.abs(normal[keep] @ lit) / length[keep]
    face_value = np.nanmean(values.reshape(-1)[tri[keep]], axis=1)
    colour = np.asarray(cmap(norm(np.nan_to_num(face_value, nan=0.0))))
    colour[:, :3] *= shade[:, None]
    ax.add_collection3d(Poly3DCollection(corners[keep], facecolors=colour, edgecolors=colour, linewidths=0.3))


def plot_growth_stages(path, stages, rotation=None, translation=None, count: int = 4, title: str = "",
                       youngs_modulus: float = 1.0) -> Path:
    """Growth stages (base surfaces, positions moved by the rigid motion ``R x + t``) from one
    fixed camera, coloured by the von Mises stress in units of the Young's modulus ``E``,
    one colour scale and colour bar for all (cf. the paper's Fig. 4).

    ``stages``: one dict per recorded stage with ``s``, ``phase``, ``shape (m1, m2, m3)`` of
    its points, ``position (m1 m2 m3, 3)`` and ``von_mises (m1 m2 m3,)``; about ``count`` of
    them are drawn, spread over s, the last one included.
    """
    if not stages:
        raise ValueError("no growth stages recorded")
    R = np.eye(3) if rotation is None else np.asarray(rotation)
    t = np.zeros(3) if translation is None else np.asarray(translation)
    picks = _pick_stages(stages, count)
    surfaces = []
    for k in picks:
        st = stages[k]
        m1, m2, _ = st["shape"]
        pts = (st["position"] @ R.T + t).reshape(m1, m2, -1, 3)[:, :, 0]
        surfaces.append((pts, st["von_mises"].reshape(m1, m2, -1)[:, :, 0] / youngs_modulus))
    box = np.vstack([p.reshape(-1, 3) for p, _ in surfaces])
    values = np.concatenate([v.ravel() for _, v in surfaces])
    top = float(np.nanpercentile(values, 99)) if np.any(np.isfinite(values)) else 0.0
    norm = Normalize(vmin=0.0, vmax=max(top, 1e-12))
    cmap = colormaps["YlOrRd"]
    cols = min(len(picks), 2)
    rows = -(-len(picks) // cols)
    fig = new_figure(4.6 * cols + 1.2, 4.4 * rows + 0.6, layout=None)
    for n, (k, (pts, vm)) in enumerate(zip(picks, surfaces)):
        st = stages[k]
        ax = fig.add_subplot(rows, cols, n + 1, projection="3d")
        closed = _closed_in_first(pts)
        _shaded_surface(ax, _refined(pts, closed=closed), _refined(vm, closed=closed), norm, cmap)
        _equal_axes(ax, box)
        ax.set_box_aspect((1, 1, 1), zoom=1.35)
        ax.view_init(elev=22, azim=-58)
        ax.set_axis_off()
        label = {"final": " (final)", "target": " (start: target)"}.get(st["phase"], "")
        ax.set_title(f"s = {st['s']:.3f}{label}", fontsize=10)
    fig.subplots_adjust(left=0.0, right=0.86, bottom=0.02, top=0.9, wspace=0.0, hspace=0.05)
    cax = fig.add_axes([0.89, 0.15, 0.025, 0.65])
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax, label="von Mises stress / E")
    heading = (title + ": " if title else "") + "growth stages (base surface Z = 0)"
    fig.suptitle(textwrap.fill(heading, width=70), fontsize=11)
    return save_figure(fig, path)


def shape_error_figure(result):
    """The figure of ``shape_error.png``: the grown base surface coloured per face by the
    distance to the target over the bounding-box diagonal (axes x, y, z, a labelled colour bar).

    ``result`` is a mesh-case simulation: ``base_positions (nv, 3)``, ``distance (nv,)``,
    ``shape_error`` (``rms``, ``max``) and ``design`` (``reference.faces``, ``target.diagonal``,
    ``case.name``).
    """
    d = result.design
    P, F = result.base_positions, d.reference.faces
    values = result.distance[F].mean(axis=1) / d.target.diagonal
    fig = new_figure(7, 5.5, layout=None)
    fig.subplots_adjust(left=0.02, right=0.92, bottom=0.04, top=0.88)
    err = result.shape_error
    mesh_field_panel(fig, (1, 1, 1), P, F, values, colour_label="distance to the target / bbox diagonal",
                     cmap="magma", norm=Normalize(vmin=0.0, vmax=float(np.max(values)) or 1.0))
    fig.suptitle(f"{d.case.name}: grown base surface\nRMS {err.rms:.2e}, max {err.max:.2e} of the "
                 "bounding-box diagonal", fontsize=10)
    return fig
