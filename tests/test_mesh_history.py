"""Growth histories of mesh cases (``[growth_path] meshes``, ``path = "blend"``): the case file,
the piecewise-linear members and their checks (no NGSolve)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from growshell.case import load_case
from growshell.errors import CaseFileError, DegenerateSurfaceError, GrowshellError, ShellTooThickError
from growshell.growth.mesh_history import MeshStepGrowth, mesh_history_of
from growshell.mesh_examples import obj_text, parameter_mesh, sample

SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")
NUMBERING = " [vertices and faces numbered from 0 in file order]"
THETA, FACES = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (7, 7))
PLATE = np.column_stack([THETA, np.zeros(len(THETA))])
TARGET = sample(SADDLE, THETA)


def _case(tmp_path, stages=(), s=None, thickness=0.02, simulation="", growth_path=None, reference=PLATE,
          extra=""):
    """A 7 x 7 plate -> saddle mesh case; ``stages``: vertex arrays written as stage-K.obj."""
    (tmp_path / "plate.obj").write_text(obj_text(reference, FACES))
    (tmp_path / "saddle.obj").write_text(obj_text(TARGET, FACES))
    names = []
    for k, vertices in enumerate(stages):
        (tmp_path / f"stage-{k + 1}.obj").write_text(obj_text(vertices, FACES))
        names.append(f'"stage-{k + 1}.obj"')
    text = ('name = "saddle"\n[reference]\nmesh = "plate.obj"\n[target]\nmesh = "saddle.obj"\n'
            f"[shell]\nthickness = {thickness}\n{extra}")
    if simulation:
        text += f"[simulation]\n{simulation}\n"
    if growth_path is not None:
        text += f"[growth_path]\n{growth_path}\n"
    elif stages:
        text += f"[growth_path]\nmeshes = [{', '.join(names)}]\ns = {list(s)}\n"
    (tmp_path / "case.toml").write_text(text)
    return tmp_path / "case.toml"


def _history(case_file, path=None):
    case = load_case(case_file)
    reference, target = case.meshes()
    return mesh_history_of(case, path or case.simulation.path, reference, target)


def _blend(s):
    return (1 - s) * PLATE + s * TARGET


# ------------------------------------------------------------------ the case file
def test_a_growth_path_selects_the_designed_path_and_its_meshes_are_inputs(tmp_path):
    case = load_case(_case(tmp_path, [_blend(0.4), _blend(0.7)], [0.4, 0.7]))
    assert case.simulation.path == "designed" and "path" not in case.simulation.given
    assert case.growth_path.meshes == ("stage-1.obj", "stage-2.obj") and case.growth_path.s == (0.4, 0.7)
    assert {p.name for p in case.input_files()} == {"plate.obj", "saddle.obj", "stage-1.obj", "stage-2.obj"}
    ramp = load_case(_case(tmp_path, [_blend(0.4)], [0.4], simulation='path = "compressible-start"'))
    assert ramp.simulation.path == "compressible-start" and ramp.growth_path is not None
    assert load_case(_case(tmp_path, simulation='path = "blend"')).simulation.path == "blend"
    assert load_case(_case(tmp_path)).growth_path is None


@pytest.mark.parametrize("growth_path, simulation, message", [
    ('meshes = ["stage-1.obj"]\ns = [0.4]\nposition = ["0", "0", "0"]', "",
     "unknown key 'position' in [growth_path] of a mesh case (allowed: meshes, s)"),
    ('meshes = ["stage-1.obj"]', "",
     "missing key 's' in [growth_path] (a mesh case's growth path is meshes = [\"stage.obj\", ...] at s = [...])"),
    ('meshes = []\ns = []', "",
     "growth_path.meshes: expected a non-empty list of mesh files, found [] (simulation.path = \"blend\" is the "
     "straight blend without stages)"),
    ('meshes = ["stage-1.obj", "stage-2.obj"]\ns = [0.4]', "",
     "growth_path.s: expected 2 numbers in a list (one per mesh), found 1"),
    ('meshes = ["stage-1.obj", "stage-2.obj"]\ns = [0.7, 0.4]', "",
     "growth_path.s[1]: 0.4 is not above growth_path.s[0] = 0.7 (expected strictly increasing values)"),
    ('meshes = ["stage-1.obj"]\ns = [1.0]', "", "growth_path.s[0]: expected a number in (0, 1), found 1.0"),
    ('meshes = ["stage-1.obj"]\ns = [true]', "", "growth_path.s[0]: expected a number in (0, 1), found True"),
    ('meshes = ["stage-1.txt"]\ns = [0.5]', "",
     "growth_path.meshes[0]: unknown mesh format '.txt' (supported: .obj, .ply, .stl, .off, .vtu)"),
    (None, 'path = "designed"',
     "simulation.path: \"designed\" needs a [growth_path] table with meshes = [\"stage.obj\", ...] and s = [...]"),
])
def test_a_bad_growth_path_is_one_line_naming_the_field(tmp_path, growth_path, simulation, message):
    with pytest.raises(CaseFileError) as error:
        load_case(_case(tmp_path, growth_path=growth_path, simulation=simulation))
    assert str(error.value) == f"{tmp_path / 'case.toml'}: {message}"


def test_a_stage_needs_the_targets_vertices_and_faces(tmp_path):
    few = _blend(0.7)[:-1]
    case_file = _case(tmp_path, [_blend(0.4)], [0.4], growth_path='meshes = ["stage-1.obj", "stage-2.obj"]\n'
                                                                    's = [0.4, 0.7]')
    (tmp_path / "stage-2.obj").write_text(obj_text(few, FACES[FACES.max(axis=1) < len(few)]))
    with pytest.raises(GrowshellError) as error:
        _history(case_file)
    assert str(error.value) == (f"{case_file}: growth_path.meshes[1]: {tmp_path / 'stage-2.obj'} has 48 vertices, "
                                "the target 49")
    (tmp_path / "stage-2.obj").write_text(obj_text(_blend(0.7), np.roll(FACES, 1, axis=0)))
    with pytest.raises(GrowshellError) as error:
        _history(case_file)
    assert str(error.value) == (f"{case_file}: growth_path.meshes[1]: {tmp_path / 'stage-2.obj'} has face 0 = "
                                f"{FACES[-1].tolist()}, the target {FACES[0].tolist()} (a stage has the target's "
                                f"faces in the same order){NUMBERING}")


# ------------------------------------------------------------------ the members
def test_the_members_are_piecewise_linear_through_the_stages(tmp_path):
    one, two = _blend(0.4) + [0.0, 0.0, 0.05], _blend(0.7) - [0.0, 0.0, 0.05]
    history = _history(_case(tmp_path, [one, two], [0.4, 0.7]))
    assert history.kind == "designed" and np.array_equal(history.knots, [0.0, 0.4, 0.7, 1.0])
    assert np.array_equal(history.positions(0.0), PLATE) and np.array_equal(history.positions(1.0), TARGET)
    assert np.allclose(history.positions(0.4), one, atol=1e-15) and np.allclose(history.positions(0.7), two,
                                                                               atol=1e-15)
    assert np.allclose(history.positions(0.2), 0.5 * (PLATE + one), atol=1e-15)
    assert np.allclose(history.positions(0.55), 0.5 * (one + two), atol=1e-15)
    assert np.allclose(history.positions(0.85), 0.5 * (two + TARGET), atol=1e-15)
    case = load_case(tmp_path / "case.toml")
    reference, target = case.meshes()
    assert np.array_equal(history.normals(0.0), reference.normals)
    assert np.array_equal(history.normals(1.0), target.normals)
    n = history.normals(0.5)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0) and np.all(n[:, 2] > 0.9)
    record = history.as_dict()
    assert [st["s"] for st in record["stages"]] == [0.0, 0.4, 0.7, 1.0]
    assert record["stages"][1]["mesh"].endswith("stage-1.obj") and record["start_motion"]["angle_degrees"] == 0.0
    assert record["growth_per_step"].startswith("sqrt(C(Z))") and record["checks"]["knots"] == [0.0, 0.4, 0.7, 1.0]
    assert record["checks"]["min_area_ratio"] > 0.5 and record["checks"]["thin_shell_min_ratio"] > 0.9


def test_the_blend_is_the_straight_line_and_other_paths_have_no_history(tmp_path):
    case_file = _case(tmp_path, simulation='path = "blend"')
    history = _history(case_file)
    assert history.kind == "blend" and np.allclose(history.positions(0.3), _blend(0.3), atol=1e-15)
    assert history.checks["s_samples"] == 202 and history.checks["principal_growth_stretch_min"] > 0.9
    assert _history(case_file, "compressible-start") is None


def test_the_step_growth_asks_the_region_once_per_s(tmp_path):
    history = _history(_case(tmp_path, simulation='path = "blend"'))
    calls = []

    def growth(vertices, normals):
        calls.append(vertices)
        return np.broadcast_to(np.eye(3), (4, 3, 3)) * (1 + vertices[:, 2].max())

    step = MeshStepGrowth(history, growth)
    G = step(0.5)
    step(0.5)[0, 0, 0] = 7.0          # a copy: the kept one is not changed
    assert len(calls) == 1 and np.allclose(calls[0], _blend(0.5)) and np.array_equal(step(0.5), G)
    step(0.6)
    assert len(calls) == 2


# ------------------------------------------------------------------ the checks
def test_a_stage_that_folds_a_face_over_is_refused_with_its_s_and_face(tmp_path):
    """Face 0 (a corner) turned about its edge (7, 8) onto its neighbours: its area never vanishes,
    but at s = 0.24 its vertex 8's normal lies behind it."""
    up, over = _blend(0.2), _blend(0.4)
    up[0], over[0] = [-2 / 3, -1.0, 1 / 3], [-1 / 3, -1.0, 0.0]
    case_file = _case(tmp_path, [up, over], [0.2, 0.4])
    with pytest.raises(DegenerateSurfaceError) as error:
        _history(case_file)
    assert str(error.value) == (f"{case_file}: growth_path.meshes: the member x_s at s = 0.243781 folds over at "
                                "face 0 (the normal of its vertex 8 lies behind it: the face is turned against its "
                                f"neighbours){NUMBERING}")


