"""Mesh cases: reading and checking meshes, the mesh design against the analytic one, outputs."""

from __future__ import annotations

import csv
import dataclasses
import functools
import json

import meshio
import numpy as np
import pytest
import sympy
from hypothesis import given, settings, strategies as st

import growshell as gs
from growshell.case import load_case
from growshell.cli.main import main
from growshell.errors import ShellTooThickError
from growshell.expressions import THETA1, THETA2
from growshell.geometry.triangle_mesh import MeshError, TriangleMesh
from growshell.growth.mesh_design import design_mesh, mesh_growth
from growshell.growth.mesh_design_files import TENSOR_COLUMNS
from growshell.mesh_examples import MELON_TARGET, obj_text, parameter_mesh, sample, sweet_melon_mesh

SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")


def _grid(n=9):
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
    return theta, faces, np.column_stack([theta, np.zeros(len(theta))]), sample(SADDLE, theta)


def _write_case(tmp_path, reference_text, target_text, extra="", reference_name="ref.obj", target_name="tgt.obj",
                reference_table=None):
    if reference_text is not None:
        (tmp_path / reference_name).write_bytes(reference_text if isinstance(reference_text, bytes)
                                                else reference_text.encode())
    (tmp_path / target_name).write_bytes(target_text if isinstance(target_text, bytes) else target_text.encode())
    reference_table = reference_table or f'mesh = "{reference_name}"'
    (tmp_path / "case.toml").write_text(f'name = "m"\n[reference]\n{reference_table}\n[target]\nmesh = "{target_name}"\n'
                                        f"[shell]\nthickness = 0.02\n{extra}")
    return tmp_path / "case.toml"


def _saddle_case(tmp_path, n=9, extra=""):
    _, faces, plate, saddle = _grid(n)
    return _write_case(tmp_path, obj_text(plate, faces), obj_text(saddle, faces), extra)


# ---------------------------------------------------------------- files and formats
@pytest.mark.parametrize("fmt", ["obj", "ply", "off", "vtu", "stl"])
def test_mesh_formats_read_the_same_mesh(tmp_path, fmt):
    from growshell.geometry.mesh_files import read_mesh_file

    _, faces, _, saddle = _grid(5)
    if fmt == "obj":
        (tmp_path / "m.obj").write_text(obj_text(saddle, faces))
    else:
        meshio.write(tmp_path / f"m.{fmt}", meshio.Mesh(saddle, [("triangle", faces.astype(np.int32))]))
    data = read_mesh_file(tmp_path / f"m.{fmt}")
    assert data.faces.shape == faces.shape
    mesh = TriangleMesh(data.vertices, data.faces)
    assert np.isclose(mesh.face_areas.sum(), TriangleMesh(saddle, faces).face_areas.sum(), rtol=1e-6)
    if fmt != "stl":  # STL stores triangles, not vertices: the order is the reader's
        assert np.allclose(data.vertices, saddle, atol=1e-6) and np.array_equal(data.faces, faces)


