"""Matplotlib figures of growth designs (formula and mesh cases), written straight to image files.

Figures are built with :class:`matplotlib.figure.Figure` on an Agg canvas, never through
``pyplot``: nothing is registered with a GUI backend, no global backend is switched and
no figure outlives the ``plot_*`` function that writes it (a ``*_figure`` builder returns
its Figure to the caller), so the functions are safe headless, in threads and inside a
user's interactive session.  The file format follows the path's suffix (PNG
recommended); images are written at 150 dpi (``DPI``), the residual maps at 200 dpi
(``RESIDUAL_DPI``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FixedLocator, MaxNLocator

DPI = 150
RESIDUAL_DPI = 200  #: the residual maps show grid-point noise: drawn cell by cell, at a finer resolution
#: Magnitudes (relative residuals) below this are round-off: ``log10 |r|`` is clipped there, so that
#: exact zeros do not stretch the colour scale to -300 or -32.
ROUND_OFF = 1e-16
#: Colours of the theta1-curves (theta2 fixed) and theta2-curves (theta1 fixed).
NET_COLOURS = ("tab:blue", "tab:red")
THETA_LABELS = ("θ¹", "θ²")
SURFACE_COLOUR = "#c9d6ea"
_LIGHT = np.array([-0.35, -0.55, 0.76]) / np.linalg.norm([-0.35, -0.55, 0.76])  # towards the light


def new_figure(width: float, height: float, layout: str | None = "constrained") -> Figure:
    """A figure of ``width`` x ``height`` inches on its own Agg canvas (no pyplot)."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path, dpi: float = DPI) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) at ``dpi`` and release its artists."""
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    fig.clear()
    return path


def _panel_grid(count: int) -> tuple[int, int]:
    """Rows and columns of a near-square grid of ``count`` panels."""
    ncols = max(1, math.ceil(math.sqrt(count)))
    return math.ceil(count / ncols), ncols


CONSTANT = 1e-9  #: relative spread below which a field counts as constant
CONSTANT_SCALE = 0.05  #: half-width of the colour scale of a constant field, relative to its size


def _constant_value(finite: np.ndarray) -> float | None:
    """The value of a (numerically) constant field, else None."""
    lo, hi = float(finite.min()), float(finite.max())
    return 0.5 * (lo + hi) if hi - lo <= CONSTANT * max(abs(lo), abs(hi), 1e-300) else None


def _norm(values: np.ndarray, min_span: float = 0.0) -> Normalize:
    """A colour normalisation of the finite values.

    A constant field (spread below ``CONSTANT`` of its size) gets a scale of +-5 % of its
    value (+-0.05 around 0), so it shows as one mid-scale colour with readable ticks, not
    round-off noise; any range is widened to at least ``min_span``.
    """
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return Normalize(0.0, 1.0)
    lo, hi = float(finite.min()), float(finite.max())
    constant = _constant_value(finite)
    if constant is not None:
        pad = CONSTANT_SCALE * (abs(constant) if constant != 0 else 1.0)
        lo, hi = constant - pad, constant + pad
    if hi - lo < min_span:
        mid = (lo + hi) / 2
        lo, hi = mid - min_span / 2, mid + min_span / 2
    return Normalize(lo, hi)


def _net_indices(n: int, lines: int) -> np.ndarray:
    """About ``lines`` evenly spread indices into ``range(n)``, both ends included."""
    return np.unique(np.linspace(0, n - 1, max(2, min(lines, n))).round().astype(int))


def _net_legend(owner, labels: tuple[str, str], **kwargs) -> None:
    """Legend of the two net-line colours on an axes or a figure."""
    handles = [Line2D([], [], color=c, lw=1.2) for c in NET_COLOURS]
    owner.legend(handles, [f"{labels[0]}-curves", f"{labels[1]}-curves"], fontsize=8, framealpha=0.85,
                 **kwargs)


