"""The FE model of a mesh case: prisms extruded from the reference mesh along its vertex normals.

The mesh coordinates are the reference shell's physical coordinates, so ``gradX = I``; the
shell ``X = p(xi) + Z n(xi)`` of :mod:`growshell.geometry.triangle_mesh` is exactly the
geometry of the (order-1) prisms.  The growth at each integration point is
``G = G0_f + Z G1_f`` with the design's values of the element's face ``f`` and the point's
true thickness coordinate ``Z`` (the interpolant of the layer heights, exact in the prism).
Everything else (energy, Newton, supports, laws) is :class:`growshell.fem.model.ShellModel`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from growshell.fem.model import ShellModel
from growshell.io.mesh_design_output import prism_cells, prism_points

__all__ = ["PrismMesh", "prism_mesh", "PrismShellModel", "choose_mesh_supports"]


@dataclass
class PrismMesh:
    """An NGSolve mesh of prisms; vertex ``k * nv + v`` lies at ``p_v + Z_k n_v``,
    element ``k * nf + f`` is layer k over face f.  Boundaries ``base``, ``top``, ``side``."""

    mesh: object
    points: np.ndarray
    n_vertices: int
    n_faces: int
    layers: int
    thickness: float
    vertices: np.ndarray = None     # the reference mesh's vertices, normals and faces
    normals: np.ndarray = None
    faces: np.ndarray = None
    periodic: bool = False

    def vertex(self, v, layer: int = 0):
        return layer * self.n_vertices + np.asarray(v)


def _boundary_edges(faces: np.ndarray) -> np.ndarray:
    """Directed boundary edges ``(a, b)``, as their face traverses them."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return directed[counts[inverse.ravel()] == 1]


def prism_mesh(reference, thickness: float, layers: int) -> PrismMesh:
    """The prism mesh of a reference :class:`~growshell.geometry.triangle_mesh.TriangleMesh`."""
    import ngsolve as ngs
    from netgen.csg import Pnt
    from netgen.meshing import Element2D, Element3D, FaceDescriptor, Mesh, MeshPoint

    nv, F = reference.n_vertices, reference.faces
    pts = prism_points(reference.vertices, reference.normals, thickness, layers)
    m = Mesh(dim=3)
    ids = [m.Add(MeshPoint(Pnt(*map(float, p)))) for p in pts]
    m.SetMaterial(1, "shell")
    for cell in prism_cells(F, nv, layers):
        m.Add(Element3D(1, [ids[k] for k in cell]))
    for q, name in enumerate(("base", "top", "side")):
        m.Add(FaceDescriptor(surfnr=q + 1, domin=1, bc=q + 1))
        m.SetBCName(q, name)
    top = layers * nv
    for a, b, c in F:  # outward normals: the base faces -n, the top +n
        m.Add(Element2D(1, [ids[a], ids[c], ids[b]]))
        m.Add(Element2D(2, [ids[top + a], ids[top + b], ids[top + c]]))
    for a, b in _boundary_edges(F):
        for k in range(layers):
            lo, hi = k * nv, (k + 1) * nv
            m.Add(Element2D(3, [ids[lo + a], ids[lo + b], ids[hi + b], ids[hi + a]]))
    return PrismMesh(mesh=ngs.Mesh(m), points=pts, n_vertices=nv, n_faces=len(F), layers=int(layers),
                     thickness=float(thickness), vertices=reference.vertices, normals=reference.normals, faces=F)


def choose_mesh_supports(reference_vertices: np.ndarray, target_vertices: np.ndarray, candidates: int = 40):
    """Three vertices spanning a large triangle in both the reference and the target (the fully
    held one nearest the reference centroid): they remove the rigid motions only."""
    P, Q = np.asarray(reference_vertices), np.asarray(target_vertices)
    pick = np.unique(np.concatenate([np.round(np.linspace(0, len(P) - 1, candidates)).astype(int),
                                     np.argmin(P, axis=0), np.argmax(P, axis=0)]))
    combos = np.array(list(itertools.combinations(range(len(pick)), 3)))

    def area(X):
        a, b, c = (X[pick[combos[:, k]]] for k in range(3))
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    dP = np.linalg.norm(np.ptp(P, axis=0)) or 1.0
    dQ = np.linalg.norm(np.ptp(Q, axis=0)) or 1.0
    best = pick[combos[int(np.argmax(np.minimum(area(P) / dP ** 2, area(Q) / dQ ** 2)))]]
    centre = P.mean(axis=0)
    return [int(v) for v in sorted(best, key=lambda v: np.linalg.norm(P[v] - centre))]


