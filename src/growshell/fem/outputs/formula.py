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
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from growshell.plot.simulation import final_shape_figure, plot_final_shape, plot_growth_stages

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
