"""Layered programs without NGSolve: the [fabrication] table, the projection of a design, the
print paths and the files (docs/guide/fabrication.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from growshell.errors import CaseFileError, GrowshellError
from growshell.fabrication.files import LAYER_COLUMNS, read_layers_csv, write_layers_csv
from growshell.fabrication.paths import (face_directions, grid_faces, read_path_file, trace_paths,
                                         write_path_file)
from growshell.fabrication.program import (layer_average, layer_bounds, moment_matched, project_design,
                                           project_growth, tangent_basis)
from growshell.fabrication.settings import FabricationSettings, fabrication_settings
from growshell.mesh_examples import obj_text, parameter_mesh

FORMULA = """name = "stretched"
[domain]
theta1 = [0.0, 1.0]
theta2 = [0.0, 0.5]
[reference]
position = ["theta1", "theta2", "0"]
[target]
position = ["1.1*theta1", "0.95*theta2", "0"]
[shell]
thickness = 0.02
"""


def _mesh_case(tmp_path, fabrication: str = "", n: int = 6, scale=(1.1, 0.95)):
    """A flat plate stretched uniformly: ``G = diag(scale, 1)`` exactly."""
    theta, faces = parameter_mesh(((0.0, 1.0), (0.0, 0.5)), (n, n))
    plate = np.column_stack([theta, np.zeros(len(theta))])
    (tmp_path / "plate.obj").write_text(obj_text(plate, faces))
    (tmp_path / "grown.obj").write_text(obj_text(plate * np.array([*scale, 1.0]), faces))
    (tmp_path / "case.toml").write_text('name = "plate"\n[reference]\nmesh = "plate.obj"\n[target]\n'
                                        'mesh = "grown.obj"\n[shell]\nthickness = 0.02\n' + fabrication)
    return tmp_path / "case.toml"


# ------------------------------------------------------------------ settings
def test_settings_of_a_table():
    s = fabrication_settings({"layers": 10, "growth": "orthotropic", "stretch_along": [0.58, 1.0],
                              "stretch_across": [1.0, 1.08], "spacing": 0.4})
    assert (s.layers, s.growth, s.stretch_along, s.stretch_across, s.spacing) == (10, "orthotropic", (0.58, 1.0),
                                                                                    (1.0, 1.08), 0.4)
    iso = fabrication_settings({"layers": 4, "growth": "isotropic", "stretch": [1, 1.2]})
    assert iso.isotropic and iso.stretch_along == iso.stretch_across == (1.0, 1.2)
    assert fabrication_settings(None) == FabricationSettings()
    assert fabrication_settings({"layers": 2}, layers=3).layers == 3


@pytest.mark.parametrize("table, key", [
    ({"layers": 0}, "fabrication.layers"),
    ({"layers": 2.5}, "fabrication.layers"),
    ({"layers": True}, "fabrication.layers"),
    ({"growth": "plastic"}, "fabrication.growth"),
    ({"growth": "orthotropic", "stretch_along": [1.2, 1.0]}, "fabrication.stretch_along"),
    ({"growth": "orthotropic", "stretch_across": [-1.0, 1.0]}, "fabrication.stretch_across"),
    ({"growth": "orthotropic", "stretch_across": [0.0, 1.0]}, "fabrication.stretch_across"),
    ({"growth": "orthotropic", "stretch_along": [1.0]}, "fabrication.stretch_along"),
    ({"growth": "orthotropic", "stretch_along": ["a", 1.0]}, "fabrication.stretch_along"),
    ({"growth": "orthotropic", "stretch": [1.0, 1.2]}, "fabrication.stretch"),
    ({"growth": "isotropic", "stretch": [1.3, 1.2]}, "fabrication.stretch"),
    ({"growth": "isotropic", "stretch_along": [1.0, 1.2]}, "fabrication.stretch_along"),
    ({"spacing": 0}, "fabrication.spacing"),
    ({"spacing": "wide"}, "fabrication.spacing"),
    ({"projection": "best"}, "fabrication.projection"),
    ({"colour": "red"}, "fabrication.colour"),
])
def test_bad_settings_are_one_line_errors_naming_the_key(table, key):
    with pytest.raises(CaseFileError) as info:
        fabrication_settings(table, "case.toml")
    message = str(info.value)
    assert message.startswith(f"case.toml: {key}: ") and "\n" not in message


def test_case_readers_keep_the_table(tmp_path):
    from growshell.case import parse_case
    from growshell.api import load_case

    from growshell.fabrication.settings import case_table, settings_of_case

    case = parse_case(FORMULA + "[fabrication]\nlayers = 3\n")
    assert case_table(case) == {"layers": 3} and settings_of_case(case).layers == 3
    assert case_table(parse_case(FORMULA)) is None
    mesh = load_case(_mesh_case(tmp_path, "[fabrication]\nlayers = 2\ngrowth = \"isotropic\"\n"))
    assert case_table(mesh) == {"layers": 2, "growth": "isotropic"}
    with pytest.raises(CaseFileError, match="fabrication: expected a table"):
        parse_case("fabrication = 3\n" + FORMULA)


def test_fabricate_refuses_bad_bounds_before_any_work(tmp_path):
    import growshell as gs

    case = _mesh_case(tmp_path, "[fabrication]\ngrowth = \"isotropic\"\nstretch = [1.2, 1.0]\n")
    with pytest.raises(GrowshellError, match=r"fabrication\.stretch: expected bounds with 0 < lo <= hi"):
        gs.fabricate(case, verify=False)
    with pytest.raises(GrowshellError, match=r"fabrication\.layers"):
        gs.fabricate(_mesh_case(tmp_path), layers=0, verify=False)


def test_cli_bad_bounds_exit_2_one_line(tmp_path, capsys):
    from growshell.cli.main import main

    case = _mesh_case(tmp_path, "[fabrication]\ngrowth = \"orthotropic\"\nstretch_along = [1.0, 0.5]\n")
    assert main(["fabricate", str(case), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fabrication.stretch_along: expected bounds with 0 < lo <= hi" in err[0]
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ projection
def _in_plane(a, c, d, n):
    e = np.cross(n, d)
    return (a[..., None, None] * d[..., :, None] * d[..., None, :]
            + c[..., None, None] * e[..., :, None] * e[..., None, :]
            + n[..., :, None] * n[..., None, :])


def test_projection_of_a_uniform_growth_reproduces_it():
    rng = np.random.default_rng(1)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e1, e2 = tangent_basis(n)
    phi = rng.uniform(0, np.pi, 50)
    d = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
    a, c = rng.uniform(0.6, 0.9, 50), rng.uniform(1.0, 1.1, 50)
    G = _in_plane(a, c, d, n)[None]
    settings = fabrication_settings({"layers": 1, "growth": "orthotropic", "stretch_along": [0.5, 1.0],
                                     "stretch_across": [1.0, 1.2]})
    along, across, direction, binding, _ = project_growth(G, n, settings, None)
    assert np.allclose(along[0], a) and np.allclose(across[0], c)
    assert np.allclose(np.abs(np.sum(direction[0] * d, axis=1)), 1.0)       # d up to its sign
    assert binding[0]["any"] == 0.0
    # bounds that ask for the other assignment: along is then the larger stretch
    swapped = fabrication_settings({"layers": 1, "growth": "orthotropic", "stretch_along": [1.0, 1.2],
                                    "stretch_across": [0.5, 1.0]})
    along, across, direction, _, _ = project_growth(G, n, swapped, None)
    assert np.allclose(along[0], c) and np.allclose(across[0], a)
    assert np.allclose(np.abs(np.sum(direction[0] * d, axis=1)), 0.0, atol=1e-9)


def test_projection_of_a_mesh_design(tmp_path):
    import growshell as gs

    design = gs.design(gs.load_case(_mesh_case(tmp_path)))
    program = project_design(design, fabrication_settings({"layers": 3, "growth": "orthotropic",
                                                           "stretch_along": [1.0, 1.2], "stretch_across": [0.9, 1.0]}))
    assert program.kind == "mesh" and program.layers == 3 and program.n_points == design.reference.n_faces
    assert np.allclose(program.stretch_along, 1.1) and np.allclose(program.stretch_across, 0.95)
    assert np.allclose(np.abs(program.direction[..., 0]), 1.0)
    assert np.allclose(program.z_bottom, [0, 0.02 / 3, 0.04 / 3]) and np.isclose(program.z_top[-1], 0.02)
    assert np.allclose(program.tensors(), np.diag([1.1, 0.95, 1.0]))
    iso = project_design(design, fabrication_settings({"layers": 2, "growth": "isotropic", "stretch": [0.5, 2]}))
    assert np.allclose(iso.stretch_along, np.sqrt(1.1 * 0.95)) and np.array_equal(iso.stretch_along,
                                                                                     iso.stretch_across)


def test_bounds_clip_and_the_binding_is_recorded(tmp_path):
    import growshell as gs

    design = gs.design(gs.load_case(_mesh_case(tmp_path)))
    program = project_design(design, fabrication_settings({"layers": 2, "growth": "orthotropic",
                                                           "stretch_along": [1.0, 1.05],
                                                           "stretch_across": [0.97, 1.0]}))
    assert np.allclose(program.stretch_along, 1.05) and np.allclose(program.stretch_across, 0.97)
    assert np.allclose(program.unclipped["stretch_along"], 1.1)
    for record in program.binding:
        assert record == {"along_lo": 0.0, "along_hi": 1.0, "across_lo": 1.0, "across_hi": 0.0, "any": 1.0}
    iso = project_design(design, fabrication_settings({"layers": 1, "growth": "isotropic", "stretch": [1.05, 1.2]}))
    assert iso.binding == [{"stretch_lo": 1.0, "stretch_hi": 0.0, "any": 1.0}]
    assert np.allclose(iso.stretch_along, 1.05)


def test_moments_of_a_linear_growth():
    """Plain layer averages of ``a + b Z`` keep 1 - 1/L^2 of its first moment; the moment-matched
    values keep all of it (a bilayer: the Timoshenko mismatch 4/3 of the averages')."""
    a, b, t = 1.0, 0.3, 0.1

    def g(Z):
        return np.array([a + b * Z])

    for layers in (2, 4):
        zb, zt = layer_bounds(0.0, t, layers)
        avg = layer_average(g, zb, zt)
        matched = moment_matched(g, avg, zb, zt)
        h, zm = zt - zb, 0.5 * (zb + zt)
        exact_first = a * t ** 2 / 2 + b * t ** 3 / 3
        first = lambda c: float(np.sum(h * zm * c[:, 0]))                 # noqa: E731
        centred = lambda c: first(c) - a * t ** 2 / 2 - b * t / 2 * t ** 2 / 2   # noqa: E731
        assert np.isclose(centred(avg), (1 - 1 / layers ** 2) * (b * t ** 3 / 12))
        assert np.isclose(first(matched), exact_first)
        assert np.isclose(np.sum(h * matched[:, 0]), a * t + b * t ** 2 / 2)
    zb, zt = layer_bounds(0.0, t, 2)
    avg, matched = layer_average(g, zb, zt), moment_matched(g, layer_average(g, zb, zt), zb, zt)
    assert np.isclose((matched[1] - matched[0]) / (avg[1] - avg[0]), 4 / 3)


# ------------------------------------------------------------------ paths
def _containing_face(V, F, p):
    A, B, C = V[F[:, 0], :2], V[F[:, 1], :2], V[F[:, 2], :2]
    M = np.stack([B - A, C - A], axis=-1)
    w = np.linalg.solve(M, (p[:2] - A)[..., None])[..., 0]
    inside = (w[:, 0] >= -1e-9) & (w[:, 1] >= -1e-9) & (w.sum(axis=1) <= 1 + 1e-9)
    return int(np.flatnonzero(inside)[0])


def test_paths_parse_back_and_follow_the_direction_field(tmp_path):
    n = 16
    theta, _ = parameter_mesh(((0.0, 1.0), (0.0, 1.0)), (n, n))
    V = np.column_stack([theta, np.zeros(len(theta))])
    F = grid_faces(n, n)
    c = V[F].mean(axis=1)
    angle = 0.3 + 0.8 * c[:, 0]
    D = np.column_stack([np.cos(angle), np.sin(angle), np.zeros(len(c))])
    spacing = 0.08
    lines = trace_paths(V, F, D, spacing)
    assert len(lines) >= 8
    path = write_path_file(tmp_path / "layer_1.path", lines)
    text = path.read_text().splitlines()
    assert int(text[0]) == len(lines[0]) and len(text[1].split()) == 3
    back = read_path_file(path)
    assert len(back) == len(lines) and all(np.allclose(a, b, atol=1e-8) for a, b in zip(back, lines))
    worst = 0.0
    for line in back:
        for p, q in zip(line[:-1], line[1:]):
            if np.linalg.norm(q - p) < 1e-9:
                continue
            f = _containing_face(V, F, 0.5 * (p + q))
            cos = abs(np.dot((q - p) / np.linalg.norm(q - p), D[f]))
            worst = max(worst, np.degrees(np.arccos(min(cos, 1.0))))
    assert worst < 3.0
    # the lines cover the square about a spacing apart: every point is near some line
    samples = np.concatenate(back)
    probe = np.random.default_rng(0).uniform(0.05, 0.95, (200, 2))
    nearest = np.min(np.linalg.norm(samples[None, :, :2] - probe[:, None], axis=-1), axis=1)
    assert np.percentile(nearest, 95) < 1.2 * spacing


def test_face_directions_of_a_line_field():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    F = np.array([[0, 1, 2]])
    d = face_directions(V, F, np.array([[1, 0, 0], [-1, 0, 0], [1, 0.0, 0.1]]))   # signs of a line field
    assert np.allclose(d, [[1, 0, 0]])


# ------------------------------------------------------------------ files
def test_layers_csv_columns_mesh_and_formula(tmp_path):
    import growshell as gs
    from growshell.case import parse_case

    design = gs.design(gs.load_case(_mesh_case(tmp_path)))
    program = project_design(design, fabrication_settings({"layers": 2}))
    header, rows = read_layers_csv(write_layers_csv(tmp_path / "layers.csv", program))
    assert header == ("face",) + LAYER_COLUMNS
    assert header[1:] == ("layer", "z_bottom", "z_top", "stretch_along", "stretch_across", "direction_x",
                          "direction_y", "direction_z")
    assert rows.shape == (2 * design.reference.n_faces, 9)
    assert set(rows[:, 1]) == {1.0, 2.0} and np.allclose(np.linalg.norm(rows[:, 6:9], axis=1), 1.0)

    formula = gs.design(parse_case(FORMULA), grid=(9, 7))
    program = project_design(formula, fabrication_settings({"layers": 3, "growth": "orthotropic",
                                                            "stretch_along": [1.0, 1.2],
                                                            "stretch_across": [0.9, 1.0]}))
    assert program.kind == "formula" and program.n_points == 63
    assert np.allclose(program.stretch_along, 1.1) and np.allclose(program.stretch_across, 0.95)
    header, rows = read_layers_csv(write_layers_csv(tmp_path / "formula.csv", program))
    assert header == ("theta1", "theta2") + LAYER_COLUMNS and rows.shape == (3 * 63, 10)


def test_saved_fabrication_without_simulation(tmp_path):
    import growshell as gs

    case = _mesh_case(tmp_path, "[fabrication]\nlayers = 2\ngrowth = \"orthotropic\"\n"
                                "stretch_along = [1.0, 1.2]\nstretch_across = [0.9, 1.0]\nspacing = 0.1\n")
    fab = gs.fabricate(case, verify=False)
    assert isinstance(fab, gs.Fabrication) and not fab.passed and fab.verdict.startswith("NOT VERIFIED")
    out = fab.save(tmp_path / "out")
    names = {p.name for p in out.iterdir()}
    assert {"layers.csv", "layer_1.path", "layer_2.path", "layer_1.svg", "fabrication.json",
            "fabrication.png"} <= names
    summary = json.loads((out / "fabrication.json").read_text())
    assert summary["settings"]["layers"] == 2 and summary["spacing"] == 0.1
    assert summary["layers"][0]["binding"]["any"] == 0.0 and summary["layers"][0]["paths"] >= 3
    assert summary["shape_error"] == {"ideal": None, "program": None, "optimised": None}
    lines = read_path_file(out / "layer_1.path")
    assert all(np.allclose(np.abs((l[-1] - l[0]) / np.linalg.norm(l[-1] - l[0])), [1, 0, 0], atol=1e-6)
               for l in lines)
    assert (out / "layer_1.svg").read_text().startswith("<svg")
    assert fab.save(tmp_path / "out") == out             # an earlier fabricate output is replaced
    (out / "notes.txt").write_text("mine")
    with pytest.raises(GrowshellError):
        fab.save(tmp_path / "out")                        # never a directory holding a file of someone else's


def test_formula_growth_of_a_program_is_the_layer_tensor_at_the_grid_points():
    """The growth a formula case's verification simulates: per layer the program's tensor, bilinear
    in theta between the grid points, constant through each layer."""
    import growshell as gs
    from growshell.case import parse_case
    from growshell.fabrication.verify import formula_growth

    design = gs.design(parse_case(FORMULA.replace('"0"]', '"0.2*theta1**2"]', 1)), grid=(9, 7))
    program = project_design(design, fabrication_settings({"layers": 3}))
    G = formula_growth(program, design.reference)
    t1, t2 = program.where["theta1"], program.where["theta2"]
    tensors = program.tensors()
    for k in range(3):
        Zmid = 0.5 * (program.z_bottom[k] + program.z_top[k])
        assert np.allclose(G(t1, t2, np.full_like(t1, Zmid)), tensors[k], atol=1e-9)
        assert np.allclose(G(t1, t2, np.full_like(t1, program.z_bottom[k] + 1e-12)), tensors[k], atol=1e-9)
    u, v = 0.5 * (t1[0] + t1[7]), 0.5 * (t2[0] + t2[1])
    half = G(u, v, 0.001)
    n = np.asarray(design.reference.evaluate(np.array([u]), np.array([v])).n, float)[0]
    n /= np.linalg.norm(n)
    # n (x) n at the point's own normal, up to the bilinear in-plane part
    assert half.shape == (3, 3) and np.allclose(half @ n, n, atol=2e-3)


@pytest.mark.parametrize("anisotropy", [0.0, 1e-9, 5e-4, 0.05])
def test_projection_keeps_the_tensor_at_nearly_umbilic_points(anisotropy):
    """Where the two principal stretches (nearly) coincide the direction is a fallback; the
    stretches are then the growth's own along it and across, so the program's tensor is the
    growth's in-plane part whatever the anisotropy."""
    rng = np.random.default_rng(3)
    n = np.tile([[0.0, 0.0, 1.0]], (20, 1))
    phi = rng.uniform(0, np.pi, 20)
    d = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(20)])
    a = np.full(20, 0.99 + anisotropy)
    G = _in_plane(a, np.full(20, 0.99), d, n)[None]
    points = np.column_stack([rng.uniform(0, 2, 20), rng.uniform(0, 1, 20), np.zeros(20)])
    settings = fabrication_settings({"layers": 1, "growth": "orthotropic", "stretch_along": [0.5, 2],
                                     "stretch_across": [0.5, 2]})
    along, across, direction, _, _ = project_growth(G, n, settings, points)
    program = _in_plane(along[0], across[0], direction[0], n)
    dropped = anisotropy if anisotropy < 1e-6 else 0.0     # a fallback direction drops the shear, <= anisotropy / 2
    assert np.allclose(program, G[0], rtol=0, atol=dropped + 1e-12)