def _color_map(fig, ax, T1, T2, values, title, xlabel, ylabel, min_span=0.0, note_constant=True,
               smooth=True, colour_label=""):
    values = np.ma.masked_invalid(np.asarray(values, dtype=float))
    finite = values.compressed()
    constant = _constant_value(finite) if finite.size and note_constant else None
    if constant is not None:
        title = f"{title}\n(constant {constant:.6g})"
    shading = "gouraud" if smooth and not np.ma.is_masked(values) else "nearest"
    mesh = ax.pcolormesh(T1, T2, values, shading=shading, cmap="viridis", norm=_norm(values.filled(np.nan), min_span),
                         rasterized=True)
    fig.colorbar(mesh, ax=ax, label=colour_label)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)


def _check_field(name: str, value, shape) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name!r}: expected shape {shape}, got {arr.shape}")
    return arr


def _panel_figure(theta1, theta2, fields: Mapping[str, np.ndarray], what: str):
    """A figure for one colour-map panel per field over Omega_r: ``(fig, T1, T2, (nrows, ncols))``."""
    if not fields:
        raise ValueError(f"no {what} to plot")
    T1, T2 = np.meshgrid(np.asarray(theta1, dtype=float), np.asarray(theta2, dtype=float), indexing="ij")
    nrows, ncols = _panel_grid(len(fields))
    return new_figure(4.8 * ncols, 3.9 * nrows + 0.4), T1, T2, (nrows, ncols)


def _draw_panels(theta1, theta2, fields: Mapping[str, np.ndarray], title: str, what: str, draw) -> Figure:
    """One colour-map panel per field; ``draw(fig, ax, T1, T2, name, values)`` fills one."""
    fig, T1, T2, (nrows, ncols) = _panel_figure(theta1, theta2, fields, what)
    for k, (name, value) in enumerate(fields.items()):
        draw(fig, fig.add_subplot(nrows, ncols, k + 1), T1, T2, name, _check_field(name, value, T1.shape))
    if title:
        fig.suptitle(title)
    return fig


def _panels(path, theta1, theta2, fields: Mapping[str, np.ndarray], title: str, what: str, draw) -> Path:
    """:func:`_draw_panels` written to ``path``."""
    return save_figure(_draw_panels(theta1, theta2, fields, title, what, draw), path)


def plot_growth_functions(path, theta1, theta2, fields: Mapping[str, np.ndarray], title: str = "") -> Path:
    """Colour maps of scalar fields over the parameter domain Omega_r.

    Parameters
    ----------
    path : path-like
        Output image.
    theta1 : ndarray, shape (n1,)
    theta2 : ndarray, shape (n2,)
    fields : dict of str -> ndarray, shape (n1, n2)
        One panel per entry, titled with its key verbatim (e.g. ``"λ₁ at Z = 0"``), in a
        near-square grid (2 x 2 for four fields).  A constant field is drawn in one colour
        on a +-5 % scale, its value in the panel title.
    title : str
        Figure title (say what the fields are, e.g. their definition and units).

    Returns
    -------
    pathlib.Path
    """
    def draw(fig, ax, T1, T2, name, values):
        _color_map(fig, ax, T1, T2, values, name, *THETA_LABELS)

    return _panels(path, theta1, theta2, fields, title, "fields", draw)


