"""Self-checks of a mesh design: metric identity, discrete curvature, thin shell, positivity.

- ``metric``: ``G^T G`` against the metric ``C(Z)`` of the target shell pulled back into the
  reference frame (``Eq:CA0``, ``Eq:CA1``): Z^0 and Z^1 against the design's ``(C0, C1)``, and
  Z^1 independently against the derivative at Z = 0 of the exact discrete ``C(Z)`` by central
  differences (``order1_finite_difference``, to 1e-5); ``remainder_2h`` is the O(Z^2) part the first-order design leaves at the faces (Z = 2h on the base).
- ``curvature``: how consistent the target's discrete curvature is (the Gauss-Codazzi
  compatibility of its fundamental forms): the asymmetry of ``b_ab = -x,a . n,b`` per face
  (zero for a smooth normal field) and the Gaussian curvature of the shape operators against
  the angle defects (libigl) over the two-ring of each interior vertex.
- ``thin_shell``: ``det(J0 + Z J1) / det J0 > 0`` (the discrete ``1 - kappa Z > 0``) at every
  face corner for Z = 2h, in the reference and the target.  Failing it is an error.
- ``positivity``: ``G0 + Z G1`` positive definite at Z = 0 and 2h.  Failing it is an error.
- ``folds``: the angle between the normals of two faces across their shared edge, in both
  meshes, at most ``[design] max_fold_angle`` (:data:`growshell.mesh_case.DEFAULT_MAX_FOLD_ANGLE`,
  120 degrees); beyond it the check fails naming the first edge (:func:`fold_angles`).
"""

from __future__ import annotations

import numpy as np

from growshell.errors import GrowshellError, ShellTooThickError
from growshell.geometry.placement import (DEFAULT_PLACEMENT, other_placement, placement_way_out, z_bottom, z_ends,
                                          z_interval, z_label)
from growshell.geometry.triangle_mesh import TriangleMesh, face_jacobians, numbered
from growshell.growth.exact_thickness import symmetric_root, shell_metric

__all__ = ["metric_identity", "exact_metric_identity", "curvature_consistency", "thin_shell_margin", "growth_positivity",
           "fold_angles", "fold_check", "CORNERS", "METRIC_TOLERANCE"]

#: barycentric coordinates of the three corners of a face
CORNERS = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))
#: largest admissible relative metric residual (Z^0 and Z^1)
METRIC_TOLERANCE = 1e-8


def _rel(a, b) -> np.ndarray:
    return np.linalg.norm(a - b, axis=(-2, -1)) / np.maximum(1.0, np.linalg.norm(b, axis=(-2, -1)))


def metric_identity(reference: TriangleMesh, target: TriangleMesh, G0, G1, C0, C1, thickness: float,
                    bottom: float = 0.0) -> dict:
    """Residuals of ``G^T G = C + O(Z^2)`` per face (max over faces, relative); ``thickness`` is 2h,
    ``bottom`` the Z of the bottom face (``remainder_2h_*``: the O(Z^2) remainder at the faces)."""
    X0, X1 = face_jacobians(reference)
    x0, x1 = face_jacobians(target)
    GT0 = np.swapaxes(G0, -1, -2)
    order0 = _rel(GT0 @ G0, C0)
    order1 = _rel(GT0 @ G1 + np.swapaxes(G1, -1, -2) @ G0, C1)
    d = 1e-4 * thickness
    dC = (shell_metric(X0, X1, x0, x1, d) - shell_metric(X0, X1, x0, x1, -d)) / (2 * d)
    independent = _rel(GT0 @ G1 + np.swapaxes(G1, -1, -2) @ G0, dC)
    remainder = np.zeros(len(G0))
    for Zv in z_interval(thickness, bottom):
        Gz = G0 + Zv * G1
        remainder = np.maximum(remainder, _rel(np.swapaxes(Gz, -1, -2) @ Gz, shell_metric(X0, X1, x0, x1, Zv)))
    worst = int(np.argmax(np.maximum(order0, order1)))
    passed = bool(max(order0.max(), order1.max()) < METRIC_TOLERANCE and independent.max() < 1e3 * METRIC_TOLERANCE)
    return {"order0": float(order0.max()), "order1": float(order1.max()),
            "order1_finite_difference": float(independent.max()),
            "order1_finite_difference_tolerance": 1e3 * METRIC_TOLERANCE, "remainder_2h_max": float(remainder.max()),
            "remainder_2h_median": float(np.median(remainder)), "worst_face": worst,
            "tolerance": METRIC_TOLERANCE, "passed": passed}


