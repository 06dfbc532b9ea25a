"""The optimisation of a layered program without NGSolve: its parametrisation within the bounds
(where they bind, and that a bound stretch no longer moves), the aligned residual's Jacobian, the
new keys of [fabrication] (docs/guide/fabrication.md, "The optimisation")."""

from __future__ import annotations

import numpy as np
import pytest

from growshell.errors import CaseFileError
from growshell.fabrication.optimise import aligned_jacobian, bound_points, program_parameters
from growshell.fabrication.program import project_design
from growshell.fabrication.settings import fabrication_settings
from growshell.geometry.rigid_motion import kabsch
from growshell.mesh_examples import obj_text, parameter_mesh


def _plate_design(tmp_path, n: int = 5):
    """A flat plate stretched by diag(1.1, 0.95): the projected stretches are uniform."""
    import growshell as gs

    theta, faces = parameter_mesh(((0.0, 1.0), (0.0, 0.5)), (n, n))
    plate = np.column_stack([theta, np.zeros(len(theta))])
    (tmp_path / "plate.obj").write_text(obj_text(plate, faces))
    (tmp_path / "grown.obj").write_text(obj_text(plate * np.array([1.1, 0.95, 1.0]), faces))
    (tmp_path / "case.toml").write_text('name = "plate"\n[reference]\nmesh = "plate.obj"\n[target]\n'
                                        'mesh = "grown.obj"\n[shell]\nthickness = 0.02\n')
    return gs.design(gs.load_case(tmp_path / "case.toml"))


def test_parameters_reproduce_the_projection_and_report_where_the_bounds_bind(tmp_path):
    from growshell.fem.discretisations.shells import MeshShell

    design = _plate_design(tmp_path)
    settings = fabrication_settings({"layers": 2, "growth": "orthotropic", "stretch_along": [1.0, 1.2],
                                     "stretch_across": [0.9, 1.0], "degree": 1})
    program = project_design(design, settings)
    params = program_parameters(MeshShell(design), program, settings)
    # 2 layer modes (a bilayer: a field per layer) x 2 stretches x (1 + 1)^2 functions
    assert params.size == 16 and params.description["layer_modes"] == 2
    start = params.program_of(np.zeros(params.size))
    assert np.allclose(start.stretch_along, program.stretch_along) and start.binding == program.binding
    assert bound_points(start) == [[], []]

    # the along stretch changed by a field linear in the first coordinate (T1(xi1)) in mode 0:
    # where 1.1 exp(delta) leaves [1, 1.2] a bound binds, the rest follows exp(delta)
    c = np.zeros(params.size)
    k = 0 * 8 + 0 * 4 + 1 * 2 + 0      # mode 0, stretch "along", function T1(xi1) T0(xi2)
    c[k] = 0.15
    grown = params.program_of(c)
    delta = params.corrections(c)[0]
    wanted = 1.1 * np.exp(delta)
    assert np.allclose(grown.stretch_along, np.clip(wanted, 1.0, 1.2)) and np.allclose(grown.stretch_across, 0.95)
    high, low = wanted > 1.2 * (1 + 1e-9), wanted < 1.0 - 1e-9
    clipped = high | low
    assert 0 < high.mean() < 1 and 0 < low.mean() < 1
    for layer, record in enumerate(grown.binding):
        assert record["along_hi"] == pytest.approx(high[layer].mean())
        assert record["along_lo"] == pytest.approx(low[layer].mean())
        assert record["any"] == pytest.approx(clipped[layer].mean())
    assert bound_points(grown) == [list(np.flatnonzero(clipped[layer])) for layer in range(2)]

    # the projection: a bound stretch does not move under a small change (its Jacobian is zero)
    moved = params.program_of(c + 1e-7 * params.unit(k))
    change = moved.stretch_along - grown.stretch_along
    assert np.all(change[clipped] == 0.0) and np.all(change[~clipped] != 0.0)


def test_isotropic_parameters_have_one_field_and_keep_the_stretches_equal(tmp_path):
    from growshell.fem.discretisations.shells import MeshShell

    design = _plate_design(tmp_path)
    settings = fabrication_settings({"layers": 4, "growth": "isotropic", "stretch": [1.0, 1.05], "degree": 0})
    params = program_parameters(MeshShell(design), project_design(design, settings), settings)
    assert params.size == 3       # 3 layer modes (a quadratic through the thickness) x 1 stretch x 1 function
    program = params.program_of(np.array([0.0, -0.5, 0.0]))      # mode 1: the bottom grows, the top shrinks
    assert np.array_equal(program.stretch_along, program.stretch_across)
    assert program.stretch_along[0].min() == pytest.approx(1.05) and program.stretch_along[-1].max() == 1.0
    assert program.binding[0]["stretch_hi"] == 1.0 and program.binding[-1]["stretch_lo"] == 1.0


def test_aligned_jacobian_is_the_derivative_of_the_aligned_residual():
    """Points p(c) = p0 + A c aligned to a target near a rigid motion of them: the rotated,
    rigid-motion-projected Jacobian matches central differences of the aligned residual."""
    rng = np.random.default_rng(3)
    M, P = 20, 4
    p0 = rng.normal(size=(M, 3))
    A = 0.1 * rng.normal(size=(3 * M, P))
    angle = 0.4
    Rt = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    target = p0 @ Rt.T + np.array([0.3, -0.2, 1.0]) + 1e-4 * rng.normal(size=(M, 3))

    def residual(c):
        p = p0 + (A @ c).reshape(M, 3)
        R, t = kabsch(p, target)
        return (p @ R.T + t - target).ravel(), R, p @ R.T + t

    c0 = np.zeros(P)
    _, R, aligned = residual(c0)
    J = aligned_jacobian(A, R, aligned)
    h = 1e-6
    fd = np.stack([(residual(c0 + h * e)[0] - residual(c0 - h * e)[0]) / (2 * h) for e in np.eye(P)], axis=1)
    assert np.allclose(J, fd, atol=1e-3 * np.abs(fd).max())
    held = aligned_jacobian(A, np.eye(3), p0, align=False)     # a held shell: no motion, J itself
    assert np.array_equal(held, A)


def test_optimisation_keys():
    s = fabrication_settings({"optimise": False, "max_iterations": 3, "degree": 4})
    assert (s.optimise, s.max_iterations, s.degree) == (False, 3, 4)
    assert fabrication_settings(None).optimise is True
    assert fabrication_settings({}).as_dict()["max_iterations"] == 8


@pytest.mark.parametrize("table, key", [
    ({"optimise": "yes"}, "fabrication.optimise"),
    ({"optimise": 1}, "fabrication.optimise"),
    ({"max_iterations": -1}, "fabrication.max_iterations"),
    ({"max_iterations": 2.5}, "fabrication.max_iterations"),
    ({"max_iterations": True}, "fabrication.max_iterations"),
    ({"degree": 9}, "fabrication.degree"),
])
def test_bad_optimisation_keys_are_one_line_errors(table, key):
    with pytest.raises(CaseFileError) as info:
        fabrication_settings(table, "case.toml")
    message = str(info.value)
    assert message.startswith(f"case.toml: {key}: ") and "\n" not in message
