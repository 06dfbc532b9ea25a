"""Layered programs simulated (NGSolve, small meshes): the Timoshenko bilayer, a program whose
bounds do not bind, the optimisation of a program (it recovers the bending the plain layer
averages lose; it stops where the bounds bind and says where), the command line
(docs/guide/fabrication.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from growshell.fabrication.paths import grid_faces
from growshell.fabrication.program import project_design
from growshell.fabrication.settings import settings_of_case
from growshell.mesh_examples import obj_text, parameter_mesh

pytestmark = pytest.mark.needs_ngsolve

#: The strip: length 1, width 0.2, thickness 2h = 0.05 (L / 2h = 20), mismatch EPS between its halves.
THICKNESS, EPS = 0.05, 1e-3


def _strip_case(tmp_path, n1=11, n2=3):
    theta, _ = parameter_mesh(((0.0, 1.0), (0.0, 0.2)), (n1, n2))
    plate = np.column_stack([theta, np.zeros(len(theta))])
    (tmp_path / "strip.obj").write_text(obj_text(plate, grid_faces(n1, n2)))
    (tmp_path / "strip.toml").write_text(
        'name = "strip"\n[reference]\nmesh = "strip.obj"\n[target]\nmesh = "strip.obj"\n'
        f'[shell]\nthickness = {THICKNESS}\n[simulation]\norder = 3\nlayers = 2\npath = "from-target"\n'
        '[fabrication]\nlayers = 2\ngrowth = "orthotropic"\nstretch_along = [0.9, 1.1]\nstretch_across = [0.9, 1.1]\n')
    return tmp_path / "strip.toml"


def _curvature(points: np.ndarray) -> tuple[float, float]:
    """``(kappa_x, kappa_y)`` of a quadric fitted to nearly flat points in their own best plane."""
    centred = points - points.mean(axis=0)
    frame = np.linalg.svd(centred, full_matrices=False)[2]
    q = centred @ frame.T
    x, y = q[:, 0], q[:, 1]
    A = np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y])
    c = np.linalg.lstsq(A, q[:, 2], rcond=None)[0]
    return 2 * abs(c[3]), 2 * abs(c[5])


@pytest.mark.slow
def test_uniform_bilayer_strip_curls_to_the_timoshenko_curvature(tmp_path):
    """Equal layers and moduli, growth 1 -+ EPS/2 along the strip: kappa = 3 EPS / (2 2h)."""
    import growshell as gs
    from growshell.fabrication.verify import simulate_program

    case = gs.load_case(_strip_case(tmp_path))
    design = gs.design(case)
    program = project_design(design, settings_of_case(case))
    nf = program.n_points
    program = program.with_layers(np.array([[1 - EPS / 2] * nf, [1 + EPS / 2] * nf]), np.ones((2, nf)),
                                  np.broadcast_to([1.0, 0.0, 0.0], (2, nf, 3)))
    sim = simulate_program(design, program, case.simulation)
    assert sim.summary["converged"]
    kappa_x, kappa_y = _curvature(sim.base_positions)
    theory = 3 * EPS / (2 * THICKNESS)
    assert abs(kappa_x / theory - 1) < 0.02, (kappa_x, theory)
    assert kappa_y < 0.05 * theory        # no Poisson curl across: the mismatch is uniaxial


@pytest.mark.slow
def test_bilayer_of_a_plate_bent_into_an_arc_keeps_its_bending_by_the_moments(tmp_path):
    """Plate -> cylinder arc of radius R (bending only, ``G = 1 - Z/R`` along it): the layer
    averages of a bilayer keep 3/4 of the curvature (Timoshenko), the moment-matched layers all of it."""
    import growshell as gs
    from growshell.fabrication.paths import grid_faces as faces_of

    radius, n1, n2 = 5.0, 11, 3
    theta, _ = parameter_mesh(((0.0, 1.0), (0.0, 0.2)), (n1, n2))
    x, y = theta[:, 0], theta[:, 1]
    F = faces_of(n1, n2)
    (tmp_path / "strip.obj").write_text(obj_text(np.column_stack([x, y, 0 * x]), F))
    (tmp_path / "arc.obj").write_text(obj_text(np.column_stack([radius * np.sin(x / radius), y,
                                                                radius * (1 - np.cos(x / radius))]), F))
    (tmp_path / "arc.toml").write_text(
        'name = "arc"\n[reference]\nmesh = "strip.obj"\n[target]\nmesh = "arc.obj"\n'
        f'[shell]\nthickness = {THICKNESS}\n[simulation]\norder = 3\npath = "from-target"\n')
    design = gs.design(gs.load_case(tmp_path / "arc.toml"))
    kappa, errors = {}, {}
    for projection in ("average", "moments"):
        fab = gs.fabricate(design, layers=2, growth="orthotropic", stretch_along=(0.5, 2.0), stretch_across=(0.5, 2.0),
                           projection=projection, ideal=False, optimise=False)
        kappa[projection] = _curvature(fab.verification.base_positions)[0] * radius
        errors[projection] = fab.shape_error
    assert abs(kappa["average"] - 0.75) < 0.01 and abs(kappa["moments"] - 1.0) < 0.01, kappa
    assert errors["moments"] < errors["average"] / 10


def _stereographic_cap(tmp_path, n=7, radius=2.0):
    """Plate [-0.5, 0.5]^2 -> the sphere of ``radius`` by the inverse stereographic map: a conformal
    target (isotropic G0 up to the mesh), bent upwards."""
    theta, faces = parameter_mesh(((-0.5, 0.5), (-0.5, 0.5)), (n, n))
    u, v = theta[:, 0], theta[:, 1]
    s, four = u * u + v * v, 4 * radius ** 2
    cap = np.column_stack([four * u, four * v, 2 * radius * s]) / (four + s)[:, None]
    (tmp_path / "plate.obj").write_text(obj_text(np.column_stack([theta, np.zeros(len(theta))]), faces))
    (tmp_path / "cap.obj").write_text(obj_text(cap, faces))
    (tmp_path / "cap.toml").write_text(
        'name = "cap"\n[reference]\nmesh = "plate.obj"\n[target]\nmesh = "cap.obj"\n[shell]\nthickness = 0.02\n'
        '[simulation]\norder = 2\npath = "from-target"\n')
    return tmp_path / "cap.toml"


@pytest.mark.slow
def test_a_program_within_its_bounds_reproduces_the_designed_shape(tmp_path):
    """Plate -> shallow cap: orthotropic programs with bounds that never bind.  The layered
    growth is constant per face and layer (the design's varies within a face and through the
    thickness): the shape error falls with the layers, and the bilayer is several times better
    than one layer (which has no bending growth)."""
    import growshell as gs

    case = gs.load_case(_stereographic_cap(tmp_path))
    design = gs.design(case)
    errors = {}
    for layers in (1, 2, 4):
        fab = gs.fabricate(design, layers=layers, growth="orthotropic", stretch_along=(0.5, 2.0),
                           stretch_across=(0.5, 2.0), ideal=layers == 1, optimise=False)
        assert max(b["any"] for b in fab.program.binding) == 0.0
        errors[layers] = fab.shape_error
        if layers == 1:
            errors["ideal"] = fab.summary["shape_error"]["ideal"]["rms"]
    assert errors["ideal"] < 1e-6
    assert errors[2] < errors[1] / 3 and errors[4] <= errors[2] * 1.05
    assert errors[4] < 2e-3, errors


def _flat_case(tmp_path, simulation: str = ""):
    case = _strip_case(tmp_path, n1=6, n2=2)
    text = case.read_text().replace("order = 3", "order = 2").replace('path = "from-target"',
                                                                       'path = "from-target"\n' + simulation)
    case.write_text(text)     # a flat target: the stress-free design is the identity, G = I
    return case


@pytest.mark.slow
def test_cli_fabricates_and_passes(tmp_path, capsys):
    """``growshell fabricate``: the files, the verdict line, exit 0 within the tolerance."""
    from growshell.cli.main import main
    from growshell.fabrication.paths import read_path_file

    case = _flat_case(tmp_path)
    assert main(["fabricate", str(case), "--out", str(tmp_path / "out"), "--no-progress", "--no-ideal"]) == 0
    err = capsys.readouterr().err
    assert "strip: PASSED: program shape error RMS" in err
    out = tmp_path / "out"
    summary = json.loads((out / "fabrication.json").read_text())
    assert summary["passed"] and summary["shape_error"]["program"]["rms"] < 1e-8
    assert (out / "verification" / "simulation.json").is_file() and (out / "layer_2.svg").is_file()
    assert all(len(line) >= 2 for line in read_path_file(out / "layer_1.path"))


@pytest.mark.slow
def test_cli_exit_3_beyond_the_tolerance(tmp_path, capsys):
    from growshell.cli.main import main

    case = _flat_case(tmp_path, "shape_tolerance = 1e-30")
    assert main(["fabricate", str(case), "--out", str(tmp_path / "out"), "--no-progress", "--no-ideal",
                 "--no-optimise"]) == 3       # (round-off cannot be optimised below 1e-30)
    assert "FAILED" in capsys.readouterr().err
    summary = json.loads((tmp_path / "out" / "fabrication.json").read_text())
    assert summary["optimisation"]["done"] is False and summary["shape_error"]["optimised"] is None


ARC_FORMULA = """name = "bent"
[domain]
theta1 = [0.0, 1.0]
theta2 = [0.0, 0.2]
[reference]
position = ["theta1", "theta2", "0"]
[target]
position = ["5*sin(theta1/5)", "theta2", "5*(1-cos(theta1/5))"]
[shell]
thickness = 0.05
[simulation]
elements = [6, 2, 1]
order = 3
path = "from-target"
"""


@pytest.mark.slow
def test_formula_case_program_through_the_growth_problem():
    """A formula case: the program simulated as the growth problem's ``growth_exact``, the
    elements through the thickness made a multiple of the layers; the moment-matched bilayer
    reproduces the bent plate, the plain averages miss a quarter of its bending."""
    import growshell as gs
    from growshell.case import parse_case

    design = gs.design(parse_case(ARC_FORMULA), grid=(21, 7))
    errors = {}
    for projection in ("average", "moments"):
        fab = gs.fabricate(design, layers=2, growth="orthotropic", stretch_along=(0.5, 2.0),
                           stretch_across=(0.5, 2.0), projection=projection, ideal=False, optimise=False)
        assert fab.verification.summary["mesh"]["elements"] == [6, 2, 2]
        errors[projection] = fab.shape_error
    assert errors["moments"] < 1e-4 < 1e-3 < errors["average"], errors


@pytest.mark.slow
def test_optimisation_recovers_the_bending_of_plain_layer_averages():
    """The known answer: the plain averages of a bilayer keep 3/4 of a bent plate's curvature
    (Timoshenko); the optimised program reaches the tolerance, the whole curvature."""
    import growshell as gs
    from growshell.case import parse_case

    design = gs.design(parse_case(ARC_FORMULA.replace("order = 3", "order = 2")), grid=(11, 5))
    fab = gs.fabricate(design, layers=2, growth="orthotropic", stretch_along=(0.5, 2.0), stretch_across=(0.5, 2.0),
                       projection="average", degree=0, ideal=False, simulation={"compile": "plain"})
    errors, record = fab.summary["shape_error"], fab.summary["optimisation"]
    assert errors["program"]["rms"] > 1e-3 and errors["optimised"]["rms"] < fab.tolerance, errors
    assert record["reached"] and record["iterations"] >= 1 and not record["bounds_limit"]
    assert fab.passed and fab.shape_error == errors["optimised"]["rms"]
    radius = 5.0
    assert _curvature(fab.projected_verification.base_positions)[0] * radius < 0.9    # 0.75 with finer elements
    assert _curvature(fab.verification.base_positions)[0] * radius == pytest.approx(1.0, abs=0.01)
    assert fab.projected is not fab.program and fab.program.binding == record["binding"]


@pytest.mark.slow
def test_optimisation_stops_where_the_bounds_bind_and_says_where(tmp_path):
    """Plate -> cap as a bilayer that may only swell (stretch in [1, 1.2]): the cap needs the plate
    to shrink, the projection clips every face to 1.  The optimised program is better, does not
    reach the tolerance, and the record says the bounds bind and on which faces."""
    import growshell as gs

    design = gs.design(gs.load_case(_stereographic_cap(tmp_path, n=5)))
    fab = gs.fabricate(design, layers=2, growth="isotropic", stretch=(1.0, 1.2), degree=1, max_iterations=4,
                       ideal=False, simulation={"compile": "plain"})
    errors, record = fab.summary["shape_error"], fab.summary["optimisation"]
    assert errors["optimised"]["rms"] < errors["program"]["rms"] and not record["reached"]
    assert record["bounds_limit"] and "the bounds bind" in record["reason"]
    for layer, points in zip(fab.summary["layers"], record["bound_points"]):
        assert layer["binding"]["any"] == pytest.approx(len(points) / design.reference.n_faces)
    assert max(b["any"] for b in record["binding"]) > 0
    assert np.all(fab.program.stretch_along >= 1.0) and np.all(fab.program.stretch_along <= 1.2)
    out = fab.save(tmp_path / "out")
    summary = json.loads((out / "fabrication.json").read_text())
    assert summary["shape_error"]["optimised"]["rms"] == errors["optimised"]["rms"]
    assert (out / "layers.csv").is_file() and (out / "layers_projected.csv").is_file()
