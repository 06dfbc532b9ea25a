"""User-facing messages of mesh cases: one line on stderr, nothing on stdout, and vertex and
face numbers that say how they count (docs/guide/meshes.md)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from growshell.cli.main import main
from growshell.errors import GrowshellError
from growshell.geometry.triangle_mesh import NUMBERING, MeshError, check_triangle_mesh
from growshell.growth.mesh_checks import growth_positivity
from growshell.loads import Supports, mesh_clamped_vertices
from growshell.mesh_examples import obj_text, parameter_mesh

ROOT = Path(__file__).resolve().parents[1]


def _plate_saddle_with_a_quad(tmp_path) -> Path:
    """The bundled plate-saddle case, its target's first face made a quad."""
    assert main(["examples", "plate-saddle", "--out", str(tmp_path / "case")]) == 0
    case = tmp_path / "case"
    target = case / "plate-saddle-target.obj"
    lines = target.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("f "))
    used = set(lines[first].split()[1:])
    extra = next(str(k) for k in range(1, 1000) if str(k) not in used)
    lines[first] += f" {extra}"
    target.write_text("\n".join(lines) + "\n")
    return case / "plate-saddle.toml"


def test_quad_in_an_obj_is_one_line_on_stderr_and_nothing_on_stdout(tmp_path):
    case = _plate_saddle_with_a_quad(tmp_path)
    done = subprocess.run([sys.executable, "-m", "growshell", "design", str(case), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""  # libigl's "Failed to cast F to matrix" went to stdout
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and "plate-saddle-target.obj" in lines[0] and "triangle" in lines[0], done.stderr
    assert not (tmp_path / "out").exists()


def _grid():
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (5, 5))
    return np.column_stack([theta, np.zeros(len(theta))]), faces


def test_a_bad_face_is_named_with_its_numbering(tmp_path, capsys):
    V, F = _grid()
    F = F.copy()
    F[3] = [F[3, 0], F[3, 0], F[3, 2]]
    (tmp_path / "ref.obj").write_text(obj_text(V, _grid()[1]))
    (tmp_path / "tgt.obj").write_text(obj_text(V, F))
    (tmp_path / "case.toml").write_text('name = "m"\n[reference]\nmesh = "ref.obj"\n[target]\nmesh = "tgt.obj"\n'
                                        "[shell]\nthickness = 0.02\n")
    code = main(["design", str(tmp_path / "case.toml"), "--out", str(tmp_path / "out"), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "face 3: a repeated vertex" in err and NUMBERING in err
    # face 3 is the OBJ's fourth face line
    assert (tmp_path / "tgt.obj").read_text().splitlines()[len(V) + 3].split()[1:] == [str(v + 1) for v in F[3]]


@pytest.mark.parametrize("change, word", [("nan", "vertex 7"), ("unused", "vertex 25"), ("flat", "face 4")])
def test_every_mesh_check_says_how_it_numbers(change, word):
    V, F = _grid()
    if change == "nan":
        V[7, 2] = np.nan
    elif change == "unused":
        V = np.vstack([V, [[9.0, 9.0, 9.0]]])
    else:
        V[F[4, 2]] = 0.5 * (V[F[4, 0]] + V[F[4, 1]])
    with pytest.raises(MeshError) as info:
        check_triangle_mesh(V, F, "m.obj")
    message = str(info.value)
    assert message.startswith(f"m.obj: {word}") and message.endswith(f"[{NUMBERING}]")


def test_growth_positivity_names_a_vertex_as_a_vertex():
    G = np.tile(np.eye(3), (6, 1, 1))
    G[4] = -np.eye(3)
    with pytest.raises(GrowshellError, match=r"^m\.obj: vertex 4: .*numbered from 0"):
        growth_positivity(G, np.zeros_like(G), 0.02, "vertex", "m.obj")
    with pytest.raises(GrowshellError, match=r"^face 4: "):
        growth_positivity(G, np.zeros_like(G), 0.02)


def test_clamped_vertex_numbers_follow_the_same_numbering():
    _, F = _grid()
    with pytest.raises(GrowshellError, match="a vertex number below 25") as info:
        mesh_clamped_vertices(Supports((25,)), F, 25)
    assert NUMBERING in str(info.value)
    held, words = mesh_clamped_vertices(Supports((0,)), F, 25)  # vertex 0 exists: the first v line
    assert held.tolist() == [0] and words == ["vertex 0"]