def exact_metric_identity(reference: TriangleMesh, target: TriangleMesh, Zs) -> dict:
    """Residual of ``G(Z)^T G(Z) = C(Z)`` per face with the exact ``G(Z) = sqrt(C(Z))`` at each Z."""
    X0, X1 = face_jacobians(reference)
    x0, x1 = face_jacobians(target)
    out = {}
    for Zv in Zs:
        C = shell_metric(X0, X1, x0, x1, Zv)
        G = symmetric_root(C)
        out[f"Z={Zv:.6g}"] = float(_rel(np.swapaxes(G, -1, -2) @ G, C).max())
    return {**out, "tolerance": METRIC_TOLERANCE, "passed": bool(max(out.values()) < METRIC_TOLERANCE)}


def _second_form(mesh: TriangleMesh):
    J0, J1 = face_jacobians(mesh)
    P = J0[..., :2]
    a = np.swapaxes(P, -1, -2) @ P
    b = -np.swapaxes(P, -1, -2) @ J1[..., :2]
    return a, b


def _two_rings(mesh: TriangleMesh):
    """Sparse 0/1 matrix: vertex j within two edges of vertex i."""
    from scipy import sparse

    F = mesh.faces
    rows = np.concatenate([F[:, 0], F[:, 1], F[:, 2], F[:, 1], F[:, 2], F[:, 0]])
    cols = np.concatenate([F[:, 1], F[:, 2], F[:, 0], F[:, 0], F[:, 1], F[:, 2]])
    n = mesh.n_vertices
    ring = sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr() + sparse.identity(n, format="csr")
    two = ring @ ring
    two.data[:] = 1.0
    return two


def curvature_consistency(mesh: TriangleMesh) -> dict:
    """The discrete curvature's consistency (module docstring), JSON-ready."""
    import igl

    a, b = _second_form(mesh)
    sym = 0.5 * (b + np.swapaxes(b, -1, -2))
    scale = np.linalg.norm(sym, axis=(-2, -1))
    asym = np.abs(b[:, 0, 1] - b[:, 1, 0]) / np.maximum(scale, 1e-300)
    K_face = np.linalg.det(sym) / np.linalg.det(a)
    defect = igl.gaussian_curvature(mesh.vertices, mesh.faces)
    area_v = np.bincount(mesh.faces.ravel(), weights=np.repeat(mesh.face_areas / 3, 3), minlength=mesh.n_vertices)
    K_vertex = np.bincount(mesh.faces.ravel(), weights=np.repeat(K_face * mesh.face_areas / 3, 3),
                           minlength=mesh.n_vertices)
    # compared over two-ring patches of interior vertices: the angle defect converges only weakly
    patch = _two_rings(mesh)
    inside = np.ones(mesh.n_vertices)
    inside[mesh.boundary_vertices] = 0.0
    interior = np.flatnonzero(patch @ (1.0 - inside) == 0)
    K_scale = max(float(np.max(np.abs(K_face))), 1.0 / mesh.diagonal ** 2)
    gauss = (np.abs(patch @ defect - patch @ K_vertex)[interior] / (K_scale * (patch @ area_v)[interior])
             if interior.size else np.zeros(1))
    curved = scale > 1e-9 * np.max(scale) if np.max(scale) > 0 else np.zeros_like(scale, bool)
    return {"second_form_asymmetry_median": float(np.median(asym[curved])) if curved.any() else 0.0,
            "second_form_asymmetry_max": float(np.max(asym[curved])) if curved.any() else 0.0,
            "gauss_defect_median": float(np.median(gauss)), "gauss_defect_p99": float(np.percentile(gauss, 99)),
            "max_abs_gaussian_curvature": float(np.max(np.abs(K_face))),
            "max_abs_curvature": float(np.max(np.abs(np.linalg.eigvalsh(np.linalg.solve(a, sym))))),
            "note": "gauss_defect: |angle defects - integral of det(shape operator)| / (max|K| area) over the "
                    "two-ring of each interior vertex; asymmetry: |b12 - b21| / |b| per face"}


def _thickness_ratio(mesh: TriangleMesh, thickness: float, bottom: float) -> tuple[float, tuple[int, int], float]:
    """Smallest ``det(J0 + Z J1) / det J0`` over the face corners and both faces: value, (face,
    vertex), Z."""
    worst, where, at = np.inf, (0, 0), bottom
    for k, corner in enumerate(CORNERS):
        J0, J1 = face_jacobians(mesh, corner)
        for Zv in z_interval(thickness, bottom):
            ratio = np.linalg.det(J0 + Zv * J1) / np.linalg.det(J0)
            f = int(np.argmin(ratio))
            if ratio[f] < worst:
                worst, where, at = float(ratio[f]), (f, int(mesh.faces[f, k])), Zv
    return worst, where, at