class PrismShellModel(ShellModel):
    """:class:`ShellModel` on a :class:`PrismMesh` with the growth of a mesh design.

    Parameters
    ----------
    prisms : PrismMesh
    target_vertices, target_normals : (nv, 3)
        The target mesh: the growth ``G = U0 + Z U1`` at each integration point is the design of
        :mod:`growshell.growth.mesh_design` at the point's own barycentric position (the vertex
        normals of both meshes interpolated there) and true Z.
    supports : three reference vertex numbers
    exact : bool
        ``G = sqrt(C(Z))`` exact at each point's Z (``[design] thickness_order = "exact"``)
        instead of ``U0 + Z U1``.
    correction : (MeshCorrectionGeometry, CorrectionBasis, coefficients) or None
        The correction of a compensated design (:func:`growshell.growth.mesh_correction.correction_of`):
        the growth is ``G (I + A + Z B)`` at every point, on the path too.
    (the others as for :class:`ShellModel`)
    """

    def __init__(self, prisms: PrismMesh, target_vertices, target_normals, order: int, mu: float, *, supports,
                 formulation: str = "displacement", pressure_order=None, compile: str = "real",
                 length_scale: float = 1.0, load: str = "linear", exact: bool = False, held=(), loads=None,
                 loads_follow_growth: bool = True, mount_later: bool = False, correction=None):
        self.exact = bool(exact)
        self.correction = correction
        self.target_vertices = np.asarray(target_vertices, float)
        self.target_normals = np.asarray(target_normals, float)
        super().__init__(prisms, None, None, order, mu, formulation=formulation, pressure_order=pressure_order,
                         supports=supports, compile=compile, length_scale=length_scale, load=load,
                         held=tuple(int(v) for v in held), loads=loads, loads_follow_growth=loads_follow_growth,
                         mount_later=mount_later)

    def _interpolated(self, space, values) -> np.ndarray:
        """Values of a GridFunction of ``space`` holding ``values`` at the integration points."""
        ngs = self.ngs
        g = ngs.GridFunction(space)
        g.vec.FV().NumPy()[:] = values
        out = ngs.GridFunction(self.irspace)
        out.Interpolate(g)
        return out.vec.FV().NumPy().copy()

    def _reference_fields(self) -> tuple[np.ndarray, np.ndarray]:
        ngs = self.ngs
        prisms = self.box
        element = np.rint(self._interpolated(ngs.L2(self.mesh, order=0), np.arange(self.mesh.ne))).astype(int)
        heights = np.repeat(np.linspace(0.0, prisms.thickness, prisms.layers + 1), prisms.n_vertices)
        Z = self._interpolated(ngs.H1(self.mesh, order=1), heights)
        face = element % prisms.n_faces
        self.Z_ip, self.face_ip = Z, face
        self.n_ip = self._vertex_field(prisms.normals)
        self._jac_ip = self._point_jacobians(face, self.n_ip, self._vertex_field(self.target_normals))
        G = self._growth_at(Z)
        return np.broadcast_to(np.eye(3), G.shape).copy(), G

    def _growth_at(self, Zp: np.ndarray, exact: bool | None = None) -> np.ndarray:
        """The growth at the points' physical thickness coordinates ``Zp``: exact (the root of
        ``C(Zp)``) or its first-order expansion ``U0 + Zp U1``, the growth of a thickened path
        shell (``GrowthProblem.growth_thickened``)."""
        from growshell.growth.exact_thickness import symmetric_root, shell_metric
        from growshell.growth.metric_design import metric_of_jacobians, stretch_of_metric

        if self.exact if exact is None else exact:
            G = symmetric_root(shell_metric(*self._jac_ip, Zp))
        else:
            if not hasattr(self, "U0_ip"):
                self.U0_ip, self.U1_ip = stretch_of_metric(*metric_of_jacobians(*self._jac_ip))
            G = self.U0_ip + Zp[:, None, None] * self.U1_ip
        if self.correction is None:
            return G
        from growshell.growth.correction import corrected

        if not hasattr(self, "_correction_ip"):
            from growshell.fem.mesh_compensation import point_fields

            geometry, basis, c = self.correction
            xi, frame = point_fields(self, geometry)
            self._correction_ip = basis.fields(c, xi[:, 0], xi[:, 1], frame)
        return corrected(G, Zp, *self._correction_ip)

    def _vertex_field(self, values: np.ndarray) -> np.ndarray:
        """A per-vertex vector field (constant through the thickness), interpolated at the points."""
        ngs = self.ngs
        layered = np.tile(values, (self.box.layers + 1, 1))
        return np.stack([self._interpolated(ngs.H1(self.mesh, order=1), layered[:, k]) for k in range(3)], axis=1)

    def _point_jacobians(self, face, n_ref, n_tgt):
        """``(X0, X1, x0, x1)``: both shells' Jacobians ``J0 + Z J1`` at the points (the mesh design's)."""
        F = self.box.faces
        def jacobians(V, N, n):
            p1, p2 = (V[F[:, 1]] - V[F[:, 0]])[face], (V[F[:, 2]] - V[F[:, 0]])[face]
            n1, n2 = (N[F[:, 1]] - N[F[:, 0]])[face], (N[F[:, 2]] - N[F[:, 0]])[face]
            return np.stack([p1, p2, n], axis=-1), np.stack([n1, n2, np.zeros_like(n1)], axis=-1)

        X0, X1 = jacobians(self.box.vertices, self.box.normals, n_ref)
        x0, x1 = jacobians(self.target_vertices, self.target_normals, n_tgt)
        return X0, X1, x0, x1

    def _thick_fields(self, c: float) -> tuple[np.ndarray, np.ndarray]:
        """The shell ``c`` times thicker, ``X_c = p + c Z n``, seen from the mesh ``y = p + Z n``:
        ``gradX = dX_c/dy = J_c J^-1`` with ``J = [p,1 + Z n,1 | p,2 + Z n,2 | n]`` per point."""
        prisms, f, Z, n = self.box, self.face_ip, self.Z_ip, self.n_ip
        V, N, F = prisms.vertices, prisms.normals, prisms.faces
        p1, p2 = (V[F[:, 1]] - V[F[:, 0]])[f], (V[F[:, 2]] - V[F[:, 0]])[f]
        n1, n2 = (N[F[:, 1]] - N[F[:, 0]])[f], (N[F[:, 2]] - N[F[:, 0]])[f]
        J = np.stack([p1 + Z[:, None] * n1, p2 + Z[:, None] * n2, n], axis=-1)
        Jc = np.stack([p1 + c * Z[:, None] * n1, p2 + c * Z[:, None] * n2, c * n], axis=-1)
        return Jc @ np.linalg.inv(J), self._growth_at(c * Z, exact=self.exact and c == 1.0)

    def _at_points(self, points: np.ndarray) -> np.ndarray:
        values = np.asarray(self.u(self.mesh(points[:, 0], points[:, 1], points[:, 2])), float)
        return values.reshape(len(points), 3)

    def rescale_state(self, c_new: float) -> None:
        """:meth:`ShellModel.rescale_state` on the prisms: ``phi = X_c(y) + u(y)``,
        ``X_c(y) = y + (c - 1) Z n``, the base point of ``y`` is ``y - Z n`` (a hair inside)."""
        c_old = self.thickness_factor
        y, Z, n = self.ip, self.Z_ip[:, None], self.n_ip
        base = y - Z * n + 1e-9 * self.box.thickness * n
        phi = y + (c_old - 1.0) * Z * n + self._at_points(y)
        phi_0 = base + self._at_points(base)
        phi_new = phi_0 + (c_new / c_old) * (phi - phi_0)
        u_new = phi_new - (y + (c_new - 1.0) * Z * n)
        self.set_thickness_factor(c_new)
        self._set_displacement_at_ips(u_new)

    def _held_dofs(self):
        """The dofs of every node (vertex, edge, face) whose vertices all lie over a held
        reference vertex, through all layers; held at ``s`` times the P1 displacement to the
        target prisms ``x_v + c Z n_t,v`` (vertex dofs; the higher-order ones 0)."""
        from growshell.fem.loading import HeldDofs

        ngs, prisms = self.ngs, self.box
        nv = prisms.n_vertices
        ref = np.asarray(self.held_part, dtype=np.int64)
        column = np.concatenate([ref + k * nv for k in range(prisms.layers + 1)])
        held = np.zeros(self.mesh.nv, dtype=bool)
        held[column] = True
        vertex_dofs = self.vertex_dofs()[column]
        higher = [d for kind, nodes in ((ngs.EDGE, self.mesh.edges), (ngs.FACE, self.mesh.faces))
                  for node in nodes if all(held[v.nr] for v in node.vertices)
                  for d in self.V.GetDofNrs(ngs.NodeId(kind, node.nr)) if d >= 0]
        indices = np.concatenate([vertex_dofs.ravel(), np.asarray(higher, dtype=np.int64)])
        heights = np.repeat(np.linspace(0.0, prisms.thickness, prisms.layers + 1), len(ref))[:, None]
        tiled = np.tile(ref, prisms.layers + 1)

        def values_at(c: float) -> np.ndarray:
            target = self.target_vertices[tiled] + c * heights * self.target_normals[tiled]
            reference = prisms.vertices[tiled] + c * heights * prisms.normals[tiled]
            return np.concatenate([(target - reference).ravel(), np.zeros(len(higher))])

        return HeldDofs(indices, values_at, {"clamped_vertices": int(len(ref)), "dofs": int(indices.size)})

    def _pressure_potential(self, u):
        """``(p/3) phi . cof(F) N`` over the base or top face (``N`` the outward normal, ``F = I +
        grad u``): minus the work of the pressure on the enclosed volume, the face's edges held.
        ``phi`` is the mesh position plus ``u``: exact at the real thickness, where loads act."""
        ngs = self.ngs
        N = ngs.specialcf.normal(3)
        F = ngs.Id(3) + ngs.grad(u).Trace()     # I + grad u P: F on the tangent plane, F N = N
        col = [F[:, k] for k in range(3)]
        cof = [ngs.Cross(col[1], col[2]), ngs.Cross(col[2], col[0]), ngs.Cross(col[0], col[1])]
        area_normal = N[0] * cof[0] + N[1] * cof[1] + N[2] * cof[2]   # cof(F) N = F a x F b
        phi = ngs.CoefficientFunction((ngs.x, ngs.y, ngs.z)) + u.Trace()
        density = self.p_load * (self.loads.pressure / 3.0) * ngs.InnerProduct(phi, area_normal)
        return density, ngs.ds(definedon=self.mesh.Boundaries(self.loads.pressure_face))

    def _state_at_ips(self) -> tuple[np.ndarray, np.ndarray]:
        return self.ip.copy(), self._at_points(self.ip)

    def _support_nodes(self, supports):
        return [(int(v), np.asarray(self.box.points[v], float)) for v in supports]

    def _support_info(self, supports) -> dict:
        return {"vertices": [int(v) for v in supports]}

    def current_points(self, vec=None) -> np.ndarray:
        """The deformed prism vertices ``X_c + u`` (``X_c``: the reference at the thickness factor)."""
        prisms = self.box
        Z = np.repeat(np.linspace(0.0, prisms.thickness, prisms.layers + 1), prisms.n_vertices)[:, None]
        normals = np.tile(prisms.normals, (prisms.layers + 1, 1))
        return prisms.points + (self.thickness_factor - 1.0) * Z * normals + self.vertex_displacements(vec)

    def vertex_dofs(self) -> np.ndarray:
        """``(mesh.nv, 3)``: the x, y, z dofs of each prism vertex in the displacement space (its
        vertex dofs hold the values there), computed once."""
        if not hasattr(self, "_vertex_dofs"):
            ngs = self.ngs
            self._vertex_dofs = np.array([[d for d in self.V.GetDofNrs(ngs.NodeId(ngs.VERTEX, v)) if d >= 0][:3]
                                          for v in range(self.mesh.nv)])
        return self._vertex_dofs

    def vertex_displacements(self, vec=None) -> np.ndarray:
        """The displacement at every prism vertex ``(layers + 1) * nv, 3`` (vertex dofs of the H1 space)."""
        values = (self.gfu.vec if vec is None else vec)
        u = values[self.urange] if self.urange is not None else values
        return u.FV().NumPy()[self.vertex_dofs()]
