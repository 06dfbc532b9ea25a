"""Tests of growshell.io: growth tables, JSON, VTU (output directories: test_atomic.py)."""

from __future__ import annotations

import dataclasses
import json
import math

import meshio
import numpy as np
import pytest

from growshell.errors import GrowshellError
from growshell.io import (
    GROWTH_COLUMNS,
    OutputExistsError,
    TableFormatError,
    read_growth_table,
    write_grid_tables,
    write_growth_table,
    write_json,
    write_structured_surface_vtu,
    write_surfaces_vtu,
)
from growshell.api import save_design

EXPECTED_HEADER = (
    "theta1,theta2,"
    "G0_xx,G0_xy,G0_xz,G0_yx,G0_yy,G0_yz,G0_zx,G0_zy,G0_zz,"
    "G1_xx,G1_xy,G1_xz,G1_yx,G1_yy,G1_yz,G1_zx,G1_zy,G1_zz,"
    "lambda1_0,eta1"
)


@pytest.fixture
def design():
    """A 5 x 4 grid with awkward doubles (no short decimal form, tiny, huge, -0.0)."""
    rng = np.random.default_rng(1)
    theta1 = np.linspace(0.0, math.pi, 5)
    theta2 = np.linspace(-1.0 / 3.0, 2.0, 4)
    G0 = rng.standard_normal((5, 4, 3, 3)) * 10.0 ** rng.integers(-300, 300, (5, 4, 3, 3))
    G1 = rng.standard_normal((5, 4, 3, 3)) / 7.0
    G1[0, 0, 0, 0] = -0.0
    G1[1, 2, 2, 1] = 5e-324
    fields = {"lambda1_0": 1.0 + rng.random((5, 4)) / 3.0, "eta1": rng.random((5, 4)) * math.e}
    return theta1, theta2, G0, G1, fields


def test_growth_table_header_and_rows(tmp_path, design):
    theta1, theta2, G0, G1, fields = design
    csv, npz = write_growth_table(tmp_path / "g.csv", tmp_path / "g.npz", theta1, theta2, G0, G1, fields)
    lines = csv.read_text().splitlines()
    assert lines[0] == EXPECTED_HEADER
    assert len(lines) == 1 + 5 * 4
    # theta1 slowest: second row is (theta1[0], theta2[1]); row 5 starts theta1[1].
    row1 = [float(v) for v in lines[2].split(",")]
    assert row1[:2] == [theta1[0], theta2[1]]
    assert [float(v) for v in lines[5].split(",")][:2] == [theta1[1], theta2[0]]
    assert row1[2:11] == list(G0[0, 1].ravel())
    assert GROWTH_COLUMNS == tuple(EXPECTED_HEADER.split(",")[:20])


def test_growth_table_round_trip_is_exact(tmp_path, design):
    theta1, theta2, G0, G1, fields = design
    write_growth_table(tmp_path / "g.csv", tmp_path / "g.npz", theta1, theta2, G0, G1, fields)
    back = read_growth_table(tmp_path / "g.csv")
    assert np.array_equal(back["theta1"], theta1) and np.array_equal(back["theta2"], theta2)
    assert np.array_equal(back["G0"], G0) and np.array_equal(back["G1"], G1)
    assert np.signbit(back["G1"][0, 0, 0, 0]) and back["G1"][1, 2, 2, 1] == 5e-324
    assert list(back["fields"]) == ["lambda1_0", "eta1"]
    for name, value in fields.items():
        assert np.array_equal(back["fields"][name], value)


def test_growth_table_npz(tmp_path, design):
    theta1, theta2, G0, G1, fields = design
    _, npz = write_growth_table(tmp_path / "g.csv", tmp_path / "g.data", theta1, theta2, G0, G1, fields)
    assert npz.name == "g.data" and npz.exists()
    with np.load(npz) as data:
        assert data.files == ["theta1", "theta2", "G0", "G1", "lambda1_0", "eta1"]
        assert data["G0"].shape == (5, 4, 3, 3) and np.array_equal(data["G0"], G0)
        assert np.array_equal(data["G1"], G1) and np.array_equal(data["theta2"], theta2)
        assert np.array_equal(data["eta1"], fields["eta1"])


def test_growth_table_rejects_bad_input(tmp_path, design):
    theta1, theta2, G0, G1, fields = design
    with pytest.raises(ValueError, match="G1"):
        write_growth_table(tmp_path / "g.csv", tmp_path / "g.npz", theta1, theta2, G0, G1[:, :3], fields)
    with pytest.raises(ValueError, match="field name"):
        write_growth_table(tmp_path / "g.csv", tmp_path / "g.npz", theta1, theta2, G0, G1, {"a,b": fields["eta1"]})
    with pytest.raises(ValueError, match="clashes"):
        write_growth_table(tmp_path / "g.csv", tmp_path / "g.npz", theta1, theta2, G0, G1, {"G0": fields["eta1"]})