def thin_shell_margin(mesh: TriangleMesh, thickness: float, role: str, placement: str = DEFAULT_PLACEMENT) -> dict:
    """Smallest ``det(J0 + Z J1) / det J0`` over the face corners at both faces of the shell
    (:mod:`growshell.geometry.placement`); ShellTooThickError if <= 0, naming the other placement
    where the shell fits with it."""
    worst, where, at = _thickness_ratio(mesh, thickness, z_bottom(thickness, placement))
    if not worst > 0:
        fits = _thickness_ratio(mesh, thickness, z_bottom(thickness, other_placement(placement)))[0] > 0
        raise ShellTooThickError(f"{mesh.source}: " + numbered(
            f"face {where[0]} (vertex {where[1]}): the {role} shell of thickness {thickness:g} "
            f"folds over (1 - kappa Z = {worst:.3g} <= 0 at {z_label(at, thickness)}): the shell is too thick for "
            f"its curvature or the mesh's normals turn too fast{placement_way_out(placement, fits)}"))
    return {"min_ratio": worst, "face": where[0], "vertex": where[1]}


def growth_positivity(G0, G1, thickness: float, where: str = "face", source: str = "", bottom: float = 0.0) -> dict:
    """Smallest eigenvalue of the symmetric growth at Z = 0 and both faces; GrowshellError if <= 0.

    ``G0, G1 (n, 3, 3)`` per face or per vertex (``where``: ``"face"`` or ``"vertex"``, the word
    of the message); ``source``: the mesh's name in the message."""
    low = []
    for Z in z_ends(thickness, bottom):
        G = G0 + Z * G1
        w = np.linalg.eigvalsh(0.5 * (G + np.swapaxes(G, -1, -2)))
        low.append(w[..., 0])
    low = np.min(low, axis=0)
    f = int(np.nanargmin(np.where(np.isfinite(low), low, -np.inf)))
    if not low[f] > 0:
        raise GrowshellError((f"{source}: " if source else "") + numbered(
            f"{where} {f}: the growth tensor is not positive definite through the thickness "
            f"(smallest stretch {low[f]:.3g}): the target is singular there or the shell too thick"))
    return {"min_stretch": float(np.min(low)), where: f}


def fold_angles(mesh: TriangleMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(faces (k, 2), edges (k, 2), angles (k,))`` of the k interior edges: the two faces
    (``f < g``) sharing each edge ``(a < b)`` and the angle between their normals in degrees
    (0: flat; 180: folded back onto each other), ordered by the faces."""
    F = mesh.faces
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(F)), 3)
    order = np.lexsort((owner, edges[:, 1], edges[:, 0]))
    edges, owner = edges[order], owner[order]
    shared = np.flatnonzero(np.all(edges[1:] == edges[:-1], axis=1))  # an edge is in at most two faces
    faces = np.column_stack([owner[shared], owner[shared + 1]])
    n = mesh.face_normals
    cosine = np.clip(np.einsum("ij,ij->i", n[faces[:, 0]], n[faces[:, 1]]), -1.0, 1.0)
    angles = np.degrees(np.arccos(cosine))
    by_face = np.lexsort((faces[:, 1], faces[:, 0]))
    return faces[by_face], edges[shared][by_face], angles[by_face]


def fold_check(meshes: dict[str, TriangleMesh], limit: float) -> dict:
    """The check ``folds`` of the meshes ``{field name: mesh}`` (``"reference.mesh"``,
    ``"target.mesh"``): the largest angle between neighbouring faces' normals in each, failed
    (:func:`growshell.growth.validity.limit_check`) where one exceeds ``limit`` degrees, naming
    the first edge beyond it (by face number) in the first mesh that has one."""
    from growshell.growth.validity import limit_check

    record, reason = {}, None
    for name, mesh in meshes.items():
        faces, edges, angles = fold_angles(mesh)
        worst = int(np.argmax(angles)) if len(angles) else None
        beyond = np.flatnonzero(angles > limit)
        record[name] = {"max_angle": float(angles[worst]) if worst is not None else 0.0,
                        "faces": faces[worst].tolist() if worst is not None else [],
                        "edges_beyond_limit": int(beyond.size)}
        if beyond.size and reason is None:
            k = beyond[0]
            more = f"; {beyond.size} edges beyond the limit" if beyond.size > 1 else ""
            reason = f"{name}: " + numbered(
                f"faces {faces[k, 0]} and {faces[k, 1]} fold {angles[k]:.1f} degrees against each other at edge "
                f"({edges[k, 0]}, {edges[k, 1]}) (limit {limit:g} degrees{more}; [design] max_fold_angle raises it)")
    return limit_check(record, float(limit), reason)
