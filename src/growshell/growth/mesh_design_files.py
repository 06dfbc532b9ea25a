"""Files of a mesh design (the names and columns are a contract with users' scripts).

- ``growth_faces.csv``: header ``face,G0_xx,G0_xy,G0_xz,G0_yx,...,G0_zz,G1_xx,...,G1_zz``, one
  row per face in the mesh's face order, ``G = G0 + Z G1`` at the face centroid (Cartesian;
  G maps reference vectors to grown ones, as in ``growth.csv``);
- ``growth_vertices.csv``: the same per vertex (``vertex,...``);
- ``growth_mesh.npz``: both meshes (``reference_vertices``, ``target_vertices``, ``faces``,
  ``reference_normals``, ``target_normals``), ``G0_faces``, ``G1_faces`` ``(nf, 3, 3)``,
  ``G0_vertices``, ``G1_vertices`` ``(nv, 3, 3)``, ``thickness`` and the principal stretches;
- ``reference.vtu``, ``target.vtu``: the meshes with ``G0``, ``G1`` (9 components), the
  in-plane principal growth stretches ``lambda1 >= lambda2`` and their directions
  ``direction1``, ``direction2`` (reference vectors), per face (cell data) and per vertex
  (point data);
- ``abaqus/prisms.inp``: the prism mesh (C3D6: nodes 1-3 on the bottom face, Z = 0 or -h, counter-clockwise
  seen along the normal, nodes 4-6 above them, ``layers`` through the thickness) and
  ``abaqus/growth_points.csv``: ``element,face,layer,point,Z,G_xx,...,G_zz``, G at the two
  through-thickness integration points of each C3D6 element (the face centroid at
  ``Z = layer middle -+ layer thickness / (2 sqrt 3)``);
- ``summary.json``, ``case.toml``, ``growth_stretches.png``
  (:func:`growshell.plot.figures.stretch_figure`).

:meth:`growshell.growth.mesh_design.MeshDesign.read` reads the directory back.
"""

from __future__ import annotations

import platform
from pathlib import Path

import numpy as np

from growshell import __version__
from growshell.geometry.prisms import prism_cells, prism_points
from growshell.io.tables import write_json

__all__ = ["write_mesh_design", "TENSOR_COLUMNS", "MESH_GROWTH_FILE"]

#: The file of a saved mesh design that :meth:`MeshDesign.read` reads back (both meshes, G0, G1).
MESH_GROWTH_FILE = "growth_mesh.npz"

_AXES = ("x", "y", "z")
TENSOR_COLUMNS = tuple(f"G{k}_{a}{b}" for k in (0, 1) for a in _AXES for b in _AXES)


def _write_table(path: Path, index_name: str, G0: np.ndarray, G1: np.ndarray) -> None:
    n = len(G0)
    table = np.hstack([np.arange(n)[:, None], G0.reshape(n, 9), G1.reshape(n, 9)])
    fmt = ["%d"] + ["%.17g"] * 18
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        np.savetxt(fh, table, fmt=fmt, delimiter=",", header=",".join((index_name,) + TENSOR_COLUMNS), comments="")


def _abaqus(design, directory: Path, layers: int) -> list[str]:
    import meshio

    ref, h2, bottom = design.reference, design.case.thickness, design.case.z_bottom
    folder = directory / "abaqus"
    folder.mkdir()
    points = prism_points(ref.vertices, ref.normals, h2, layers, bottom)
    cells = prism_cells(ref.faces, ref.n_vertices, layers)
    meshio.write(folder / "prisms.inp", meshio.Mesh(points, [("wedge", cells)]), file_format="abaqus")
    nf = ref.n_faces
    dz = h2 / layers
    rows = []
    for k in range(layers):
        for point, sign in ((1, -1.0), (2, 1.0)):
            Z = bottom + (k + 0.5) * dz + sign * dz / (2 * np.sqrt(3.0))
            G = design.G0_faces + Z * design.G1_faces
            rows.append(np.hstack([(k * nf + np.arange(nf) + 1)[:, None], np.arange(nf)[:, None],
                                   np.full((nf, 1), k), np.full((nf, 1), point), np.full((nf, 1), Z),
                                   G.reshape(nf, 9)]))
    table = np.concatenate(rows)
    order = np.lexsort((table[:, 3], table[:, 0]))
    header = "element,face,layer,point,Z," + ",".join(f"G_{a}{b}" for a in _AXES for b in _AXES)
    with open(folder / "growth_points.csv", "w", encoding="utf-8", newline="\n") as fh:
        np.savetxt(fh, table[order], fmt=["%d"] * 4 + ["%.17g"] * 10, delimiter=",", header=header, comments="")
    (folder / "README.txt").write_text(
        "growshell mesh design: Abaqus input\n"
        f"prisms.inp: {len(cells)} C3D6 elements ({layers} layer(s) of {nf} prisms, element = layer * {nf} + face + 1),\n"
        f"  nodes 1-3 on the bottom face Z = {bottom:g} counter-clockwise seen along the shell normal, nodes 4-6\n"
        "  above them (the meshes are the shell's " + ("base" if bottom == 0.0 else "mid-surface") + ").\n"
        "growth_points.csv: the growth tensor G (Cartesian, maps reference vectors to grown ones) at the two\n"
        "  through-thickness integration points of each element (its centroid, Z = layer middle -+ layer\n"
        "  thickness / (2 sqrt 3)); point 1 is the lower one. Units of Z: those of the mesh.\n", encoding="utf-8")
    return ["abaqus/prisms.inp", "abaqus/growth_points.csv", "abaqus/README.txt"]


