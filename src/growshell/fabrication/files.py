"""The files of a fabrication: ``layers.csv``, the print paths, ``fabrication.json``,
``fabrication.png`` (written into a directory made by :meth:`Fabrication.save`).

- ``layers.csv``: one row per layer and point, the columns :func:`layer_columns`: ``face``
  (mesh) or ``theta1,theta2`` (formula), then ``layer,z_bottom,z_top,stretch_along,
  stretch_across,direction_x,direction_y,direction_z`` (layers numbered from 1, the bottom one
  first; the direction a unit vector in the reference tangent plane): the program made (the
  optimised one where it was optimised); ``layers_projected.csv`` beside it, the same columns,
  the projected program it started from;
- ``layer_K.path`` per layer (:func:`growshell.fabrication.paths.write_path_file`) and, for a
  flat reference, ``layer_K.svg``;
- ``fabrication.json``: the settings, the bounds, the shape errors (ideal design, projected and
  optimised program), the optimisation (iterations, why it stopped, where the bounds bind), the
  paths per layer, timings;
- ``fabrication.png``: per layer the direction field over the stretch along it.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from growshell.fabrication.paths import is_flat, path_svg, write_path_file
from growshell.fabrication.program import LayerProgram
from growshell.io.tables import write_json
from growshell.plot.figures import new_figure, save_figure

__all__ = ["layer_columns", "write_layers_csv", "read_layers_csv", "write_fabrication", "fabrication_figure",
           "LAYER_COLUMNS"]

#: The columns of ``layers.csv`` after the point's own (``face`` or ``theta1,theta2``).
LAYER_COLUMNS = ("layer", "z_bottom", "z_top", "stretch_along", "stretch_across", "direction_x", "direction_y",
                 "direction_z")


def layer_columns(program: LayerProgram) -> tuple[str, ...]:
    """The header of ``layers.csv``."""
    return (("face",) if program.kind == "mesh" else ("theta1", "theta2")) + LAYER_COLUMNS


def write_layers_csv(path, program: LayerProgram) -> Path:
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(layer_columns(program))
        where = ([program.where["face"]] if program.kind == "mesh"
                 else [program.where["theta1"], program.where["theta2"]])
        for k in range(program.layers):
            own = [np.asarray(w) for w in where]
            for p in range(program.n_points):
                head = [int(own[0][p])] if program.kind == "mesh" else [f"{own[0][p]:.12g}", f"{own[1][p]:.12g}"]
                d = program.direction[k, p]
                writer.writerow(head + [k + 1, f"{program.z_bottom[k]:.12g}", f"{program.z_top[k]:.12g}",
                                        f"{program.stretch_along[k, p]:.12g}", f"{program.stretch_across[k, p]:.12g}",
                                        f"{d[0]:.12g}", f"{d[1]:.12g}", f"{d[2]:.12g}"])
    return path


def read_layers_csv(path) -> tuple[tuple[str, ...], np.ndarray]:
    """``(header, rows (n, columns))`` of a ``layers.csv``."""
    with Path(path).open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    return tuple(rows[0]), np.array(rows[1:], float)


def _plane(program: LayerProgram):
    """2D coordinates of the points and a map of 3D tangent vectors into them: theta (formula),
    else the best-fit plane of the points (mesh)."""
    if program.kind == "formula":
        uv = np.stack([program.where["theta1"], program.where["theta2"]], axis=1)
        return uv, None
    centred = program.points - program.points.mean(axis=0)
    _, _, Vt = np.linalg.svd(centred, full_matrices=False)
    normal = np.abs(Vt[2]) if len(Vt) == 3 else np.zeros(3)
    if normal.max() > 0.99:          # a plane of two coordinate axes: those axes, in order
        axes = np.delete(np.eye(3), int(np.argmax(normal)), axis=0)
        return centred @ axes.T, axes
    return centred @ Vt[:2].T, Vt[:2]


def fabrication_figure(program: LayerProgram, path, title: str = "", jacobians=None) -> Path:
    """Per layer: the stretch along the direction (colour) and the direction field (segments).

    ``jacobians``: for a formula program ``(g1, g2)`` (P, 3) each, to draw the directions in theta."""
    L = program.layers
    cols = min(L, 4)
    rows = int(np.ceil(L / cols))
    fig = new_figure(3.2 * cols + 0.8, 3.0 * rows + 0.5)
    uv, axes2 = _plane(program)
    span = float(np.max(np.ptp(uv, axis=0))) or 1.0
    step = max(1, program.n_points // 600)
    lo, hi = float(program.stretch_along.min()), float(program.stretch_along.max())
    hi = hi if hi > lo else lo + 1e-9
    orthotropic = not np.allclose(program.stretch_along, program.stretch_across)
    for k in range(L):
        ax = fig.add_subplot(rows, cols, k + 1)
        d = program.direction[k]
        if axes2 is not None:
            d2 = d @ axes2.T
        elif jacobians is not None:
            g1, g2 = jacobians
            Gm = np.stack([g1, g2], axis=-1)
            d2 = np.einsum("pij,pj->pi", np.linalg.pinv(Gm), d)
        else:
            d2 = d[:, :2]
        d2 = d2 / np.maximum(np.linalg.norm(d2, axis=1, keepdims=True), 1e-300)
        sc = ax.scatter(uv[::step, 0], uv[::step, 1], c=program.stretch_along[k, ::step], s=6, vmin=lo, vmax=hi,
                        cmap="viridis")
        half = 0.02 * span * d2[::step]
        segments = np.stack([uv[::step] - half, uv[::step] + half], axis=1)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segments, colors="k", linewidths=0.6))
        ax.set_aspect("equal")
        across = program.stretch_across[k]
        ax.set_title(f"layer {k + 1}: Z in [{program.z_bottom[k]:.3g}, {program.z_top[k]:.3g}]"
                     + (f"\nacross d: {across.min():.3g} .. {across.max():.3g}" if orthotropic else ""), fontsize=8)
        ax.tick_params(labelsize=6)
    fig.colorbar(sc, ax=fig.axes, shrink=0.8 if rows > 1 else 0.9, label="stretch along d (segments: d)")
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path)


def write_fabrication(fabrication, directory) -> list[str]:
    """Every file of ``fabrication`` (a :class:`~growshell.fabrication.fabricate.Fabrication`) into
    ``directory``; returns their names."""
    directory = Path(directory)
    program = fabrication.program
    written = [write_layers_csv(directory / "layers.csv", program).name]
    projected = fabrication.projected
    if projected is not None and projected is not program:      # the program before its optimisation
        written.append(write_layers_csv(directory / "layers_projected.csv", projected).name)
    flat = is_flat(fabrication.surface["vertices"])
    for k, lines in enumerate(fabrication.paths):
        written.append(write_path_file(directory / f"layer_{k + 1}.path", lines).name)
        if flat:
            (directory / f"layer_{k + 1}.svg").write_text(path_svg(lines), encoding="utf-8")
            written.append(f"layer_{k + 1}.svg")
    write_json(directory / "fabrication.json", fabrication.summary)
    written.append("fabrication.json")
    written.append(fabrication_figure(program, directory / "fabrication.png", title=fabrication.case.name,
                                      jacobians=fabrication.surface.get("tangents")).name)
    for name, sim in (("verification", fabrication.verification), ("ideal", fabrication.ideal)):
        if sim is not None:
            (directory / name).mkdir()
            sim.sample.write(sim, directory / name)
            written.append(f"{name}/")
    return written
