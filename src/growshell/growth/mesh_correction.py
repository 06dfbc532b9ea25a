"""The correction ``G' = G (I + A + Z B)`` of :mod:`growshell.growth.correction` on a triangle
mesh (no NGSolve here).

A mesh has no parameter box, so the Chebyshev fields are functions of two coordinates
``(xi1, xi2)`` of the reference mesh's vertices, chosen in this order:

- its texture coordinates (``TriangleMesh.uv``: a formula reference at the target's ``vt`` or
  ``[target] theta``);
- for a flat reference plate, the coordinates in its plane (principal axes of the vertices);
- else its least-squares conformal map (libigl, a disk-like reference).

The frame is ``a1`` along the surface gradient of ``xi1`` (libigl's per-face gradient, averaged
at the vertices by area and made tangent to the vertex normal), ``n`` the reference normal,
``a2 = n x a1``.  The basis spans every symmetric tangential tensor whatever the frame; the
frame only has to be smooth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from growshell.geometry.triangle_mesh import MeshError, TriangleMesh
from growshell.growth.correction import CorrectionBasis, compensation_checks, corrected_tables

__all__ = ["MeshCorrectionGeometry", "corrected_mesh_design", "correction_of"]

#: A reference whose vertices lie within this fraction of its diagonal of a plane is a plate.
PLANAR = 1e-9


def _coordinates(reference: TriangleMesh) -> tuple[np.ndarray, str]:
    if reference.uv is not None:
        return np.asarray(reference.uv, float), "texture coordinates (theta1, theta2)"
    P = reference.vertices - reference.vertices.mean(axis=0)
    _, sv, Vt = np.linalg.svd(P, full_matrices=False)
    if sv[2] <= PLANAR * max(reference.diagonal, 1e-300) * np.sqrt(len(P)):
        return P @ Vt[:2].T, "coordinates in the reference plate's plane"
    from growshell.geometry.flatten import flatten

    try:
        plate = flatten(reference, "lscm")
    except MeshError as exc:
        raise MeshError(f"{reference.source}: compensate: the reference mesh has no texture coordinates and is not "
                        f"a flattenable disk ({exc}); the correction needs two coordinates on it") from None
    return plate.vertices[:, :2], "least-squares conformal map of the reference (libigl)"


def _tangent(vectors: np.ndarray, normals: np.ndarray) -> np.ndarray:
    t = vectors - np.sum(vectors * normals, axis=1, keepdims=True) * normals
    length = np.linalg.norm(t, axis=1, keepdims=True)
    if np.any(length <= 1e-12 * np.max(length)):
        raise MeshError("compensate: the gradient of the correction's first coordinate vanishes on the reference mesh")
    return t / length


@dataclass(frozen=True)
class MeshCorrectionGeometry:
    """The coordinates ``xi (nv, 2)`` and the frame direction ``a1 (nv, 3)`` of the correction
    on a reference mesh (module docstring), and where the coordinates come from."""

    reference: TriangleMesh
    xi: np.ndarray
    a1: np.ndarray
    source: str

    @classmethod
    def of(cls, reference: TriangleMesh) -> "MeshCorrectionGeometry":
        import igl

        xi, source = _coordinates(reference)
        V, F = reference.vertices, reference.faces
        grad = igl.grad(V, F) @ xi[:, 0]                # (3 nf,): x components, then y, then z
        per_face = grad.reshape(3, -1).T * reference.face_areas[:, None]
        at_vertices = np.zeros_like(V)
        for k in range(3):
            np.add.at(at_vertices, F[:, k], per_face)
        return cls(reference, xi, _tangent(at_vertices, reference.normals), source)

    def basis(self, degree: int, thickness: float) -> CorrectionBasis:
        lo, hi = self.xi.min(axis=0), self.xi.max(axis=0)
        return CorrectionBasis(((float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1]))), False, int(degree),
                               float(thickness))

    def frames(self, a1: np.ndarray, n: np.ndarray) -> np.ndarray:
        """``(a1, a2, n)`` as columns, ``a1`` made tangent to the unit normals ``n``."""
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
        t = _tangent(a1, n)
        return np.stack([t, np.cross(n, t), n], axis=-1)

    def at_vertices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(xi, frame)`` at the vertices."""
        return self.xi, self.frames(self.a1, self.reference.normals)

    def at_faces(self) -> tuple[np.ndarray, np.ndarray]:
        """``(xi, frame)`` at the face centroids (vertex values averaged)."""
        F = self.reference.faces
        mean = (lambda v: v[F].mean(axis=1))
        return mean(self.xi), self.frames(mean(self.a1), mean(self.reference.normals))


def corrected_mesh_design(design, geometry: MeshCorrectionGeometry, basis: CorrectionBasis, coefficients,
                          record: dict):
    """The :class:`growshell.growth.mesh_design.MeshDesign` with the corrected growth at its faces
    and vertices: ``G0 (I + A)`` and ``G1 (I + A) + G0 B`` (:func:`corrected_tables`), and the
    checks of :func:`growshell.growth.correction.compensation_checks`."""
    from dataclasses import replace

    tables = {}
    for where, (xi, frame) in (("faces", geometry.at_faces()), ("vertices", geometry.at_vertices())):
        A, B = basis.fields(coefficients, xi[:, 0], xi[:, 1], frame)
        G0, G1 = getattr(design, f"G0_{where}"), getattr(design, f"G1_{where}")
        tables[f"G0_{where}"], tables[f"G1_{where}"] = corrected_tables(G0, G1, A, B)
    checks = compensation_checks(design.checks, design.G0_vertices, tables["G0_vertices"],
                                 {**record, "coordinates": geometry.source})
    return replace(design, checks=checks, **tables)


def correction_of(design):
    """``(geometry, basis, coefficients)`` of a compensated mesh design, from its checks'
    ``compensation.correction`` record (a design read back from its files too), else None: the
    geometry is recomputed from the reference mesh, as :func:`corrected_mesh_design` made it."""
    record = design.checks.get("compensation", {}).get("correction")
    if not record:
        return None
    geometry = MeshCorrectionGeometry.of(design.reference)
    return geometry, geometry.basis(int(record["degree"]), design.case.thickness), np.asarray(record["values"], float)