def _bad_meshes():
    _, faces, plate, saddle = _grid(5)
    good = obj_text(saddle, faces)
    nan = saddle.copy()
    nan[7, 2] = np.nan
    repeated = faces.copy()
    repeated[3] = [repeated[3, 0], repeated[3, 0], repeated[3, 2]]
    collinear = saddle.copy()
    f = faces[4]
    collinear[f[2]] = 0.5 * (collinear[f[0]] + collinear[f[1]])
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    a, b = uniq[counts == 2][0]  # an interior edge gets a third face
    nonmanifold = np.vstack([faces, [[a, b, len(saddle)]]])
    flipped = faces.copy()
    flipped[5] = flipped[5, ::-1]
    two = np.vstack([saddle, saddle + [5.0, 0, 0]])
    unused = np.vstack([saddle, [[9.0, 9.0, 9.0]]])
    other = faces[np.r_[1, 0, 2:len(faces)]]
    return {
        "nan coordinates": (good, obj_text(nan, faces), "vertex 7: non-finite"),
        "repeated vertex": (good, obj_text(saddle, repeated), "face 3: a repeated vertex"),
        "zero area": (good, obj_text(collinear, faces), "face 4: zero area"),
        "non-manifold edge": (obj_text(np.vstack([plate, [[0.0, 0.0, 1.0]]]), nonmanifold),
                              obj_text(np.vstack([saddle, [[0.0, 0.0, 1.0]]]), nonmanifold), "non-manifold edge"),
        "flipped face": (good, obj_text(saddle, flipped), "oriented oppositely"),
        "two components": (obj_text(np.vstack([plate, plate + [5.0, 0, 0]]), np.vstack([faces, faces + len(plate)])),
                           obj_text(two, np.vstack([faces, faces + len(saddle)])), "2 connected components"),
        "unused vertex": (good, obj_text(unused, faces), "vertex 25 belongs to no face"),
        "wrong connectivity": (obj_text(plate, faces), obj_text(saddle, other), "face 0: vertices"),
        "reversed winding": (obj_text(plate, faces), obj_text(saddle, faces[:, ::-1]), "wound opposite"),
        "vertex count": (obj_text(plate, faces), obj_text(_grid(4)[3], _grid(4)[1]), "vertices, the reference"),
        "empty file": (good, "", "empty file"),
        "binary garbage": (good, bytes(np.random.default_rng(1).integers(128, 256, 3000, dtype=np.uint8)),
                           "not a text OBJ file"),
        "no faces": (good, "v 0 0 0\nv 1 0 0\n", "no vertices or no triangle faces"),
        "quads": (good, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "only triangle meshes"),
    }


