"""Real-input checks of a design (issue 22 item 4): folds, implausible growth stretches (a target
in other units), seams of duplicated vertices, and the first-order remainder; each failure one
line naming the faces or vertices, each limit an option of ``[design]``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import growshell as gs
from growshell.case import parse_case
from growshell.errors import CaseFileError
from growshell.geometry.triangle_mesh import MeshError, TriangleMesh
from growshell.growth.mesh_checks import fold_angles
from growshell.growth.validity import principal_growth_stretches, stretch_range_check
from growshell.mesh_case import coincident_vertices
from growshell.mesh_examples import obj_text, parameter_mesh

NUMBERING = "[vertices and faces numbered from 0 in file order]"


def _plate(n1=7, n2=4, size=(2.0, 1.0)):
    theta, faces = parameter_mesh(((0.0, size[0]), (0.0, size[1])), (n1, n2))
    return np.column_stack([theta, np.zeros(len(theta))]), faces


def _folded(vertices, angle_degrees, at=1.0):
    """The plate folded about the line x = ``at`` so that the faces' normals across it turn by
    ``angle_degrees``."""
    out = vertices.copy()
    a = np.radians(angle_degrees)
    right = vertices[:, 0] > at
    d = vertices[right, 0] - at
    out[right, 0], out[right, 2] = at + d * np.cos(a), d * np.sin(a)
    return out


def _case(tmp_path, reference, target, faces, design="", thickness=0.01):
    (tmp_path / "ref.obj").write_text(obj_text(reference, faces))
    (tmp_path / "tgt.obj").write_text(obj_text(target, faces))
    text = (f'name = "real"\n[reference]\nmesh = "ref.obj"\n[target]\nmesh = "tgt.obj"\n[shell]\n'
            f'thickness = {thickness}\n' + (f"[design]\n{design}\n" if design else ""))
    (tmp_path / "real.toml").write_text(text)
    return gs.load_case(tmp_path / "real.toml")


def _one_line(text: str) -> str:
    assert "\n" not in text
    return text


def test_a_fold_of_165_degrees_fails_naming_the_first_edge_and_the_option_lets_it_go_on(tmp_path):
    plate, faces = _plate()
    design = gs.design(_case(tmp_path, plate, _folded(plate, 165.0), faces))
    assert not design.passed
    check = design.checks["folds"]
    assert check["target.mesh"]["max_angle"] == pytest.approx(165.0)
    assert check["reference.mesh"]["max_angle"] == pytest.approx(0.0, abs=1e-9)
    reason = _one_line(check["reason"])
    assert reason == ("target.mesh: faces 12 and 18 fold 165.0 degrees against each other at edge (12, 13) (limit 120 "
                      "degrees; 3 edges beyond the limit; [design] max_fold_angle raises it) " + NUMBERING)
    assert design.verdict == "FAILED: self-check 'folds' failed: " + reason
    allowed = gs.design(_case(tmp_path, plate, _folded(plate, 165.0), faces, "max_fold_angle = 170"))
    assert allowed.passed and allowed.checks["folds"]["limit"] == 170.0


def test_one_face_turned_165_degrees_over_its_edge_is_a_fold_not_a_flipped_face(tmp_path):
    """A corner face rotated rigidly about its inner edge (a scan's spike: its metric unchanged,
    its vertices' normals against its own): the check ``folds`` names it and the option lets it
    go on (a face wound against its neighbours stays an error of the mesh: test_mesh_design)."""
    plate, faces = _plate()
    corner = int(np.flatnonzero(np.bincount(faces.ravel()) == 1)[0])
    f = int(np.flatnonzero(np.any(faces == corner, axis=1))[0])
    a, b = (int(w) for w in faces[f] if w != corner)
    axis = (plate[b] - plate[a]) / np.linalg.norm(plate[b] - plate[a])
    r, t = plate[corner] - plate[a], np.radians(165.0)
    spiked = plate.copy()
    spiked[corner] = plate[a] + r * np.cos(t) + np.cross(axis, r) * np.sin(t) + axis * (axis @ r) * (1 - np.cos(t))
    design = gs.design(_case(tmp_path, plate, spiked, faces))
    assert not design.passed and design.checks["folds"]["target.mesh"]["max_angle"] == pytest.approx(165.0)
    assert "fold 165.0 degrees against each other" in design.checks["folds"]["reason"]
    assert gs.design(_case(tmp_path, plate, spiked, faces, "max_fold_angle = 170")).passed


def test_fold_angles_of_neighbouring_faces():
    plate, faces = _plate()
    mesh = TriangleMesh(_folded(plate, 90.0), faces)
    pairs, edges, angles = fold_angles(mesh)
    assert len(pairs) == 18 + 12 + 15  # the diagonals, the interior edges along x and along y
    assert np.all(pairs[:, 0] < pairs[:, 1]) and np.all(edges[:, 0] < edges[:, 1])
    on_fold = np.isclose(angles, 90.0)
    assert on_fold.sum() == 3 and np.allclose(angles[~on_fold], 0.0, atol=1e-6)
    shared = [set(faces[f]) & set(faces[g]) for f, g in pairs[on_fold]]
    assert [sorted(s) for s in shared] == [sorted(e) for e in edges[on_fold].tolist()]


def test_a_noisy_scan_like_plate_with_a_cad_crease_passes(tmp_path):
    rng = np.random.default_rng(3)
    plate, faces = _plate(21, 11)
    target = _folded(plate, 90.0)
    target[:, 2] += 0.01 * rng.uniform(-1.0, 1.0, len(target))  # a scan's noise: 0.01 of edges 0.1
    design = gs.design(_case(tmp_path, plate, target, faces, thickness=0.002))
    folds = design.checks["folds"]
    assert folds["passed"] and 80.0 < folds["target.mesh"]["max_angle"] < 120.0
    assert design.checks["stretch_range"]["passed"]
    assert design.passed, design.verdict


def test_a_target_in_mm_against_a_reference_in_m_fails_naming_the_units(tmp_path):
    plate, faces = _plate()
    target = 1000.0 * np.column_stack([plate[:, :2], 0.05 * (plate[:, 0] ** 2 - plate[:, 1] ** 2)])
    design = gs.design(_case(tmp_path, plate, target, faces))
    assert not design.passed
    check = design.checks["stretch_range"]
    assert check["uniform_factor"] == pytest.approx(1000.0, rel=0.05)
    assert _one_line(check["reason"]) == (
        "every principal growth stretch is about 1004 (from 1000 to 1020), a uniform factor outside the plausible "
        "range [0.1, 10]: the reference and the target are probably in different units (mm vs m); scale one of "
        "them ([design] stretch_range = [0.1, 10] now; a wider one allows it)")
    assert design.verdict == "FAILED: self-check 'stretch_range' failed: " + check["reason"]
    allowed = gs.design(_case(tmp_path, plate, target, faces, "stretch_range = [0.01, 2000]"))
    assert allowed.passed, allowed.verdict


def test_a_local_stretch_outside_the_range_names_the_first_face(tmp_path):
    plate, faces = _plate()
    target = plate.copy()
    target[10, 2] = 10.0  # one vertex pulled far out of the plate (edges 1/3)
    check = gs.design(_case(tmp_path, plate, target, faces)).checks["stretch_range"]
    assert not check["passed"] and "uniform_factor" not in check
    assert _one_line(check["reason"]) == (
        "face 8: a principal growth stretch of 30.03 is outside the plausible range [0.1, 10] (8 faces outside): "
        "the target's size or shape is far from the reference's there ([design] stretch_range = [0.1, 10] now; a "
        "wider one allows it) " + NUMBERING)


def _slit_plate(n=5):
    """A plate on [0, 1]^2 cut along x = 0.5 from y = 0 to y = 0.75: 3 duplicated vertices."""
    plate, faces = _plate(n, n, (1.0, 1.0))
    x, y = plate[:, 0], plate[:, 1]
    cut = np.flatnonzero(np.isclose(x, 0.5) & (y < 0.7))
    duplicate = {int(v): len(plate) + k for k, v in enumerate(cut)}
    right = plate[faces].mean(axis=1)[:, 0] > 0.5
    faces = faces.copy()
    for f in np.flatnonzero(right):
        faces[f] = [duplicate.get(int(v), int(v)) for v in faces[f]]
    return np.vstack([plate, plate[cut]]), faces


def test_a_seam_of_3_duplicated_vertices_is_refused_naming_the_first_pair(tmp_path):
    plate, faces = _slit_plate()
    target = np.column_stack([plate[:, :2], 0.1 * (plate[:, 0] ** 2 - plate[:, 1] ** 2)])
    assert len(coincident_vertices(TriangleMesh(plate, faces))) == 3
    with pytest.raises(MeshError) as error:
        _case(tmp_path, plate, target, faces).meshes()
    assert _one_line(str(error.value)) == (
        "reference.mesh: 3 pairs of vertices share a position (vertices 10 and 25, ...): a seam the shell would tear "
        "along; merge them (the meshes' vertices are not welded, meshes with a seam are refused) " + NUMBERING)
    assert gs.load_case(tmp_path / "real.toml").max_fold_angle == 120.0  # no option welds: the mesh is fixed


def test_vertices_apart_in_the_reference_that_meet_in_the_target_are_no_seam(tmp_path):
    """A plate rolled into a closed tube (the sweet melon's mesh): its edges meet, no seam."""
    theta, faces = parameter_mesh(((0.0, 2 * np.pi), (0.0, 1.0)), (13, 4))
    plate = np.column_stack([theta, np.zeros(len(theta))])
    tube = np.column_stack([np.cos(theta[:, 0]), np.sin(theta[:, 0]), theta[:, 1]])
    reference, target = _case(tmp_path, plate, tube, faces).meshes()
    assert len(coincident_vertices(target)) == 4 and len(coincident_vertices(reference)) == 0


@pytest.mark.parametrize("line, found", [
    ("max_fold_angle = 180", "180"), ("max_fold_angle = 0", "0"), ("max_fold_angle = \"big\"", "'big'"),
    ("max_fold_angle = true", "true")])
def test_max_fold_angle_is_validated(tmp_path, line, found):
    plate, faces = _plate()
    with pytest.raises(CaseFileError) as error:
        _case(tmp_path, plate, plate, faces, line)
    assert _one_line(str(error.value)).endswith(
        f"real.toml: design.max_fold_angle: expected a number of degrees in (0, 180), found {found}")


@pytest.mark.parametrize("line, found", [
    ("stretch_range = [10, 1]", "[10, 1]"), ("stretch_range = [0, 1]", "[0, 1]"), ("stretch_range = [1]", "[1]"),
    ("stretch_range = 2", "2"), ("stretch_range = [0.1, true]", "[0.1, True]")])
def test_stretch_range_is_validated_for_both_kinds(tmp_path, line, found):
    plate, faces = _plate()
    expected = (": design.stretch_range: expected two positive numbers [lo, hi] with lo < hi (the plausible "
                f"principal growth stretches, default [0.1, 10]), found {found}")
    with pytest.raises(CaseFileError) as error:
        _case(tmp_path, plate, plate, faces, line)
    assert _one_line(str(error.value)).endswith("real.toml" + expected)
    with pytest.raises(CaseFileError) as error:
        parse_case(FORMULA + f"[design]\n{line}\n", "f.toml")
    assert str(error.value) == "f.toml" + expected


FORMULA = """name = "scaled"
[domain]
theta1 = [0, 1]
theta2 = [0, 1]
[reference]
position = ["theta1", "theta2", "0"]
[target]
position = ["1000*theta1", "1000*theta2", "0"]
[shell]
thickness = 0.01
"""


def test_the_same_range_rule_for_a_formula_case():
    case = dataclasses.replace(parse_case(FORMULA, "scaled.toml"), thickness_order="first")  # fast
    design = gs.design(case, grid=(9, 9))
    check = design.checks["stretch_range"]
    assert not design.passed and check["uniform_factor"] == pytest.approx(1000.0)
    assert check["reason"] == (
        "every principal growth stretch is about 1000 (from 1000 to 1000), a uniform factor outside the plausible "
        "range [0.1, 10]: the reference and the target are probably in different units (mm vs m); scale one of "
        "them ([design] stretch_range = [0.1, 10] now; a wider one allows it)")
    # the range the case file allows: the same stretches pass (one design: each takes a second)
    high, low = principal_growth_stretches(design.G0, np.array([0.0, 0.0, 1.0]))
    allowed = stretch_range_check(high, low, (0.5, 2000.0), str)
    assert allowed["passed"] and allowed["reason"] is None and allowed["lambda_max"] == pytest.approx(1000.0)
