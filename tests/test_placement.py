"""``[shell] placement``: the surfaces as the shell's base (0 <= Z <= 2h) or its mid-surface
(-h <= Z <= h), in the design, its checks and its files (formula and mesh cases)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import growshell as gs
from growshell.cli.main import main
from growshell.errors import CaseFileError, ShellTooThickError
from growshell.geometry.placement import thickness_factors, z_bottom, z_ends, z_label
from growshell.mesh_examples import obj_text, parameter_mesh, sample

#: a half cylinder of radius 1 into one of radius 2 (curvature lines: Eq:GT1), normals outward
OUTWARD = """name = "tube"
[domain]
theta1 = [0.0, "pi"]
theta2 = [0.0, 1.0]
[reference]
position = ["cos(theta1)", "sin(theta1)", "theta2"]
[target]
position = ["2*cos(theta1)", "2*sin(theta1)", "theta2"]
[shell]
thickness = THICKNESS
"""
#: into a cylinder of radius 1/2 (hoop growth (1/2 + Z)/(1 + Z): positive for every Z > -1/2)
SHRINK = OUTWARD.replace('"2*cos(theta1)", "2*sin(theta1)"', '"0.5*cos(theta1)", "0.5*sin(theta1)"')
#: the same cylinders with their normals pointing to the axis (kappa = +1/R)
INWARD = OUTWARD.replace('"sin(theta1)"', '"-sin(theta1)"').replace('"2*sin(theta1)"', '"-2*sin(theta1)"')


def _case(template: str, thickness: float, placement: str | None = None) -> gs.Case:
    text = template.replace("THICKNESS", repr(thickness))
    if placement is not None:
        text += f'placement = "{placement}"\n'
    return gs.parse_case(text, source="tube.toml")


def _hoop(design, Zv: float) -> np.ndarray:
    """``e . G(Z) e`` along the hoop direction ``e = s,1 / |s,1|`` of :data:`OUTWARD` (the exact growth)."""
    T1, T2 = design.grid
    e = np.stack([-np.sin(T1), np.cos(T1), 0 * T1], axis=-1)
    G = design.exact.G(T1, T2, np.full(T1.shape, Zv))
    return np.einsum("...i,...ij,...j->...", e, G, e)


def test_the_interval_and_its_labels():
    assert z_bottom(0.2) == 0.0 and z_bottom(0.2, "middle") == pytest.approx(-0.1)
    assert z_ends(0.2) == (0.0, 0.2) and z_ends(0.2, -0.1) == (-0.1, 0.0, 0.1)
    assert [z_label(Z, 0.2) for Z in (0.0, 0.2, -0.1, 0.1, 0.05)] == ["Z = 0", "Z = 2h", "Z = -h", "Z = h", "Z = 0.05"]
    # 1 - kappa Z at both faces: a cylinder of curvature +1, 2h = 1.2
    factor, at = thickness_factors(np.array([1.0]), np.array([0.0]), 1.2, 0.0)
    assert factor[0] == pytest.approx(-0.2) and at[0] == pytest.approx(1.2)
    factor, at = thickness_factors(np.array([1.0]), np.array([0.0]), 1.2, -0.6)
    assert factor[0] == pytest.approx(0.4) and at[0] == pytest.approx(0.6)
    with pytest.raises(ValueError, match="shell.placement"):
        z_bottom(0.2, "top")


def test_the_case_reads_and_writes_placement():
    assert _case(OUTWARD, 0.02).placement == "base" and _case(OUTWARD, 0.02).z_bottom == 0.0
    case = _case(OUTWARD, 0.02, "middle")
    assert case.placement == "middle" and case.z_bottom == pytest.approx(-0.01)
    from growshell.growth.design_files import case_toml

    assert gs.parse_case(case_toml(case), "tube.toml") == case
    with pytest.raises(CaseFileError) as error:
        _case(OUTWARD, 0.02, "centre")
    message = str(error.value)
    assert message.startswith("tube.toml: shell.placement: expected one of 'base', 'middle'") and "\n" not in message
    assert message.endswith("found 'centre'")


def test_a_mid_surface_design_is_exact_through_minus_h_to_h():
    """Cylinder R = 1 -> R = 2 on its mid-surface, 2h = 0.4: the hoop growth is (2 + Z)/(1 + Z) for
    Z in [-h, h] (by hand), G^T G the target shell metric at -h, 0 and h (the built-in check), and
    the first-order parts G0, G1 (about Z = 0) are the base placement's."""
    base = gs.design(_case(OUTWARD, 0.4), grid=(9, 5))
    middle = gs.design(_case(OUTWARD, 0.4, "middle"), grid=(9, 5))
    assert middle.passed and base.passed
    check = middle.checks["metric_exact"]
    assert {"Z=-0.2", "Z=0", "Z=0.2"} <= set(check) and "Z=0.4" not in check
    assert max(v for k, v in check.items() if k.startswith("Z=")) < 1e-13
    for Zv in (-0.2, -0.1, 0.0, 0.2):
        assert np.allclose(_hoop(middle, Zv), (2 + Zv) / (1 + Zv), rtol=1e-12)
    assert np.array_equal(middle.G0, base.G0) and np.array_equal(middle.G1, base.G1)
    stretch = middle.checks["validity"]["principal_growth_stretch_max"]   # of G0 + Z G1: hoop 2 - Z
    assert set(stretch) == {"Z=-h", "Z=0", "Z=h"}
    assert stretch["Z=-h"] == pytest.approx(2.2, rel=1e-9) and stretch["Z=0"] == pytest.approx(2.0, rel=1e-9)
    assert set(base.checks["validity"]["principal_growth_stretch_max"]) == {"Z=0", "Z=2h"}