@pytest.mark.parametrize("name", list(_bad_meshes()))
def test_bad_mesh_is_one_line_exit_2_no_output(tmp_path, capsys, name):
    reference, target, expected = _bad_meshes()[name]
    case = _write_case(tmp_path, reference, target)
    code = main(["design", str(case), "--out", str(tmp_path / "out"), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and expected in err and ".obj" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("suffix, data", [("ply", b"ply\x00\xff\xfe garbage"), ("stl", bytes(range(256)) * 4),
                                          ("vtu", b"<VTKFile \xff\xfe"), ("off", b"OFF\n100000000 100000000 0\n0 0 0\n")])
def test_garbage_in_other_formats(tmp_path, capsys, suffix, data):
    case = _write_case(tmp_path, obj_text(_grid(5)[2], _grid(5)[1]), data, target_name=f"t.{suffix}")
    assert main(["design", str(case), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"t.{suffix}" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("table, message", [
    ('mesh = "ref.obj"\nflatten = "lscm"', "exactly one of"),
    ('flatten = "conformal"', "reference.flatten: expected one of"),
    ('mesh = "ref.obj"\nscale = 2.0', "reference.scale: only with reference.flatten"),
    ('mesh = "ref.xyz"', "unknown mesh format"),
])
def test_mesh_case_file_errors(tmp_path, table, message):
    case = _write_case(tmp_path, "", "", reference_table=table)
    with pytest.raises(gs.GrowshellError, match=message):
        load_case(case)


def test_mesh_case_rejects_box_elements(tmp_path):
    case = _write_case(tmp_path, "", "", extra="[simulation]\nelements = [4, 4, 1]\n")
    with pytest.raises(gs.GrowshellError, match="simulation.elements: not for a mesh case"):
        load_case(case)


def test_layers_are_only_for_mesh_cases():
    text = gs.bundled_examples()["sweet-melon"] + "\n"
    text = text.replace("[growth_path]", "[simulation]\nlayers = 2\n\n[growth_path]")
    with pytest.raises(gs.GrowshellError, match="simulation.layers: only for mesh cases"):
        gs.case.parse_case(text)


# ---------------------------------------------------------------- the design
@functools.lru_cache(maxsize=None)
def _analytic(case_name):
    """Eq:GT1 of the formula case (the paper's first-order scheme), as NumPy functions."""
    case = dataclasses.replace(gs.load_example(case_name), thickness_order="first")
    design = gs.design(case, grid=(11, 11))
    return (sympy.lambdify((THETA1, THETA2), design.G0_symbolic, "numpy"),
            sympy.lambdify((THETA1, THETA2), design.G1_symbolic, "numpy"))


def _at(fn, theta):
    out = np.array([np.asarray(fn(a, b), float) for a, b in theta])
    return out


@functools.lru_cache(maxsize=None)
def _melon_errors(points):
    """The mesh design of the sweet melon (target mesh sampled at ``points``, the formula
    reference at the vertices' theta) against Eq:GT1 at the face centroids: the largest entry
    error of G0 and of G1 per face, the faces away from the boundary (``inner``), and the angle
    between the target's vertex normals and the analytic ones."""
    files = sweet_melon_mesh(points)
    theta, faces = parameter_mesh(((0.0, np.pi), (0.0, 4.0)), points)
    target = TriangleMesh(sample(MELON_TARGET, theta), faces)
    from growshell.expressions import THETA, parse_formula

    surf = gs.ParametricSurface(tuple(parse_formula(c, "s", THETA) for c in ("4*cos(theta1)", "4*sin(theta1)", "theta2")))
    s = surf.evaluate(theta[:, 0], theta[:, 1])
    reference = TriangleMesh(s.r, faces, normals=s.n)
    parts = mesh_growth(reference, target)
    centre = theta[faces].mean(axis=1)
    G0f, G1f = _analytic("sweet-melon")
    G0a, G1a = _at(G0f, centre), _at(G1f, centre)
    assert "sweet-melon-mesh.toml" in files
    melon = gs.ParametricSurface(tuple(parse_formula(c, "s", THETA) for c in MELON_TARGET))
    exact = melon.evaluate(theta[:, 0], theta[:, 1]).n
    # the faces away from the boundary
    inner = ~np.any(np.isin(faces, target.boundary_vertices), axis=1)
    return {"e0": np.abs(parts["G0_faces"] - G0a).max(axis=(1, 2)),
            "e1": np.abs(parts["G1_faces"] - G1a).max(axis=(1, 2)), "inner": inner,
            "h": float(np.pi / (points[0] - 1)), "boundary": target.boundary_vertices,
            "normal_angle": np.arccos(np.clip(np.einsum("ij,ij->i", target.normals, exact), -1.0, 1.0))}


def test_mesh_design_converges_to_eq_gt1_on_the_sweet_melon():
    """Meshes sampled from the paper's sweet melon: the mesh design tends to Eq:GT1 at first
    order, G0 (exact for the piecewise-linear map; against the analytic value at the centroid)
    and G1 (away from the boundary; the boundary faces in the next test)."""
    a, b = _melon_errors((17, 17)), _melon_errors((33, 33))
    e0a, e1a, ha = a["e0"].max(), a["e1"][a["inner"]].max(), a["h"]
    e0b, e1b, hb = b["e0"].max(), b["e1"][b["inner"]].max(), b["h"]
    order0, order1 = np.log(e0a / e0b) / np.log(ha / hb), np.log(e1a / e1b) / np.log(ha / hb)
    assert e0b < 0.1 and e1b < 0.01
    assert order0 > 0.9 and order1 > 0.9, (order0, order1)


def test_mesh_design_converges_on_the_boundary_faces_too():
    """Over all faces, the boundary's included, G1 (the bending part, the differences of the
    vertex normals across a face) tends to Eq:GT1 at first order: the boundary vertex normals
    are fitted to their neighbourhood (geometry.normals) and converge at second order or
    better, where the one-sided angle-weighted mean is first order and its differences across
    a boundary face O(1) wrong (G1 off by 0.3 at every resolution)."""
    runs = [_melon_errors((n, n)) for n in (17, 33, 65)]
    h = np.array([r["h"] for r in runs])
    e1 = np.array([r["e1"].max() for r in runs])
    rms = np.array([np.sqrt(np.mean(r["e1"] ** 2)) for r in runs])
    normal = np.array([r["normal_angle"][r["boundary"]].max() for r in runs])
    assert np.all(e1[:-1] / e1[1:] >= 1.7) and np.all(rms[:-1] / rms[1:] >= 1.7), (e1, rms)
    assert e1[-1] < 0.02, e1
    # the boundary faces no worse than a few times the interior ones
    assert e1[-1] < 5 * runs[-1]["e1"][runs[-1]["inner"]].max()
    assert np.polyfit(np.log(h), np.log(normal), 1)[0] > 1.8, normal
    assert normal[-1] < 1e-3


def test_metric_identity_to_round_off_and_thin_shell(tmp_path):
    design = design_mesh(load_case(_saddle_case(tmp_path)))
    m = design.checks["metric"]
    assert m["passed"] and m["order0"] < 1e-13 and m["order1"] < 1e-12 and m["order1_finite_difference"] < 1e-6
    # the first-order design leaves an O(h^2) remainder at Z = 2h
    assert 0 < m["remainder_2h_max"] < 1e-3
    assert design.checks["thin_shell"]["reference"]["min_ratio"] == pytest.approx(1.0)
    # the saddle over the plate: the smaller in-plane stretch is 1 (metric 1 and 1 + |grad z|^2)
    assert design.checks["growth_range"]["lambda2_min"] == pytest.approx(1.0, abs=3e-3)


def test_shell_too_thick_for_its_curvature(tmp_path):
    case = _saddle_case(tmp_path, extra="")
    text = case.read_text().replace("thickness = 0.02", "thickness = 3.0")
    case.write_text(text)
    with pytest.raises(ShellTooThickError, match="folds over"):
        design_mesh(load_case(case))


@settings(max_examples=8, deadline=None)
@given(angles=st.tuples(*[st.floats(-3.0, 3.0)] * 3), shift=st.tuples(*[st.floats(-5.0, 5.0)] * 3))
def test_growth_is_invariant_under_rigid_motions_of_the_target(angles, shift):
    from scipy.spatial.transform import Rotation

    _, faces, plate, saddle = _grid(7)
    R = Rotation.from_euler("xyz", angles).as_matrix()
    ref = TriangleMesh(plate, faces)
    base = mesh_growth(ref, TriangleMesh(saddle, faces))
    moved = mesh_growth(ref, TriangleMesh(saddle @ R.T + np.array(shift), faces))
    for key in ("G0_faces", "G1_faces", "G0_vertices", "G1_vertices"):
        assert np.allclose(base[key], moved[key], atol=1e-10)
    # turning both shells turns G: G -> R G R^T
    both = mesh_growth(TriangleMesh(plate @ R.T, faces), TriangleMesh(saddle @ R.T, faces))
    assert np.allclose(both["G0_faces"], R @ base["G0_faces"] @ R.T, atol=1e-10)


@pytest.mark.parametrize("method", ["lscm", "arap", "harmonic"])
def test_flattened_plate_preserves_area(tmp_path, method):
    from growshell.mesh_examples import plate_cap

    files = plate_cap(17)
    for name, text in files.items():
        (tmp_path / name).write_text(text.replace('flatten = "lscm"', f'flatten = "{method}"'))
    design = design_mesh(load_case(tmp_path / "plate-cap.toml"))
    ref, tgt = design.reference, design.target
    assert np.allclose(ref.vertices[:, 2], 0.0) and np.allclose(ref.normals, [0, 0, 1])
    assert ref.face_areas.sum() == pytest.approx(tgt.face_areas.sum(), rel=1e-10)
    assert design.checks["growth_range"]["flatten"]["method"] == method
    assert design.checks["growth_range"]["area_growth_min"] < 1 < design.checks["growth_range"]["area_growth_max"]
    assert design.checks["curvature"]["target"]["gauss_defect_median"] < 0.1


def test_flatten_scale_and_closed_mesh(tmp_path):
    from growshell.geometry.flatten import flatten

    theta, faces, _, saddle = _grid(7)
    target = TriangleMesh(saddle, faces)
    assert flatten(target, "lscm", scale=2.0).face_areas.sum() == pytest.approx(4 * target.face_areas.sum())
    import igl  # a closed surface cannot be flattened

    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    F = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    assert igl.boundary_loop(F).size == 0
    with pytest.raises(MeshError, match="closed"):
        flatten(TriangleMesh(V, F), "lscm")


def test_formula_reference_from_texture_coordinates_and_theta_file(tmp_path):
    files = sweet_melon_mesh((9, 9))
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    by_uv = design_mesh(load_case(tmp_path / "sweet-melon-mesh.toml"))
    theta, faces = parameter_mesh(((0.0, np.pi), (0.0, 4.0)), (9, 9))
    np.savetxt(tmp_path / "theta.csv", theta, delimiter=",", header="theta1,theta2", comments="")
    (tmp_path / "plain.obj").write_text(obj_text(sample(MELON_TARGET, theta), faces))
    text = (tmp_path / "sweet-melon-mesh.toml").read_text().replace(
        'mesh = "sweet-melon-mesh-target.obj"', 'mesh = "plain.obj"\ntheta = "theta.csv"')
    (tmp_path / "by-file.toml").write_text(text)
    by_file = design_mesh(load_case(tmp_path / "by-file.toml"))
    assert np.allclose(by_uv.G0_faces, by_file.G0_faces, atol=1e-12)
    (tmp_path / "no-vt.toml").write_text(text.replace('theta = "theta.csv"', ""))
    with pytest.raises(MeshError, match="texture coordinates"):
        design_mesh(load_case(tmp_path / "no-vt.toml"))


# ---------------------------------------------------------------- outputs
def test_design_outputs_contract(tmp_path):
    case = _saddle_case(tmp_path, n=7, extra="[simulation]\nlayers = 2\n")
    assert main(["design", str(case), "--out", str(tmp_path / "out")]) == 0
    out = tmp_path / "out"
    design = design_mesh(load_case(case))
    nf, nv = design.reference.n_faces, design.reference.n_vertices
    with open(out / "growth_faces.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["face", *TENSOR_COLUMNS] and len(rows) == nf + 1
    table = np.array(rows[1:], float)
    assert np.array_equal(table[:, 0], np.arange(nf))
    assert np.allclose(table[:, 1:10].reshape(nf, 3, 3), design.G0_faces, atol=1e-15)
    assert np.allclose(table[:, 10:].reshape(nf, 3, 3), design.G1_faces, atol=1e-15)
    with open(out / "growth_vertices.csv") as fh:
        head = next(csv.reader(fh))
    assert head == ["vertex", *TENSOR_COLUMNS]
    assert np.loadtxt(out / "growth_vertices.csv", delimiter=",", skiprows=1).shape == (nv, 19)
    inp = meshio.read(out / "abaqus" / "prisms.inp")
    assert len(inp.points) == 3 * nv and inp.cells[0].type == "wedge" and len(inp.cells[0].data) == 2 * nf
    gp = np.loadtxt(out / "abaqus" / "growth_points.csv", delimiter=",", skiprows=1)
    assert gp.shape == (4 * nf, 14)
    assert np.allclose(gp[:2, 4], [0.005 * (1 - 1 / np.sqrt(3)), 0.005 * (1 + 1 / np.sqrt(3))])
    vtu = meshio.read(out / "target.vtu")
    assert {"G0", "G1", "lambda1", "lambda2", "direction1", "direction2"} <= set(vtu.cell_data)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scheme"] == "mesh" and summary["faces"] == nf and summary["passed"]
    back = gs.read_design(out)
    assert np.array_equal(back.G0_faces, design.G0_faces) and back.reference.n_faces == nf


def test_output_never_replaces_the_mesh_files(tmp_path):
    _, faces, plate, saddle = _grid(5)
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    (meshes / "plate.obj").write_text(obj_text(plate, faces))
    (meshes / "saddle.obj").write_text(obj_text(saddle, faces))
    cases = tmp_path / "cases"
    cases.mkdir()
    (cases / "c.toml").write_text('name = "c"\n[reference]\nmesh = "../meshes/plate.obj"\n[target]\n'
                                  'mesh = "../meshes/saddle.obj"\n[shell]\nthickness = 0.02\n')
    assert main(["design", str(cases / "c.toml"), "--out", str(meshes), "--force", "--no-figures"]) == 2
    assert sorted(p.name for p in meshes.iterdir()) == ["plate.obj", "saddle.obj"]
    assert main(["design", str(cases / "c.toml"), "--out", str(tmp_path / "out"), "--no-figures"]) == 0
