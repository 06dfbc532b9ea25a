"""The growth tensor of a mesh case: ``G = U0 + Z U1`` per face and per vertex.

The reference net of a mesh is neither orthogonal nor a net of curvature lines, so the design
is built from the fundamental forms of both shells in the same (mesh) coordinates: on each
face, in its barycentric coordinates, the Jacobians ``J_X = J0 + Z J1`` of the reference shell
and ``J_x`` of the target shell (:func:`growshell.geometry.triangle_mesh.face_jacobians`) give
the target shell metric pulled back into the reference frame,
``C(Z) = J_X^-T J_x^T J_x J_X^-1 = C0 + Z C1 + O(Z^2)``, and the symmetric stretch
``U0 = sqrt(C0)``, ``U0 U1 + U1 U0 = C1`` (:func:`growshell.growth.metric_design.stretch_of_metric`,
the Sylvester equation of the O(Z) term) has ``G^T G = C + O(Z^2)`` (``Eq:CA0``, ``Eq:CA1``).
``G n = n`` up to the interpolation of the vertex normals.  On an orthogonal net of curvature
lines this is ``Eq:GT1``; in general it has the ``G^T G`` of ``Eq:GT2``.

``G0`` is exact per face for the piecewise-linear correspondence of the meshes; ``G1`` is as
good as the discrete curvature (the vertex normals).  Face values are taken at the centroid;
vertex values average ``C0, C1`` of the vertex's corners (angle weights) before the root.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from growshell.errors import GrowshellError
from growshell.geometry.triangle_mesh import TriangleMesh, face_jacobians, numbered
from growshell.growth.mesh_checks import (CORNERS, curvature_consistency, fold_check, growth_positivity,
                                          metric_identity, thin_shell_margin)
from growshell.growth.mesh_design_files import MESH_GROWTH_FILE
from growshell.growth.metric_design import metric_of_jacobians, stretch_of_metric
from growshell.growth.validity import SelfCheckedDesign, report_failed_checks, stretch_range_check

__all__ = ["MeshDesign", "design_mesh", "mesh_growth", "principal_stretches", "MESH_GROWTH_FILE"]

log = logging.getLogger(__name__)


def mesh_growth(reference: TriangleMesh, target: TriangleMesh) -> dict:
    """``C0, C1, G0, G1`` per face (centroid) and ``G0, G1`` per vertex (module docstring)."""
    X0, X1 = face_jacobians(reference)
    x0, x1 = face_jacobians(target)
    C0, C1 = metric_of_jacobians(X0, X1, x0, x1)
    G0, G1 = stretch_of_metric(C0, C1)
    nv = reference.n_vertices
    weights = reference.corner_weights()
    C0v, C1v = np.zeros((nv, 3, 3)), np.zeros((nv, 3, 3))
    for k, corner in enumerate(CORNERS):
        c0, c1 = metric_of_jacobians(*face_jacobians(reference, corner), *face_jacobians(target, corner))
        w = weights[:, k, None, None]
        np.add.at(C0v, reference.faces[:, k], w * c0)
        np.add.at(C1v, reference.faces[:, k], w * c1)
    G0v, G1v = stretch_of_metric(C0v, C1v)
    return {"C0": C0, "C1": C1, "G0_faces": G0, "G1_faces": G1, "G0_vertices": G0v, "G1_vertices": G1v}


def principal_stretches(G0: np.ndarray, normals: np.ndarray) -> dict:
    """In-plane principal growth stretches ``lambda1 >= lambda2`` of ``G0`` and their unit directions,
    and the thickness stretch (the eigenvector closest to the reference normal)."""
    w, V = np.linalg.eigh(0.5 * (G0 + np.swapaxes(G0, -1, -2)))
    along = np.abs(np.einsum("...ik,...i->...k", V, normals))
    k3 = np.argmax(along, axis=-1)
    idx = np.arange(len(w))
    rest = np.array([[j for j in range(3) if j != k] for k in range(3)])[k3]
    i1 = np.where(w[idx, rest[:, 0]] >= w[idx, rest[:, 1]], rest[:, 0], rest[:, 1])
    i2 = np.where(i1 == rest[:, 0], rest[:, 1], rest[:, 0])
    return {"lambda1": w[idx, i1], "lambda2": w[idx, i2], "lambda3": w[idx, k3],
            "direction1": V[idx, :, i1], "direction2": V[idx, :, i2]}


@dataclass
class MeshDesign(SelfCheckedDesign):
    """The growth tensor of a mesh case with its checks.

    Attributes
    ----------
    case : growshell.mesh_case.MeshCase
    reference, target : TriangleMesh
        Same vertices (order) and faces.
    G0_faces, G1_faces : (nf, 3, 3)
        ``G = G0 + Z G1`` at the face centroids, Cartesian, G maps reference vectors to grown ones.
    G0_vertices, G1_vertices : (nv, 3, 3)
        The same at the vertices.
    checks : dict
        ``metric``, ``curvature`` (target and reference), ``thin_shell``, ``positivity``,
        ``growth_range``, ``stretch_range`` and ``folds`` (against the case's ``[design]``
        limits), ``first_order_remainder`` (``thickness_order = "first"``), ``warnings`` (JSON-ready).
    timings : dict
    """

    case: object
    reference: TriangleMesh
    target: TriangleMesh
    G0_faces: np.ndarray
    G1_faces: np.ndarray
    G0_vertices: np.ndarray
    G1_vertices: np.ndarray
    checks: dict
    timings: dict = field(default_factory=dict)
    scheme: str = "mesh"
    #: The kind of case (a formula design's is ``"formula"``).
    kind = "mesh"

    def G_faces_at(self, Z: float) -> np.ndarray:
        return self.G0_faces + Z * self.G1_faces

    def principal(self, where: str = "faces") -> dict:
        """:func:`principal_stretches` of ``G0`` per face or per vertex."""
        if where == "faces":
            return principal_stretches(self.G0_faces, self.reference.face_normals)
        return principal_stretches(self.G0_vertices, self.reference.normals)

    def save(self, directory, *, figures: bool = True, force: bool = False, protect=()) -> Path:
        """Write the design's files into ``directory``, all or none
        (:func:`growshell.growth.mesh_design_files.write_mesh_design`, the output-directory
        rules of :func:`growshell.io.atomic_output_dir`; never a directory holding the case or
        its mesh files); returns ``directory``."""
        from growshell.growth.mesh_design_files import write_mesh_design
        from growshell.io import atomic_output_dir

        inputs = [p for p in (self.case.source, *self.case.input_files()) if p is not None and Path(p).exists()]
        with atomic_output_dir(directory, command="design", force=force, protect=[*inputs, *protect]) as tmp:
            write_mesh_design(self, tmp, figures=figures)
        return Path(directory)

    @classmethod
    def read(cls, directory, *, case=None) -> "MeshDesign":
        """The mesh design saved in ``directory`` (meshes from its ``growth_mesh.npz``, so the
        case's mesh files need not be at hand); ``case`` replaces the saved case (its
        simulation settings apply) and must have the same thickness."""
        from growshell.case import parse_case

        directory = Path(directory)
        npz = directory / MESH_GROWTH_FILE
        if not npz.is_file():
            raise GrowshellError(f"{npz}: no such file (expected the output of 'growshell design' for a mesh case)")
        saved = parse_case((directory / "case.toml").read_text(encoding="utf-8"), str(directory / "case.toml"))
        case = saved if case is None else case
        try:
            with np.load(npz) as data:
                arrays = {k: data[k] for k in data.files}
            summary = json.loads((directory / "summary.json").read_text(encoding="utf-8"))
        except (OSError, ValueError, KeyError) as exc:
            raise GrowshellError(f"{directory}: not a readable mesh design ({exc})") from None
        if not np.isclose(float(arrays["thickness"]), case.thickness):
            raise GrowshellError(f"{directory}: designed for thickness {float(arrays['thickness']):g}, the case "
                                 f"has {case.thickness:g}")
        reference = TriangleMesh(arrays["reference_vertices"], arrays["faces"], normals=arrays["reference_normals"],
                                 source=f"{directory}: reference")
        target = TriangleMesh(arrays["target_vertices"], arrays["faces"], normals=arrays["target_normals"],
                              source=f"{directory}: target")
        return cls(case=case, reference=reference, target=target, G0_faces=arrays["G0_faces"],
                   G1_faces=arrays["G1_faces"], G0_vertices=arrays["G0_vertices"],
                   G1_vertices=arrays["G1_vertices"],
                   checks={**summary["checks"], "warnings": summary.get("warnings", [])},
                   timings=summary.get("timings_s", {}))

def _growth_range(design_parts: dict, reference: TriangleMesh, case) -> dict:
    p = principal_stretches(design_parts["G0_faces"], reference.face_normals)
    out = {"lambda1_max": float(np.max(p["lambda1"])), "lambda2_min": float(np.min(p["lambda2"])),
           "area_growth_min": float(np.min(p["lambda1"] * p["lambda2"])),
           "area_growth_max": float(np.max(p["lambda1"] * p["lambda2"])),
           "anisotropy_max": float(np.max(p["lambda1"] / p["lambda2"]))}
    if case.reference_kind == "flatten":
        out["flatten"] = {"method": case.flatten, "scale": case.scale}
    return out


def _warnings(checks: dict, exact: bool = False) -> list[str]:
    out = []
    curv = checks["curvature"]["target"]
    if curv["second_form_asymmetry_median"] > 0.2:
        out.append(f"the target's discrete curvature is inconsistent (median asymmetry of its second fundamental "
                   f"form {curv['second_form_asymmetry_median']:.2f}): a noisy or coarse mesh; G1 follows it")
    if checks["metric"]["remainder_2h_max"] > 0.05 and not exact:
        out.append(f"the first-order design leaves {checks['metric']['remainder_2h_max']:.1%} of the metric at "
                   "Z = 2h (a thick shell for its curvature)")
    return out


def _stretch_range(design_parts: dict, reference: TriangleMesh, case) -> dict:
    """The check ``stretch_range``: the principal stretches of ``G0`` per face within the case's
    ``[design] stretch_range`` (:func:`growshell.growth.validity.stretch_range_check`)."""
    p = principal_stretches(design_parts["G0_faces"], reference.face_normals)
    return stretch_range_check(p["lambda1"], p["lambda2"], case.stretch_range, lambda f: f"face {f}", noun="face",
                               numbered=numbered)


def _fold_meshes(case, reference: TriangleMesh, target: TriangleMesh) -> dict:
    """The meshes whose folds are checked, by the field that gives them."""
    return {f"reference.{case.reference_kind}": reference, "target.mesh": target}


def _first_order_remainder(case, reference: TriangleMesh, target: TriangleMesh, parts: dict) -> dict:
    """The estimated shape error of the first-order design's O(Z^2) remainder, per face
    (:func:`growshell.growth.exact_thickness.first_order_remainder`)."""
    from growshell.growth.exact_thickness import first_order_remainder, shape_tolerance_of, shell_metric

    X0, X1 = face_jacobians(reference)
    x0, x1 = face_jacobians(target)
    G0, G1 = parts["G0_faces"], parts["G1_faces"]
    return first_order_remainder(lambda Zv: shell_metric(X0, X1, x0, x1, Zv), lambda Zv: G0 + Zv * G1,
                                 case.thickness, target.diagonal, reference.face_areas, shape_tolerance_of(case),
                                 case.z_bottom)


def design_mesh(case, grid=None) -> MeshDesign:
    """The checked growth design of a :class:`growshell.mesh_case.MeshCase` (per face and vertex
    of its meshes; ``grid``, the formula designer's sampling, is not used)."""
    t0 = time.perf_counter()
    reference, target = case.meshes()
    t_read = time.perf_counter() - t0
    log.info("%s: %d vertices, %d faces (reference: %s)", case.name, target.n_vertices, target.n_faces,
             case.reference_kind)
    t1 = time.perf_counter()
    thin = {"reference": thin_shell_margin(reference, case.thickness, "reference", case.placement),
            "target": thin_shell_margin(target, case.thickness, "target", case.placement)}
    parts = mesh_growth(reference, target)
    t_design = time.perf_counter() - t1
    t2 = time.perf_counter()
    checks = {
        "metric": metric_identity(reference, target, parts["G0_faces"], parts["G1_faces"], parts["C0"],
                                  parts["C1"], case.thickness, case.z_bottom),
        "curvature": {"target": curvature_consistency(target), "reference": curvature_consistency(reference)},
        "thin_shell": thin,
        "positivity": growth_positivity(parts["G0_faces"], parts["G1_faces"], case.thickness, "face", target.source,
                                        case.z_bottom),
        "growth_range": _growth_range(parts, reference, case),
        "stretch_range": _stretch_range(parts, reference, case),
        "folds": fold_check(_fold_meshes(case, reference, target), case.max_fold_angle),
    }
    growth_positivity(parts["G0_vertices"], parts["G1_vertices"], case.thickness, "vertex", target.source,
                      case.z_bottom)
    if case.thickness_order == "exact":
        from growshell.growth.exact_thickness import z_values
        from growshell.growth.mesh_checks import exact_metric_identity

        Zs = sorted(set(z_values(case.thickness, case.z_samples, case.z_bottom))
                    | {0.0, case.z_bottom + case.thickness / 2})
        checks["metric_exact"] = exact_metric_identity(reference, target, Zs)
    checks["warnings"] = _warnings(checks, exact=case.thickness_order == "exact")
    if case.thickness_order == "first":
        checks["first_order_remainder"] = _first_order_remainder(case, reference, target, parts)
    for message in checks["warnings"]:
        log.warning("%s: %s", case.name, message)
    report_failed_checks(case.name, checks)
    timings = {"read_meshes": t_read, "design": t_design, "checks": time.perf_counter() - t2}
    return MeshDesign(case=case, reference=reference, target=target, G0_faces=parts["G0_faces"],
                      G1_faces=parts["G1_faces"], G0_vertices=parts["G0_vertices"],
                      G1_vertices=parts["G1_vertices"], checks=checks, timings=timings)
