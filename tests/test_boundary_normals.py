"""Vertex normals of triangle meshes at the boundary (geometry.normals): fitted where sound,
the angle-weighted mean everywhere else (the design's convergence over all faces is in
test_mesh_design.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import growshell as gs
from growshell.expressions import THETA, parse_formula
from growshell.geometry import normals as gn
from growshell.geometry.triangle_mesh import TriangleMesh, angle_weighted_normals
from growshell.mesh_examples import MELON_TARGET, parameter_mesh, sample

MELON_DOMAIN = ((0.0, np.pi), (0.0, 4.0))


def _angles(a, b):
    return np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))


def _melon(n):
    theta, faces = parameter_mesh(MELON_DOMAIN, (n, n))
    surface = gs.ParametricSurface(tuple(parse_formula(c, "s", THETA) for c in MELON_TARGET))
    return theta, faces, sample(MELON_TARGET, theta), surface.evaluate(theta[:, 0], theta[:, 1]).n


def test_interior_normals_are_the_angle_weighted_ones_bit_for_bit():
    theta, faces, V, _ = _melon(17)
    mesh = TriangleMesh(V, faces)
    inner = np.setdiff1d(np.arange(len(V)), mesh.boundary_vertices)
    assert np.array_equal(mesh.normals[inner], angle_weighted_normals(V, faces)[inner])
    b = mesh.boundary_vertices
    assert not np.allclose(mesh.normals[b], angle_weighted_normals(V, faces)[b])


def test_closed_mesh_keeps_the_angle_weighted_normals():
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    mesh = TriangleMesh(V, F)
    assert mesh.boundary_vertices.size == 0
    assert np.array_equal(mesh.normals, angle_weighted_normals(V, F))


def test_boundary_normals_converge_at_second_order():
    """The one-sided angle-weighted mean is first order at the boundary; the fit second or better."""
    h, fitted, mean = [], [], []
    for n in (17, 33, 65):
        _, faces, V, exact = _melon(n)
        b = gn.boundary_vertices(faces)
        h.append(np.pi / (n - 1))
        fitted.append(_angles(TriangleMesh(V, faces).normals[b], exact[b]).max())
        mean.append(_angles(angle_weighted_normals(V, faces)[b], exact[b]).max())
    assert np.polyfit(np.log(h), np.log(fitted), 1)[0] > 1.8, fitted
    assert np.polyfit(np.log(h), np.log(mean), 1)[0] < 1.2, mean  # what it replaces
    assert fitted[-1] < 0.01 * mean[-1]


def test_boundary_normals_converge_on_an_irregular_mesh():
    rng = np.random.default_rng(1)
    errors = []
    for n in (17, 33):
        theta, faces, _, _ = _melon(n)
        inner = np.setdiff1d(np.arange(len(theta)), gn.boundary_vertices(faces))
        theta[inner] += 0.25 * np.array([np.pi, 4.0]) / (n - 1) * rng.uniform(-1.0, 1.0, (len(inner), 2))
        surface = gs.ParametricSurface(tuple(parse_formula(c, "s", THETA) for c in MELON_TARGET))
        exact = surface.evaluate(theta[:, 0], theta[:, 1]).n
        b = gn.boundary_vertices(faces)
        errors.append(_angles(TriangleMesh(sample(MELON_TARGET, theta), faces).normals[b], exact[b]).max())
    assert errors[0] / errors[1] > 3.4 and errors[1] < 5e-3, errors


@pytest.mark.parametrize("rotated", [False, True])
def test_flat_plate_keeps_the_plate_normal(rotated):
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (9, 9))
    plate = np.column_stack([theta, np.zeros(len(theta))])
    normal = np.array([0.0, 0.0, 1.0])
    if rotated:
        R = Rotation.from_euler("xyz", [0.4, -0.7, 1.1]).as_matrix()
        plate, normal = plate @ R.T + [1.0, 2.0, -3.0], R @ normal
    mesh = TriangleMesh(plate, faces)
    if rotated:
        assert np.abs(mesh.normals - normal).max() < 1e-14
    else:
        assert np.array_equal(mesh.normals, np.tile(normal, (len(plate), 1)))


@pytest.mark.parametrize("noise", [0.05, 0.3, 1.0])
def test_a_noisy_scan_does_not_blow_up(noise):
    """Noise of ``noise`` edge lengths: every boundary normal is finite and unit, turned from the
    angle-weighted one by at most MAX_TURN and by at most TURN_FACTOR times the spread of its
    neighbours' normals; where the fit is not sound the angle-weighted normal is kept exactly."""
    theta, faces, V, exact = _melon(33)
    rng = np.random.default_rng(7)
    V = V + noise * TriangleMesh(V, faces).mean_edge * rng.standard_normal(V.shape)
    n0 = angle_weighted_normals(V, faces)
    b = gn.boundary_vertices(faces)
    fit, ok = gn.fitted_boundary_normals(V, faces, n0, b)
    mesh = TriangleMesh(V, faces)
    assert np.array_equal(mesh.normals[b], fit)
    assert np.all(np.isfinite(fit)) and np.allclose(np.linalg.norm(fit, axis=1), 1.0)
    assert np.all(_angles(fit, n0[b]) <= gn.MAX_TURN + 1e-12)
    assert np.array_equal(fit[~ok], n0[b][~ok])
    # no worse than the one-sided mean, on the whole
    rms = lambda n: np.sqrt(np.mean(_angles(n, exact[b]) ** 2))  # noqa: E731
    assert rms(fit) < 1.1 * rms(n0[b])
    if noise >= 0.3:
        assert not np.all(ok)  # some fits turned too far: kept the mean


def test_too_few_or_collinear_neighbours_keep_the_angle_weighted_normal():
    triangle = TriangleMesh(np.eye(3), [[0, 1, 2]])
    assert np.allclose(triangle.normals, np.full((3, 3), 1 / np.sqrt(3)))
    theta, faces = parameter_mesh(((0.0, 1.0), (0.0, 5.0)), (2, 12))  # a strip one face wide
    V = np.column_stack([theta, theta[:, 0] ** 2])
    b = gn.boundary_vertices(faces)
    fit, ok = gn.fitted_boundary_normals(V, faces, angle_weighted_normals(V, faces), b)
    assert not np.any(ok) and np.array_equal(TriangleMesh(V, faces).normals, angle_weighted_normals(V, faces))


def test_boundary_vertices_of_a_grid():
    _, faces = parameter_mesh(((0.0, 1.0), (0.0, 1.0)), (4, 5))
    on = np.zeros((4, 5), bool)
    on[[0, -1], :] = on[:, [0, -1]] = True
    assert np.array_equal(gn.boundary_vertices(faces), np.flatnonzero(on.ravel()))