def test_the_mid_surface_shell_is_the_base_shell_of_the_offset_surfaces():
    """The same body two ways: mid-surfaces of radii 1 and 2, or bases of radii 1 - h and 2 - h
    (normals outward): the exact growth at the same material point is the same tensor."""
    h = 0.15
    middle = gs.design(_case(OUTWARD, 2 * h, "middle"), grid=(9, 5))
    offset = OUTWARD.replace('"cos(theta1)", "sin(theta1)"', f'"{1 - h}*cos(theta1)", "{1 - h}*sin(theta1)"')
    offset = offset.replace('"2*cos(theta1)", "2*sin(theta1)"', f'"{2 - h}*cos(theta1)", "{2 - h}*sin(theta1)"')
    based = gs.design(gs.parse_case(offset.replace("THICKNESS", repr(2 * h))), grid=(9, 5))
    T1, T2 = middle.grid
    for Zv in (-h, 0.0, 0.5 * h, h):
        assert np.allclose(middle.exact.G(T1, T2, np.full(T1.shape, Zv)),
                           based.exact.G(T1, T2, np.full(T1.shape, Zv + h)), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("template, thickness, placement, fits", [
    (INWARD, 1.2, "base", "middle"),      # 1 - Z at Z = 2h = 1.2: -0.2; on the mid-surface 1 - 0.6 > 0
    (SHRINK, 2.4, "middle", "base"),      # 1 + Z at Z = -h = -1.2: -0.2; on the base 1 + Z > 0
    (INWARD, 2.4, "base", None),          # too thick either way: no way out named
])
def test_a_shell_too_thick_names_the_placement_that_fits(template, thickness, placement, fits):
    with pytest.raises(ShellTooThickError) as error:
        gs.design(_case(template, thickness, placement), grid=(9, 5))
    message = str(error.value)
    assert message.startswith("tube.toml: shell.thickness: 2h = ") and "\n" not in message
    assert ("Z = 2h" if placement == "base" else "Z = -h") in message
    if fits is None:
        assert "placement" not in message
    else:
        assert f'it fits with [shell] placement = "{fits}"' in message
        assert gs.design(_case(template, thickness, fits), grid=(9, 5)).passed


def _cylinder_meshes(tmp_path, radius_ref: float, radius_tgt: float, n: int = 9) -> None:
    """Half cylinders of the two radii, wound so that their normals point to the axis."""
    theta, faces = parameter_mesh(((0.0, np.pi), (0.0, 1.0)), (n, n))
    for name, R in (("reference", radius_ref), ("target", radius_tgt)):
        pts = sample((f"{R}*cos(theta1)", f"-{R}*sin(theta1)", "theta2"), theta)
        (tmp_path / f"{name}.obj").write_text(obj_text(pts, faces))


def _mesh_case(tmp_path, thickness: float, placement: str | None) -> gs.MeshCase:
    text = ('name = "body"\n[reference]\nmesh = "reference.obj"\n[target]\nmesh = "target.obj"\n'
            f'[shell]\nthickness = {thickness}\n' + (f'placement = "{placement}"\n' if placement else ""))
    (tmp_path / "case.toml").write_text(text)
    return gs.load_case(tmp_path / "case.toml")


def test_a_mesh_shell_centred_on_its_surface_as_a_car_bodys(tmp_path):
    """A mesh whose normals point to the centre of curvature (kappa 2h = 1.2 on the reference):
    refused on the base, naming placement = "middle", designed on the mid-surface with G^T G the
    target shell metric at -h, 0 and h, and the summary saying where the shell lies."""
    _cylinder_meshes(tmp_path, 1.0, 1.1)
    reference = _mesh_case(tmp_path, 0.02, None).meshes()[0]
    towards_axis = -reference.vertices * np.array([1.0, 1.0, 0.0])
    assert np.all(np.einsum("ij,ij->i", reference.normals, towards_axis) > 0.99)
    with pytest.raises(ShellTooThickError) as error:
        gs.design(_mesh_case(tmp_path, 1.2, None))
    message = str(error.value)
    assert "the reference shell of thickness 1.2 folds over" in message and "at Z = 2h" in message
    assert 'it fits with [shell] placement = "middle"' in message and "\n" not in message
    design = gs.design(_mesh_case(tmp_path, 1.2, "middle"))
    assert design.passed
    exact = design.checks["metric_exact"]
    assert {"Z=-0.6", "Z=0", "Z=0.6"} <= set(exact) and max(v for k, v in exact.items() if k.startswith("Z=")) < 1e-12
    assert main(["design", str(tmp_path / "case.toml"), "--out", str(tmp_path / "out"), "--no-figures"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["placement"] == "middle" and summary["z_interval"] == [-0.6, 0.6]


def test_growth_z_csv_spans_the_shell(tmp_path):
    """``growth_z.csv``'s Z column runs over [-h, h] for a mid-surface and the hoop growth there is
    (2 + Z)/(1 + Z)."""
    case_file = tmp_path / "tube.toml"
    case_file.write_text(OUTWARD.replace("THICKNESS", "0.4") + 'placement = "middle"\n')
    assert main(["design", str(case_file), "--out", str(tmp_path / "out"), "--no-figures"]) == 0
    with open(tmp_path / "out" / "growth_z.csv") as fh:
        rows = list(csv.DictReader(fh))
    Zs = sorted({float(r["Z"]) for r in rows})
    assert Zs[0] == pytest.approx(-0.2) and Zs[-1] == pytest.approx(0.2) and 0.0 in Zs
    row = next(r for r in rows if float(r["Z"]) == pytest.approx(-0.2) and float(r["theta1"]) == 0.0)
    assert float(row["G_yy"]) == pytest.approx((2 - 0.2) / (1 - 0.2), rel=1e-12)   # the hoop at theta1 = 0 is y