def test_read_growth_table_rejects_foreign_csv(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(TableFormatError, match="x.csv"):
        read_growth_table(path)


def test_grid_tables_layout(tmp_path, design):
    theta1, theta2, G0, G1, _ = design
    files = write_grid_tables(tmp_path / "abaqus", theta1, theta2, {"G0": G0, "G1": G1}, "cartesian")
    assert [p.name for p in files[:3]] == ["G0_11.csv", "G0_12.csv", "G0_13.csv"]
    assert len(files) == 18 and files[-1].name == "G1_33.csv"
    assert "cartesian" in (tmp_path / "abaqus" / "README.txt").read_text()
    rows = [line.split(",") for line in (tmp_path / "abaqus" / "G0_23.csv").read_text().splitlines()]
    assert rows[0][0] == "theta1\\theta2"
    assert [float(v) for v in rows[0][1:]] == list(theta2)
    matrix = np.array([[float(v) for v in row] for row in rows[1:]])
    assert np.array_equal(matrix[:, 0], theta1) and np.array_equal(matrix[:, 1:], G0[:, :, 1, 2])


# --------------------------------------------------------------------------- JSON
def test_write_json_numpy_and_nan(tmp_path):
    data = {
        "n": np.int64(3), "x": np.float32(0.5), "ok": np.bool_(True), "nan": float("nan"),
        "inf": np.inf, "vec": np.array([1.0, np.nan, 2.5]), "grid": np.arange(4).reshape(2, 2),
        "nested": [{"p": tmp_path}, (np.float64(-1.25),)], 7: "int key",
    }
    path = write_json(tmp_path / "d.json", data)
    text = path.read_text()
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict constant {c}"))
    assert back["n"] == 3 and back["x"] == 0.5 and back["ok"] is True
    assert back["nan"] is None and back["inf"] is None and back["vec"] == [1.0, None, 2.5]
    assert back["grid"] == [[0, 1], [2, 3]] and back["nested"] == [{"p": str(tmp_path)}, [-1.25]]
    assert back["7"] == "int key" and text.endswith("}\n") and "\n  " in text


def test_write_json_rejects_complex(tmp_path):
    with pytest.raises(TypeError):
        write_json(tmp_path / "d.json", {"z": np.complex128(1j)})


# --------------------------------------------------------------------------- VTU
def _cylinder(n1=6, n2=4):
    t1 = np.linspace(0.0, math.pi, n1)
    t2 = np.linspace(0.0, 2.0, n2)
    T1, T2 = np.meshgrid(t1, t2, indexing="ij")
    return t1, t2, np.stack([np.cos(T1), np.sin(T1), T2], axis=-1)


def test_surfaces_vtu_readable(tmp_path):
    t1, t2, cyl = _cylinder()
    plate = np.stack([*np.meshgrid(t1, t2, indexing="ij"), np.zeros((6, 4))], axis=-1)
    G = np.broadcast_to(np.arange(9.0).reshape(3, 3), (6, 4, 3, 3))
    point_data = {"lambda1": cyl[..., 0] + 2.0, "normal": cyl, "G0": G}
    path = write_surfaces_vtu(tmp_path / "base_surfaces.vtu", {"reference": plate, "target": cyl}, point_data,
                              theta1=t1, theta2=t2)
    mesh = meshio.read(path)
    assert mesh.points.shape == (2 * 24, 3)
    assert np.array_equal(mesh.points[:24], plate.reshape(-1, 3)) and np.array_equal(mesh.points[24:], cyl.reshape(-1, 3))
    quads = mesh.cells_dict["quad"]
    assert quads.shape == (2 * 5 * 3, 4) and quads.max() == 47
    assert list(quads[0]) == [0, 4, 5, 1]
    pd = mesh.point_data
    assert set(pd) == {"surface_id", "theta1", "theta2", "lambda1", "normal", "G0"}
    assert list(np.unique(pd["surface_id"])) == [0, 1] and pd["surface_id"][24] == 1
    assert pd["G0"].shape == (48, 9) and np.array_equal(pd["G0"][30], np.arange(9.0))
    assert pd["normal"].shape == (48, 3)
    assert np.array_equal(pd["lambda1"][24:], pd["lambda1"][:24])
    assert pd["theta1"][5] == t1[1] and pd["theta2"][5] == t2[1]


def test_structured_surface_vtu_readable(tmp_path):
    t1, t2, cyl = _cylinder(5, 3)
    path = write_structured_surface_vtu(tmp_path / "s.vtu", cyl, {"z": cyl[..., 2]})
    mesh = meshio.read(path)
    assert mesh.points.shape == (15, 3) and mesh.cells_dict["quad"].shape == (8, 4)
    assert set(mesh.point_data) == {"z"} and np.array_equal(mesh.point_data["z"], cyl[..., 2].ravel())


def test_vtu_rejects_mismatched_grids(tmp_path):
    _, _, cyl = _cylinder()
    with pytest.raises(ValueError, match="grid"):
        write_surfaces_vtu(tmp_path / "x.vtu", {"a": cyl, "b": cyl[:, :3]}, {})
    with pytest.raises(ValueError, match="reserved"):
        write_surfaces_vtu(tmp_path / "x.vtu", {"a": cyl}, {"surface_id": cyl[..., 0]})


# --------------------------------------------------------------------------- design directories
def _example(name: str) -> str:
    from importlib import resources

    return (resources.files("growshell") / "examples" / f"{name}.toml").read_text()


@pytest.fixture(scope="module")
def saved_design(tmp_path_factory):
    from growshell.case import parse_case
    from growshell.growth.design import design as make_design

    result = make_design(parse_case(_example("morning-glory"), source="morning-glory.toml"), grid=(9, 7))
    return result, save_design(result, tmp_path_factory.mktemp("d") / "morning-glory", figures=False)


def test_design_read_gives_back_the_saved_design(saved_design):
    from growshell.growth.result import Design

    result, directory = saved_design
    assert (directory / "case.toml").read_text() == _example("morning-glory")  # comments kept
    back = Design.read(directory)
    assert back.case.source == str(directory / "case.toml")  # messages name the file that is there
    assert back.case == dataclasses.replace(result.case, source=back.case.source)
    assert back.scheme == "special" and back.passed
    for name in ("theta1", "theta2", "G0", "G1"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    assert set(back.fields) == set(result.fields)
    for name, value in result.fields.items():
        np.testing.assert_array_equal(back.fields[name], value)
    assert back.checks["metric"] == pytest.approx(result.checks["metric"])
    assert back.functions is None and back.G0_symbolic is None and back.G_exact is None
    np.testing.assert_allclose(back.surfaces["target"], result.surfaces["target"], atol=1e-15)


def test_design_read_with_a_case_checks_its_domain(saved_design, tmp_path):
    from growshell.case import parse_case
    from growshell.growth.result import Design

    result, directory = saved_design
    assert Design.read(directory, case=result.case).case is result.case
    other = parse_case(_example("morning-glory").replace("4.0]", "5.0]"), source="other.toml")
    with pytest.raises(GrowshellError, match=r"growth.npz: grid \[0, 3.14159\] x \[0, 4\] does not cover the case "
                                             r"domain \[0, 3.14159\] x \[0, 5\]$"):
        Design.read(directory, case=other)


def test_design_read_with_a_case_of_another_target_is_refused(saved_design):
    from growshell.case import parse_case
    from growshell.growth.result import Design

    result, directory = saved_design
    text = result.case.text
    other = parse_case(text.replace("thickness = 0.02", "thickness = 0.04"), source="thicker.toml")
    with pytest.raises(GrowshellError, match=r": designed for another thickness than thicker.toml \(run growshell "
                                             r"design again\)$"):
        Design.read(directory, case=other)


def test_design_save_refuses_a_foreign_directory(saved_design, tmp_path):
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep me")
    with pytest.raises(OutputExistsError):
        save_design(saved_design[0], foreign, figures=False)
    assert (foreign / "thesis.tex").read_text() == "keep me" and len(list(foreign.iterdir())) == 1


@pytest.mark.parametrize("damage, file", [
    (lambda d: (d / "case.toml").unlink(), "case.toml"),
    (lambda d: (d / "growth.npz").write_bytes(b"not a zip"), "growth.npz"),
    (lambda d: (d / "summary.json").write_text("{"), "summary.json"),
    (lambda d: (d / "case.toml").write_text(_example("morning-glory").replace("4.0]", "5.0]")), "growth.npz"),
])
def test_design_read_errors_are_one_line_naming_the_file(saved_design, tmp_path, damage, file):
    import shutil

    from growshell.growth.result import Design

    copy = tmp_path / "copy"
    shutil.copytree(saved_design[1], copy)
    damage(copy)
    with pytest.raises(GrowshellError) as caught:
        Design.read(copy)
    assert str(caught.value).startswith(f"{copy / file}: ") and "\n" not in str(caught.value)


def test_case_toml_writes_a_changed_case_from_its_fields():
    from growshell.case import parse_case
    from growshell.growth.design_files import case_toml

    case = parse_case(_example("apple"), "apple.toml")
    assert case_toml(case) == case.text
    changed = dataclasses.replace(case, thickness=0.5)
    assert parse_case(case_toml(changed), case.source) == changed


def test_design_save_replaces_its_own_output_and_keeps_the_case_file(saved_design, tmp_path):
    import shutil

    from growshell.case import load_case
    from growshell.growth.result import Design

    result, directory = saved_design
    again = save_design(result, tmp_path / "again", figures=False)
    assert save_design(result, again, figures=False) == again  # an earlier design output: replaced
    home = tmp_path / "home"
    home.mkdir()
    shutil.copy(again / "case.toml", home / "mine.toml")
    mine = Design.read(again, case=load_case(home / "mine.toml"))
    with pytest.raises(OutputExistsError):
        save_design(mine, home, figures=False, force=True)  # never the directory of the case file
    assert (home / "mine.toml").is_file()
