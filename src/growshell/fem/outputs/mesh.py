"""Files of a mesh simulation (names and columns are a contract):

- ``deformed_base.csv``: ``vertex,x,y,z``, the grown surface Z = 0 (the base, or the mid-surface
  with ``[shell] placement = "middle"``) in the mesh's vertex
  order, moved by the best rigid motion onto the target;
- ``simulation.json``: verdict, shape error, mesh, dofs, Newton iterations, timings;
- ``grown_base.vtu``: the grown base mesh with the target and the distance per vertex;
- ``growth.pvd`` + ``growth_NNNN.vtu``: the prisms through the growth (ParaView; VTK wedges);
- ``shape_error.png``: the distance to the target on the grown surface.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from growshell.geometry.prisms import prism_cells

__all__ = ["write_mesh_outputs", "write_vertex_csv", "VERTEX_COLUMNS"]

VERTEX_COLUMNS = ("vertex", "x", "y", "z")


def write_vertex_csv(path, positions) -> Path:
    path = Path(path)
    P = np.asarray(positions, float)
    table = np.column_stack([np.arange(len(P)), P])
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        np.savetxt(fh, table, fmt=["%d", "%.15g", "%.15g", "%.15g"], delimiter=",",
                   header=",".join(VERTEX_COLUMNS), comments="")
    return path


def _vtk_wedges(result) -> np.ndarray:
    """Prism cells in VTK's wedge order (first triangle clockwise seen from the second)."""
    d = result.design
    cells = prism_cells(d.reference.faces, d.reference.n_vertices, result.summary["mesh"]["layers"])
    return cells[:, [0, 2, 1, 3, 5, 4]]


def _pvd(result, directory: Path, picks: int = 8) -> list[str]:
    import meshio

    stages = result.stages
    idx = sorted(set(np.round(np.linspace(0, len(stages) - 1, min(picks, len(stages)))).astype(int)))
    cells = _vtk_wedges(result)
    R, t = result.rotation, result.translation
    entries, files = [], []
    for k, i in enumerate(idx):
        s, pts = stages[i]
        name = f"growth_{k:04d}.vtu"
        meshio.write(directory / name, meshio.Mesh(np.asarray(pts) @ R.T + t, [("wedge", cells)]),
                     binary=True, compression="zlib")
        entries.append(f'    <DataSet timestep="{s:.6g}" part="0" file="{name}"/>')
        files.append(name)
    (directory / "growth.pvd").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
        + "\n".join(entries) + "\n  </Collection>\n</VTKFile>\n", encoding="utf-8")
    return ["growth.pvd", *files]


def write_mesh_outputs(result, directory) -> list[str]:
    """Write every file of a mesh case's :class:`~growshell.fem.problem.Simulation` into ``directory``."""
    import meshio

    from growshell.io import write_json
    from growshell.plot.figures import save_figure
    from growshell.plot.simulation import shape_error_figure

    directory = Path(directory)
    d = result.design
    write_vertex_csv(directory / "deformed_base.csv", result.base_positions)
    meshio.write(directory / "grown_base.vtu",
                 meshio.Mesh(result.base_positions, [("triangle", d.reference.faces)],
                             point_data={"distance": result.distance, "target": d.target.vertices,
                                         "relative_distance": result.distance / d.target.diagonal}),
                 binary=True, compression="zlib")
    files = ["deformed_base.csv", "grown_base.vtu", "simulation.json", "shape_error.png"]
    files += _pvd(result, directory)
    save_figure(shape_error_figure(result), directory / "shape_error.png")
    write_json(directory / "simulation.json", {**result.summary, "files": sorted(files)})
    return files
