"""Files of a forward simulation: CSV, JSON, ParaView time series, PNG figures.

``write_outputs(result, directory)`` writes

- ``deformed_base.csv``: columns ``theta1,theta2,x,y,z``, one row per base-surface mesh node
  (Z = 0), the grown positions moved by the best rigid motion onto the target;
- ``simulation.json``: the summary: the verdict (``passed``: the final solve converged
  and the RMS shape error is within ``tolerance``), mesh, dofs, material, steps, Newton
  iterations, cut-backs, timings, final solve (``newton_correction`` against
  ``correction_tolerance``, ``gradient_norm``), shape error, energy, path;
- ``growth.pvd`` and ``growth_NNNN.vtu`` (meshio): the growth stages (volume of the shell, the
  positions moved by the same rigid motion) with the displacement, the growth tensor
  ``G_s``, the Cauchy stress, its von Mises value and ``det A``;
- ``final_shape.png`` (grown base surface coloured by the distance to the target, the target
  drawn over it as a black wireframe) and ``growth_stages.png``.

The caller provides the directory (:meth:`Simulation.save` writes into an atomic
temporary directory, see :func:`growshell.io.atomic_output_dir`).
"""

from __future__ import annotations

import logging
import textwrap
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["write_outputs", "write_base_csv", "write_pvd", "plot_final_shape", "final_shape_figure",
           "plot_growth_stages", "CSV_COLUMNS"]

log = logging.getLogger(__name__)

CSV_COLUMNS = ("theta1", "theta2", "x", "y", "z")


def write_base_csv(path, theta1, theta2, positions) -> Path:
    path = Path(path)
    data = np.column_stack([np.asarray(theta1, float), np.asarray(theta2, float), np.asarray(positions, float)])
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        for row in data:
            fh.write(",".join(f"{v:.15g}" for v in row) + "\n")
    return path


def _hex_cells(shape) -> np.ndarray:
    m1, m2, m3 = shape
    idx = np.arange(m1 * m2 * m3).reshape(shape)
    a = idx[:-1, :-1, :-1]
    b = idx[1:, :-1, :-1]
    c = idx[1:, 1:, :-1]
    d = idx[:-1, 1:, :-1]
    e = idx[:-1, :-1, 1:]
    f = idx[1:, :-1, 1:]
    g = idx[1:, 1:, 1:]
    h = idx[:-1, 1:, 1:]
    return np.stack([a, b, c, d, e, f, g, h], axis=-1).reshape(-1, 8)


def write_pvd(directory, stages, rotation=None, translation=None, basename: str = "growth") -> Path:
    """One ``.vtu`` per stage (written by meshio) and a ``.pvd`` collection (time = growth parameter s)."""
    import meshio

    directory = Path(directory)
    R = np.eye(3) if rotation is None else np.asarray(rotation)
    t = np.zeros(3) if translation is None else np.asarray(translation)
    entries = []
    for k, st in enumerate(stages):
        name = f"{basename}_{k:04d}.vtu"
        pts = st["position"] @ R.T + t
        cells = _hex_cells(st["shape"])
        data = {"displacement": st["displacement"], "reference_position": st["reference"],
                "theta1_theta2_Z": np.column_stack([st["theta1"], st["theta2"], st["Z"]]),
                "growth_tensor": st["growth"].reshape(-1, 9), "cauchy_stress": st["stress"].reshape(-1, 9),
                "von_mises_stress": st["von_mises"], "elastic_volume_ratio": st["elastic_stretch_det"]}
        meshio.write_points_cells(directory / name, pts, [("hexahedron", cells)],
                                  point_data={k: np.asarray(v, float) for k, v in data.items()}, file_format="vtu")
        entries.append((st["s"], name, st["phase"]))
    lines = ['<?xml version="1.0"?>\n', '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n',
             '  <Collection>\n']
    for k, (s, name, phase) in enumerate(entries):
        # a final re-solve at s = 1 gets a slightly later time so that both states are kept
        time = s + (1e-6 if phase == "final" and k and entries[k - 1][0] == s else 0.0)
        lines.append(f'    <DataSet timestep="{time:.9g}" group="" part="0" file={quoteattr(name)}/>\n')
    lines += ['  </Collection>\n', '</VTKFile>\n']
    path = directory / f"{basename}.pvd"
    path.write_text("".join(lines), encoding="utf-8")
    return path


def _figure(width, height):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _equal_axes(ax, pts):
    lo = pts.min(axis=0)
    hi = pts.max(axis=0)
    c = 0.5 * (lo + hi)
    r = 0.5 * float(np.max(hi - lo)) or 1.0
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    try:
        ax.set_box_aspect((1, 1, 1))
    except AttributeError:  # pragma: no cover - old matplotlib
        pass


#: About how many lines of each family the target's wireframe in ``final_shape.png`` has.
TARGET_WIRES = 16
TARGET_WIRE_COLOUR = "black"


def final_shape_figure(result, title: str = ""):
    """The figure of ``final_shape.png``: the grown base surface coloured by distance/diagonal,
    the target drawn over it as a wireframe (visible however close the fit), with a legend."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D

    n1, n2 = result.base_shape
    P = result.base_positions
    Q = result.target_positions
    err = result.distance / result.shape_error.bbox_diagonal
    fig = _figure(7.5, 6.2)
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
    final_shape_figure(result, title).savefig(path)
    return Path(path)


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


def _refined(grid: np.ndarray, points: int = 64) -> np.ndarray:
    """An (m1, m2, ...) grid interpolated by cubic splines to about ``points`` per direction
    (NaN entries taken as 0), for smooth figures."""
    from scipy.ndimage import zoom

    factors = [max(1.0, points / n) for n in grid.shape[:2]] + [1.0] * (grid.ndim - 2)
    return zoom(np.nan_to_num(grid, nan=0.0), factors, order=3, mode="nearest", grid_mode=False)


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
    one colour scale and colour bar for all (cf. the paper's Fig. 4)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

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
    fig = _figure(4.6 * cols + 1.2, 4.4 * rows + 0.6)
    for n, (k, (pts, vm)) in enumerate(zip(picks, surfaces)):
        st = stages[k]
        ax = fig.add_subplot(rows, cols, n + 1, projection="3d")
        _shaded_surface(ax, _refined(pts), _refined(vm), norm, cmap)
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
    fig.savefig(path)
    return Path(path)


def write_outputs(result, directory, title: str | None = None) -> dict:
    """Write all outputs of ``result`` into ``directory`` (which must exist)."""
    from growshell.io import write_json

    directory = Path(directory)
    title = result.summary.get("name", "") if title is None else title
    written = {}
    mask = result.node_mask
    written["csv"] = write_base_csv(directory / "deformed_base.csv", result.theta1[mask], result.theta2[mask],
                                    result.base_positions[mask])
    written["json"] = write_json(directory / "simulation.json", result.summary)
    if result.stages:
        written["pvd"] = write_pvd(directory, result.stages, result.rotation, result.translation)
        written["stages_png"] = plot_growth_stages(directory / "growth_stages.png", result.stages,
                                                   result.rotation, result.translation, title=title,
                                                   youngs_modulus=result.summary["material"]["youngs_modulus"])
    written["final_png"] = plot_final_shape(directory / "final_shape.png", result, title=title)
    return written