def _vtu(design, directory: Path) -> list[str]:
    import meshio

    faces_p, verts_p = design.principal("faces"), design.principal("vertices")
    nf, nv = design.reference.n_faces, design.reference.n_vertices
    cell = {"G0": design.G0_faces.reshape(nf, 9), "G1": design.G1_faces.reshape(nf, 9),
            **{k: v for k, v in faces_p.items() if k != "lambda3"}}
    point = {"G0": design.G0_vertices.reshape(nv, 9), "G1": design.G1_vertices.reshape(nv, 9),
             **{k: v for k, v in verts_p.items() if k != "lambda3"}}
    out = []
    for name, mesh in (("reference", design.reference), ("target", design.target)):
        m = meshio.Mesh(mesh.vertices, [("triangle", mesh.faces)], point_data={**point, "normal": mesh.normals},
                        cell_data={k: [v] for k, v in cell.items()})
        meshio.write(directory / f"{name}.vtu", m, binary=True, compression="zlib")
        out.append(f"{name}.vtu")
    return out


def mesh_design_summary(design, files: list[str]) -> dict:
    case, ref = design.case, design.reference
    return {
        "growshell_version": __version__, "python": platform.python_version(), "case": case.name,
        "source": str(case.source), "scheme": "mesh",
        "equation": "G = U0 + Z U1, U0^2 = C0, U0 U1 + U1 U0 = C1 (Eq:CA0, Eq:CA1; Eq:GT1 on curvature-line nets)",
        "reference_kind": case.reference_kind, "reference_mesh": case.reference_mesh, "flatten": case.flatten,
        "target_mesh": case.target_mesh, "vertices": int(ref.n_vertices), "faces": int(ref.n_faces),
        "thickness": float(case.thickness),
        "placement": case.placement,
        "z_interval": [case.z_bottom, case.z_bottom + float(case.thickness)],
        "bbox_diagonal": {"reference": ref.diagonal, "target": design.target.diagonal},
        "checks": {k: v for k, v in design.checks.items() if k != "warnings"},
        "warnings": design.warnings, "passed": design.passed,
        "timings_s": {k: round(float(v), 6) for k, v in design.timings.items()}, "files": sorted(files),
    }


def write_mesh_design(design, directory: Path, figures: bool = True) -> dict:
    """Write every file of a :class:`~growshell.growth.mesh_design.MeshDesign` into ``directory``."""
    from growshell.growth.design_files import case_text

    directory = Path(directory)
    (directory / "case.toml").write_text(case_text(design.case), encoding="utf-8")
    _write_table(directory / "growth_faces.csv", "face", design.G0_faces, design.G1_faces)
    _write_table(directory / "growth_vertices.csv", "vertex", design.G0_vertices, design.G1_vertices)
    ref, tgt = design.reference, design.target
    principal = design.principal("faces")
    with open(directory / MESH_GROWTH_FILE, "wb") as fh:
        np.savez_compressed(fh, reference_vertices=ref.vertices, target_vertices=tgt.vertices, faces=ref.faces,
                            reference_normals=ref.normals, target_normals=tgt.normals,
                            G0_faces=design.G0_faces, G1_faces=design.G1_faces, G0_vertices=design.G0_vertices,
                            G1_vertices=design.G1_vertices, thickness=np.array(design.case.thickness),
                            lambda1_faces=principal["lambda1"], lambda2_faces=principal["lambda2"])
    files = ["case.toml", "growth_faces.csv", "growth_vertices.csv", MESH_GROWTH_FILE, "summary.json"]
    files += _vtu(design, directory)
    layers = design.case.simulation.layers if design.case.simulation is not None else 1
    files += _abaqus(design, directory, layers)
    if figures:
        from growshell.plot.figures import save_figure, stretch_figure

        save_figure(stretch_figure(design), directory / "growth_stretches.png")
        files.append("growth_stretches.png")
    summary = mesh_design_summary(design, files)
    write_json(directory / "summary.json", summary)
    return summary