def _axis_limits(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lower bounds, extents and flatness flags (3,) of a point cloud.

    Directions thinner than 2 % of the largest extent are padded to that and flagged.
    """
    finite = points.reshape(-1, 3)
    finite = finite[np.all(np.isfinite(finite), axis=1)]
    if finite.size == 0:
        return np.zeros(3), np.ones(3), np.zeros(3, dtype=bool)
    lo, hi = finite.min(axis=0), finite.max(axis=0)
    extent = hi - lo
    floor = 0.02 * extent.max() if extent.max() > 0 else 1.0
    flat = extent < floor
    pad = np.where(flat, (floor - extent) / 2, 0.0)
    return lo - pad, np.maximum(extent, floor), flat


def _box_3d(ax, points: np.ndarray, zoom: float = 0.9) -> None:
    """Equal scales on x, y and z (box aspect from the ranges of ``points`` (..., 3)), about four
    ticks per axis (one on a flat direction), axes labelled x, y, z."""
    lo, extent, flat = _axis_limits(np.asarray(points, dtype=float))
    for axis, setter, a in zip((ax.xaxis, ax.yaxis, ax.zaxis), (ax.set_xlim, ax.set_ylim, ax.set_zlim), range(3)):
        setter(lo[a], lo[a] + extent[a])
        axis.set_major_locator(FixedLocator([lo[a] + extent[a] / 2]) if flat[a] else MaxNLocator(4))
    ax.set_box_aspect(extent, zoom=zoom)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.tick_params(labelsize=7)


#: Gap between a 3D panel and its colour bar (fraction of the panel's width): room for the
#: z-axis tick labels and label, which mplot3d draws outside the panel's box.
COLOURBAR_PAD_3D = 0.14


def mesh_field_panel(fig: Figure, position, vertices: np.ndarray, faces: np.ndarray, face_values: np.ndarray,
                       colour_label: str, title: str = "", cmap: str = "viridis", norm: Normalize | None = None):
    """One 3D panel of a triangle mesh coloured per face, with a labelled colour bar.

    Parameters
    ----------
    fig : Figure
    position : tuple
        ``add_subplot`` arguments, e.g. ``(1, 2, 1)``.
    vertices : ndarray, shape (nv, 3)
    faces : ndarray of int, shape (nf, 3)
    face_values : ndarray, shape (nf,)
        The field, one value per face.
    colour_label : str
        Label of the colour bar: the quantity and its units.
    title : str
        Panel title.
    cmap, norm
        Colour map; colour scale (default: the range of ``face_values``, as in
        :func:`plot_growth_functions` for a constant field).

    Returns
    -------
    (Axes3D, Colorbar)

    Notes
    -----
    Equal scales on x, y and z, axes labelled; the colour bar sits clear of the z-axis tick
    labels (``COLOURBAR_PAD_3D``).
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    P = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=int)
    values = _check_field("face_values", face_values, (len(F),))
    mappable = ScalarMappable(norm=_norm(values) if norm is None else norm, cmap=cmap)
    ax = fig.add_subplot(*position, projection="3d")
    ax.add_collection3d(Poly3DCollection(P[F], facecolors=mappable.to_rgba(values), linewidths=0,
                                         antialiased=False))
    _box_3d(ax, P)
    if title:
        ax.set_title(title, fontsize=10)
    colourbar = fig.colorbar(mappable, ax=ax, shrink=0.6, pad=COLOURBAR_PAD_3D, label=colour_label)
    colourbar.ax.tick_params(labelsize=8)
    return ax, colourbar


#: The panels of ``growth_stretches.png``: key of ``MeshDesign.principal``, symbol, description.
STRETCH_PANELS = (("lambda1", "λ₁", "larger in-plane principal growth stretch"),
                  ("lambda2", "λ₂", "smaller in-plane principal growth stretch"))


def stretch_figure(design) -> Figure:
    """The figure of ``growth_stretches.png`` of a mesh design: the in-plane principal growth
    stretches at Z = 0, per face, on the target mesh (one 3D panel each, axes x, y, z, a
    labelled colour bar).

    ``design`` is a mesh design: ``principal("faces")`` (a dict with ``lambda1``, ``lambda2``,
    each (nf,)), ``target`` (``vertices (nv, 3)``, ``faces (nf, 3)``) and ``case.name``.
    """
    p = design.principal("faces")
    tgt = design.target
    fig = new_figure(11, 4.8, layout=None)
    fig.subplots_adjust(left=0.02, right=0.95, bottom=0.04, top=0.86, wspace=0.12)
    for k, (key, symbol, description) in enumerate(STRETCH_PANELS):
        mesh_field_panel(fig, (1, 2, k + 1), tgt.vertices, tgt.faces, p[key],
                         colour_label=f"principal growth stretch {symbol}\n(grown length / reference length)",
                         title=f"{symbol}: {description}")
    fig.suptitle(f"{design.case.name}: principal growth stretches at Z = 0 on the target (per face)", fontsize=11)
    return fig