def test_a_stage_whose_normals_turn_over_between_samples_is_refused_where_they_do(tmp_path):
    """The plate turned by 180 degrees about the x axis: every member is regular at the samples,
    but between 0 and 0.4 the straight path passes through a line at s = 0.2 (bisected)."""
    case_file = _case(tmp_path, [PLATE * [1.0, -1.0, -1.0]], [0.4])
    with pytest.raises(DegenerateSurfaceError) as error:
        _history(case_file)
    assert str(error.value) == (f"{case_file}: growth_path.meshes: the member x_s at s = 0.2 is singular at face 0 "
                                f"(its normal turns over: zero area){NUMBERING}")


def test_a_stage_too_curved_for_the_thickness_is_refused(tmp_path):
    """A dent 1.5 deep at the centre vertex 24 of a shell 2h = 0.5: the normals around it
    converge within the shell (the blend of the same case is admissible)."""
    dented = _blend(0.4)
    dented[24, 2] -= 1.5
    _history(_case(tmp_path, thickness=0.5, simulation='path = "blend"'))
    case_file = _case(tmp_path, [dented], [0.4], thickness=0.5)
    with pytest.raises(ShellTooThickError) as error:
        _history(case_file)
    message = str(error.value)
    assert re.fullmatch(re.escape(f"{case_file}: shell.thickness: 2h = 0.5 is too thick for the member x_s at s = ")
                        + r"0\.\d+ of growth_path\.meshes \(1 - kappa Z = -[\d.e-]+ <= 0 at Z = 2h, face \d+, vertex "
                        r"\d+\)" + re.escape(NUMBERING), message), message
    s = float(re.search(r"at s = ([\d.]+)", message).group(1))
    assert 0.2 < s <= 0.4


def test_a_member_without_positive_growth_through_the_thickness_is_refused(tmp_path):
    """A dome (normals diverging) flattened into a plate, first order in Z: the stretch
    ``1 - kappa Z`` of ``U0 + Z U1`` turns negative through a shell this thick."""
    dome = PLATE.copy()
    dome[:, 2] = -0.6 * (THETA ** 2).sum(axis=1)
    (tmp_path / "plate.obj").write_text(obj_text(dome, FACES))
    case_file = _case(tmp_path, thickness=1.2, simulation='path = "blend"', reference=dome,
                      extra='[design]\nthickness_order = "first"\n')
    case = load_case(case_file)
    reference, _ = case.meshes()
    flat = type(reference)(PLATE, FACES, source="plate")
    with pytest.raises(GrowshellError) as error:
        mesh_history_of(case, "blend", reference, flat)
    assert re.fullmatch(re.escape(f'{case_file}: simulation.path = "blend": the growth of the member x_s at s = ')
                        + r"0\.\d+ has a principal stretch -?[\d.e-]+ <= 0 through the thickness at face \d+"
                        + re.escape(NUMBERING), str(error.value)), str(error.value)