def _two_sided_shading(points: np.ndarray, colour) -> np.ndarray:
    """RGBA colours (n1, n2, 4) of ``colour`` lit by ``|n . light|`` (both sides lit alike)."""
    d1 = np.gradient(points, axis=0)
    d2 = np.gradient(points, axis=1)
    normal = np.cross(d1, d2)
    length = np.linalg.norm(normal, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        cosine = np.abs(normal @ _LIGHT) / length[..., 0]
    brightness = 0.55 + 0.45 * np.nan_to_num(cosine, nan=1.0)
    rgba = np.empty(points.shape[:2] + (4,))
    rgba[..., :3] = np.asarray(to_rgba(colour)[:3]) * brightness[..., None]
    rgba[..., 3] = 1.0
    return rgba


def plot_surfaces_3d(path, surfaces: Mapping[str, np.ndarray], title: str = "", net_lines: int = 12,
                     color_by: Mapping[str, np.ndarray] | None = None, color_label: str = "") -> Path:
    """Side-by-side 3D views of surfaces with their coordinate nets.

    Parameters
    ----------
    path : path-like
        Output image.
    surfaces : dict of str -> ndarray, shape (n1, n2, 3)
        One 3D panel per surface, titled with its key; grids may differ between surfaces.
    title : str
        Figure title.
    net_lines : int
        About how many theta1-curves (``theta2`` fixed, blue) and theta2-curves
        (``theta1`` fixed, red) to draw on each surface.
    color_by : dict of str -> ndarray, shape (n1, n2), optional
        Keyed by surface name: colour that surface by the field (with a colour bar)
        instead of a plain shaded grey-blue.
    color_label : str
        Label of the colour bars.

    Returns
    -------
    pathlib.Path

    Notes
    -----
    Each panel has equal scales on x, y and z (box aspect from the data ranges).  Large
    grids are subsampled to at most 60 x 60 facets; net lines keep full resolution.
    """
    if not surfaces:
        raise ValueError("no surfaces to plot")
    color_by = dict(color_by or {})
    unknown = set(color_by) - set(surfaces)
    if unknown:
        raise ValueError(f"color_by names unknown surfaces: {sorted(unknown)}")
    count = len(surfaces)
    fig = new_figure(4.6 * count, 4.6, layout=None)
    fig.subplots_adjust(left=0.02, right=0.95, bottom=0.1, top=0.86, wspace=0.15)
    for k, (name, value) in enumerate(surfaces.items()):
        pts = np.asarray(value, dtype=float)
        if pts.ndim != 3 or pts.shape[2] != 3 or min(pts.shape[:2]) < 2:
            raise ValueError(f"surface {name!r}: expected shape (n1>=2, n2>=2, 3), got {pts.shape}")
        n1, n2 = pts.shape[:2]
        X, Y, Z = pts[..., 0], pts[..., 1], pts[..., 2]
        # Fixed drawing order (surface, then net): mplot3d's depth sorting would hide the net.
        ax = fig.add_subplot(1, count, k + 1, projection="3d", computed_zorder=False)
        style = dict(rcount=min(n1, 60), ccount=min(n2, 60), linewidth=0, antialiased=False, zorder=1)
        if name in color_by:
            field = _check_field(f"color_by[{name!r}]", color_by[name], (n1, n2))
            mappable = ScalarMappable(norm=_norm(field), cmap="viridis")
            ax.plot_surface(X, Y, Z, facecolors=mappable.to_rgba(field), shade=False, **style)
            fig.colorbar(mappable, ax=ax, shrink=0.55, pad=0.12, label=color_label)
        else:
            ax.plot_surface(X, Y, Z, facecolors=_two_sided_shading(pts, SURFACE_COLOUR), shade=False, **style)
        for j in _net_indices(n2, net_lines):
            ax.plot(X[:, j], Y[:, j], Z[:, j], color=NET_COLOURS[0], lw=0.7, zorder=2)
        for i in _net_indices(n1, net_lines):
            ax.plot(X[i, :], Y[i, :], Z[i, :], color=NET_COLOURS[1], lw=0.7, zorder=2)
        _box_3d(ax, pts)
        ax.set_title(name)
    _net_legend(fig, THETA_LABELS, loc="lower center", ncols=2)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def _draw_region(ax, X: np.ndarray, Y: np.ndarray, net_lines: int, colours, fill: str, lw: float):
    """Fill the region of the grid ``(X, Y)`` (n1, n2), draw its net and boundary; return the boundary."""
    bx = np.concatenate([X[:, 0], X[-1, :], X[::-1, -1], X[0, ::-1]])
    by = np.concatenate([Y[:, 0], Y[-1, :], Y[::-1, -1], Y[0, ::-1]])
    ax.fill(bx, by, color=fill, zorder=0)
    for j in _net_indices(X.shape[1], net_lines):
        ax.plot(X[:, j], Y[:, j], color=colours[0], lw=lw, zorder=1)
    for i in _net_indices(X.shape[0], net_lines):
        ax.plot(X[i, :], Y[i, :], color=colours[1], lw=lw, zorder=1)
    ax.plot(bx, by, color="black", lw=1.2, zorder=3)
    return bx, by


def plot_parameter_domains(path, panels: Mapping[str, tuple[np.ndarray, np.ndarray]],
                           labels: Mapping[str, tuple[str, str]] | Sequence[tuple[str, str]] | None = None,
                           net_lines: int = 16, title: str = "") -> Path:
    """2D plots of parameter regions with their coordinate nets.

    Parameters
    ----------
    path : path-like
        Output image.
    panels : dict of str -> (ndarray, ndarray), each shape (n1, n2)
        Per panel the horizontal and vertical coordinates ``(X, Y)`` of a grid, e.g.
        ``(Theta1, Theta2)`` for Omega_r or ``(eta1, eta2)`` for Omega_r*; the panel is
        titled with the key.
    labels : dict of str -> (str, str), or sequence of (str, str), optional
        Axis labels ``(xlabel, ylabel)`` per panel, keyed by panel name or in panel
        order, e.g. ``[("θ¹", "θ²"), ("η¹", "η²")]``.  Default ``("θ¹", "θ²")``.  They
        also name the net curves in the legend.
    net_lines : int
        About how many grid columns (``X[:, j]``, blue: first-coordinate curves) and rows
        (``X[i, :]``, red: second-coordinate curves) to draw; the boundary is black.
    title : str
        Figure title.

    Returns
    -------
    pathlib.Path
    """
    if not panels:
        raise ValueError("no panels to plot")
    names = list(panels)
    if labels is None:
        per_panel = [THETA_LABELS] * len(names)
    elif isinstance(labels, Mapping):
        per_panel = [tuple(labels.get(name, THETA_LABELS)) for name in names]
    else:
        per_panel = [tuple(pair) for pair in labels]
        if len(per_panel) != len(names):
            raise ValueError(f"{len(per_panel)} label pairs for {len(names)} panels")
    fig = new_figure(4.8 * len(names), 4.6)
    for k, (name, (xlab, ylab)) in enumerate(zip(names, per_panel)):
        X, Y = (np.asarray(a, dtype=float) for a in panels[name])
        if X.shape != Y.shape or X.ndim != 2 or min(X.shape) < 2:
            raise ValueError(f"panel {name!r}: X, Y must share a shape (n1>=2, n2>=2), got {X.shape}, {Y.shape}")
        ax = fig.add_subplot(1, len(names), k + 1)
        _draw_region(ax, X, Y, net_lines, NET_COLOURS, fill="0.93", lw=0.8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(name)
        ax.set_xlabel(xlab)
        ax.set_ylabel(ylab)
        _net_legend(ax, (xlab, ylab), loc="upper right")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def check_residuals_figure(theta1, theta2, residuals: Mapping[str, np.ndarray], title: str = "",
                           floor: float = ROUND_OFF) -> Figure:
    """The figure of :func:`plot_check_residuals` (same arguments less ``path``)."""
    if not floor > 0:
        raise ValueError(f"floor must be positive, got {floor!r}")
    clipped = f"{math.log10(floor):.3g}".replace("-", "−")
    note = f"log₁₀|r|\n(|r| < {floor:.0e}, round-off or 0, shown at {clipped})"

    def draw(fig, ax, T1, T2, name, values):
        mag = np.abs(values)
        with np.errstate(invalid="ignore", divide="ignore"):
            logmag = np.where(np.isfinite(mag), np.log10(np.maximum(mag, floor)), np.nan)
        peak = np.nanmax(np.where(np.isfinite(mag), mag, np.nan)) if np.isfinite(mag).any() else np.nan
        _color_map(fig, ax, T1, T2, logmag, f"log₁₀|{name}|  (max {peak:.2e})", *THETA_LABELS, min_span=1.0,
                   note_constant=False, smooth=False, colour_label=note)

    return _draw_panels(theta1, theta2, residuals, title, "residuals", draw)


def plot_check_residuals(path, theta1, theta2, residuals: Mapping[str, np.ndarray], title: str = "",
                         floor: float = ROUND_OFF) -> Path:
    """Colour maps of ``log10 |r|`` for (relative) residual fields over Omega_r.

    As :func:`plot_growth_functions`, with one panel per entry of ``residuals`` (each
    (n1, n2)) titled ``log₁₀|name|`` and the maximum of ``|r|``, each grid point drawn as
    its own cell (no smoothing of the noise) at ``RESIDUAL_DPI``.  Magnitudes below
    ``floor`` (round-off, default ``ROUND_OFF`` = 1e-16; exact zeros included) are shown at
    ``floor``, as the colour-bar label says, so the colour range is that of the real
    residuals; non-finite values are left blank.  Returns the path.
    """
    return save_figure(check_residuals_figure(theta1, theta2, residuals, title, floor), path, dpi=RESIDUAL_DPI)


def plot_change_of_variables(path, theta1, theta2, eta1: np.ndarray, eta2: np.ndarray,
                             net_lines: int = 16, title: str = "") -> Path:
    """Omega_r and Omega_r* with the eta-net (the target's curvature lines), cf. the paper's Figs. 3, 6, 7.

    Parameters
    ----------
    path : path-like
        Output image.
    theta1 : ndarray, shape (n1,)
    theta2 : ndarray, shape (n2,)
    eta1, eta2 : ndarray, shape (n1, n2)
        The change of variables ``eta(theta)`` on the grid.
    net_lines : int
        About how many lines of each family to draw.

    Notes
    -----
    Left, Omega_r: the faint theta-net and the eta-net as level curves, blue the
    eta1-curves (eta2 = const), red the eta2-curves (eta1 = const).  Right, Omega_r*: the
    image of the faint theta-net and the eta-net as axis-parallel lines clipped to the
    region.
    """
    from matplotlib.patches import Polygon

    T1, T2 = np.meshgrid(np.asarray(theta1, float), np.asarray(theta2, float), indexing="ij")
    eta1, eta2 = (np.asarray(a, dtype=float) for a in (eta1, eta2))
    if eta1.shape != T1.shape or eta2.shape != T1.shape:
        raise ValueError(f"eta1, eta2 must have shape {T1.shape}, got {eta1.shape}, {eta2.shape}")

    def levels(values):
        return np.linspace(values.min(), values.max(), net_lines + 2)[1:-1]

    fig = new_figure(9.6, 4.6)
    for k, (X, Y, labels) in enumerate(((T1, T2, THETA_LABELS), (eta1, eta2, ("η¹", "η²")))):
        ax = fig.add_subplot(1, 2, k + 1)
        bx, by = _draw_region(ax, X, Y, net_lines, ("0.75", "0.75"), fill="0.95", lw=0.5)
        if k == 0:
            ax.contour(T1, T2, eta2, levels=levels(eta2), colors=NET_COLOURS[0], linewidths=0.9, linestyles="solid")
            ax.contour(T1, T2, eta1, levels=levels(eta1), colors=NET_COLOURS[1], linewidths=0.9, linestyles="solid")
            ax.set_title("Ω_r with the η-net")
        else:
            clip = Polygon(np.column_stack([bx, by]), closed=True, transform=ax.transData, fill=False)
            for value in levels(eta2):
                line, = ax.plot([eta1.min(), eta1.max()], [value, value], color=NET_COLOURS[0], lw=0.9)
                line.set_clip_path(clip)
            for value in levels(eta1):
                line, = ax.plot([value, value], [eta2.min(), eta2.max()], color=NET_COLOURS[1], lw=0.9)
                line.set_clip_path(clip)
            ax.set_title("Ω_r* with the η-net (grey: image of the θ-net)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        _net_legend(ax, ("η¹", "η²"), loc="upper right")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)
