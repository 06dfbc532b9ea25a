"""The two discretisations a :class:`~growshell.fem.model.shell_model.ShellModel` takes (NGSolve).

A region is the mesh of one model and what its geometry answers: the reference map's
Jacobian ``gradX`` and the growth ``G`` at the integration points, the same for a shell
thickened ``c`` times (:mod:`growshell.fem.model.thickened`), the supports, the held dofs and the
pressure's face potential.  Everything else (energy, Newton, laws, loads) is the model's.

- :class:`BoxRegion`: hexahedra of the parameter box ``Omega_r x [0, 2h]`` of a formula case,
  the reference map ``X = s + Z n`` (``Eq:2``) interpolated in the displacement's space (its
  Jacobian that of the interpolant: isoparametric, see :meth:`BoxRegion.interpolated_jacobian`) and
  a :class:`GrowthField`;
- :class:`PrismRegion`: prisms extruded from a triangle mesh along its vertex normals (a mesh
  case), ``gradX = I`` in the physical coordinates and the mesh design's growth at every
  point's own barycentric position and true Z.

One region per model: it keeps the fields of that model's integration points.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BoxRegion", "PrismRegion"]


def _interpolated_at_points(model, space, values) -> np.ndarray:
    """Values of a GridFunction of ``space`` holding ``values``, at the model's integration points."""
    ngs = model.ngs
    g = ngs.GridFunction(space)
    g.vec.FV().NumPy()[:] = values
    out = ngs.GridFunction(model.irspace)
    out.Interpolate(g)
    return out.vec.FV().NumPy().copy()


class BoxRegion:
    """The parameter box of a formula case (coordinates theta1, theta2, Z).

    Parameters
    ----------
    box : growshell.fem.discretisations.box.BoxMesh
    refmap : growshell.fem.model.reference_map.ReferenceMap
    growth : growshell.fem.model.growth_field.GrowthField
    target : tuple of 3 sympy.Expr
        The target base surface (where the clamps hold the shell).
    """

    kind = "formula"

    def __init__(self, box, refmap, growth, target):
        self.box, self.mesh, self.periodic = box, box.mesh, bool(box.periodic)
        self.refmap, self.growth, self.target = refmap, growth, target

    def interpolated_jacobian(self, model, c: float = 1.0) -> np.ndarray:
        """``gradX`` ``(N, 3, 3)`` at the integration points: the Jacobian of the reference
        position ``X(theta1, theta2, c z)`` interpolated in the displacement's space ``model.V``
        (isoparametric: the reference and the grown position ``X_h + u`` are polynomials of
        the same space).

        With the exact Jacobian the displacement ``u = x - X`` must carry the reference's
        ``-X`` alone, and its interpolation error in theta1 stays of the size of the reference
        radius where the target closes to a point: at the apple's pole, by estimate, a few per cent
        of the hoop stretch at the innermost integration points, 3.7e-4 of the diagonal in the
        grown shape, and a Newton creep of 15 iterations.  With the interpolant's Jacobian the
        position ``X_h + u`` interpolates ``x`` itself, whose error there falls with the radius
        (the apple: 8.7e-8, 2 iterations; docs/benchmarks.md, "An isoparametric reference").
        The shell at s = 0 is still exactly stress-free (``u = 0``: ``A = I``)."""
        from growshell.fem.model.coefficients import coordinate_cfs, matrix_to_cf

        ngs, n = model.ngs, model.ip.shape[0]
        variables = {**coordinate_cfs(), "Z": float(c) * ngs.z}
        X = matrix_to_cf(self.refmap.X, variables)
        X_h = ngs.GridFunction(model.V)
        X_h.Set(ngs.CoefficientFunction(tuple(X[i, 0] for i in range(3))))
        g = ngs.GridFunction(model.ir9)
        g.Interpolate(ngs.grad(X_h).Reshape((9,)))
        return g.vec.FV().NumPy().reshape(3, 3, n).transpose(2, 0, 1).copy()

    def reference_fields(self, model) -> tuple[np.ndarray, np.ndarray]:
        """``(gradX, G)`` at the integration points, each ``(N, 3, 3)``: the interpolated
        reference's Jacobian (:meth:`interpolated_jacobian`) and the exact growth."""
        ngs, n = model.ngs, model.ip.shape[0]
        gradX = self.interpolated_jacobian(model)
        Gcf = self.growth.coefficient()
        if Gcf is not None:
            g = ngs.GridFunction(model.ir9)
            g.Interpolate(Gcf.Reshape((9,)))
            G = g.vec.FV().NumPy().reshape(3, 3, n).transpose(2, 0, 1).copy()
        else:
            G = self.growth(model.ip[:, 0], model.ip[:, 1], model.ip[:, 2])
        return gradX, G

    def thick_fields(self, model, c: float) -> tuple[np.ndarray, np.ndarray]:
        """``(gradX, G)`` at the integration points of the shell ``c`` times thicker (``Z = c z``):
        the interpolated Jacobian of ``X(theta1, theta2, c z)`` in the mesh coordinates (its
        third column has the factor c) and the exact growth at the true Z."""
        t1, t2, z = model.ip[:, 0], model.ip[:, 1], c * model.ip[:, 2]
        gX = self.interpolated_jacobian(model, c)
        return gX, (self.growth if c == 1.0 else self.growth.thickened)(t1, t2, z)

    def position(self):
        """numpy ``X(t1, t2, Z) -> (..., 3)`` of the reference shell, made once."""
        if not hasattr(self, "_X_numeric"):
            self._X_numeric = self.refmap.numeric_position()
        return self._X_numeric

    def support_nodes(self, supports) -> list[tuple[int, np.ndarray]]:
        """``(mesh vertex number, reference position)`` of the three support vertices (i, j); a
        distributed mesh: the number in this rank's part, None where the vertex is not in it."""
        from growshell.fem.parallel import local_vertex

        X0, box = self.position(), self.box
        return [(local_vertex(self.mesh, (box.t1[i], box.t2[j], box.z[0]), box.vertex[i, j, 0]),
                 np.asarray(X0(box.t1[i], box.t2[j], box.z[0]), float)) for i, j in supports]

    def support_info(self, supports) -> dict:
        box = self.box
        return {"vertices": [[int(i), int(j)] for i, j in supports],
                "theta": [[float(box.t1[i]), float(box.t2[j])] for i, j in supports]}

    def state_at_ips(self, model) -> tuple[np.ndarray, np.ndarray]:
        """``(X, u)`` at the integration points (real thickness): reference position, displacement."""
        from growshell.fem.measurement.sampling import evaluate

        t1, t2, z = model.ip[:, 0], model.ip[:, 1], model.ip[:, 2]
        return self.position()(t1, t2, z), evaluate(model, model.u, t1, t2, z)

    def rescale_state(self, model, c_new: float) -> np.ndarray:
        """The displacement at the integration points after the thickness factor became
        ``c_new``, the base surface kept and the fibres stretched:
        ``phi_new = phi_0 + (c_new / c) (phi - phi_0)``, ``phi_0`` the base position."""
        from growshell.fem.measurement.sampling import evaluate

        c_old, X = model.thickness_factor, self.position()
        t1, t2, z = model.ip[:, 0], model.ip[:, 1], model.ip[:, 2]
        zero = np.zeros_like(z)
        phi_z = X(t1, t2, c_old * z) + evaluate(model, model.u, t1, t2, z)
        phi_0 = X(t1, t2, zero) + evaluate(model, model.u, t1, t2, zero)
        phi_new = phi_0 + (c_new / c_old) * (phi_z - phi_0)
        return phi_new - X(t1, t2, c_new * z)

    def held_dofs(self, model):
        """The :class:`growshell.fem.model.boundary.HeldDofs` of the clamped box faces."""
        from growshell.fem.model.boundary import held_face_dofs

        return held_face_dofs(model, model.held_part)

    def pressure_potential(self, model, u):
        """``(density, ds)`` of the pressure on the base or top face (:func:`growshell.fem.model.boundary.pressure_potential`)."""
        from growshell.fem.model.boundary import pressure_potential

        return pressure_potential(model, u)


class PrismRegion:
    """Prisms extruded from a reference triangle mesh (:class:`growshell.fem.discretisations.prisms.PrismMesh`).

    Parameters
    ----------
    prisms : PrismMesh
    target_vertices, target_normals : (nv, 3)
        The target mesh: the growth ``G = U0 + Z U1`` at each integration point is the design
        of :mod:`growshell.growth.mesh_design` at the point's own barycentric position (the
        vertex normals of both meshes interpolated there) and true Z.
    exact : bool
        ``G = sqrt(C(Z))`` exact at each point's Z (``[design] thickness_order = "exact"``).
    correction : (MeshCorrectionGeometry, CorrectionBasis, coefficients) or None
        A compensated design's correction: the growth is ``G (I + A + Z B)`` at every point.
    growth_override : callable or None
        ``(faces (N,), Zp (N,)) -> (N, 3, 3)``: the growth at the points instead of the design's
        (a layered program, :mod:`growshell.fabrication.verify`), at the real thickness.

    ``prisms.mesh`` may be a rank's part of the distributed prisms (:mod:`growshell.fem.parallel`):
    what the region reads from the serial numbering (the vertex layers, the face of each prism)
    goes through :attr:`numbers`, and the vertex values it returns are the serial mesh's, on
    every rank.
    """

    kind = "mesh"
    periodic = False

    def __init__(self, prisms, target_vertices, target_normals, exact: bool = False, correction=None,
                 growth_override=None):
        self.prisms, self.mesh = prisms, prisms.mesh
        self.target_vertices = np.asarray(target_vertices, float)
        self.target_normals = np.asarray(target_normals, float)
        self.exact, self.correction = bool(exact), correction
        self.growth_override = growth_override
        from growshell.fem.parallel import serial_numbers
        from growshell.geometry.prisms import prism_cells

        self.numbers = serial_numbers(self.mesh, prisms.points, prism_cells(prisms.faces, prisms.n_vertices,
                                                                            prisms.layers))

    # ------------------------------------------------------------------ fields at the points
    def vertex_field(self, model, values: np.ndarray) -> np.ndarray:
        """A per-vertex vector field (constant through the thickness), interpolated at the points."""
        layered = np.tile(values, (self.prisms.layers + 1, 1))[self.numbers.vertices]
        P1 = model.ngs.H1(self.mesh, order=1)
        return np.stack([_interpolated_at_points(model, P1, layered[:, k]) for k in range(3)], axis=1)

    def scalar_vertex_field(self, model, values: np.ndarray) -> np.ndarray:
        """A per-vertex scalar (constant through the thickness) at the points."""
        return _interpolated_at_points(model, model.ngs.H1(self.mesh, order=1),
                                       np.tile(values, self.prisms.layers + 1)[self.numbers.vertices])

    def reference_fields(self, model) -> tuple[np.ndarray, np.ndarray]:
        ngs, prisms = model.ngs, self.prisms
        element = np.rint(_interpolated_at_points(model, ngs.L2(self.mesh, order=0),
                                                  self.numbers.elements)).astype(int)
        heights = np.repeat(prisms.heights, prisms.n_vertices)[self.numbers.vertices]
        self.Z_ip = _interpolated_at_points(model, ngs.H1(self.mesh, order=1), heights)
        self.face_ip = element % prisms.n_faces
        self.n_ip = self.vertex_field(model, prisms.normals)
        self._jac_ip = (*self._shell_jacobians(prisms.vertices, prisms.normals, self.n_ip),
                        *self._shell_jacobians(self.target_vertices, self.target_normals,
                                               self.vertex_field(model, self.target_normals)))
        G = self.growth_at(model, self.Z_ip)
        return np.broadcast_to(np.eye(3), G.shape).copy(), G

    def growth_at(self, model, Zp: np.ndarray, exact: bool | None = None) -> np.ndarray:
        """The growth at the points' physical thickness coordinates ``Zp``: exact (the root of
        ``C(Zp)``) or its first-order expansion ``U0 + Zp U1`` (the growth of a thickened path shell)."""
        from growshell.growth.exact_thickness import shell_metric, symmetric_root
        from growshell.growth.metric_design import metric_of_jacobians, stretch_of_metric

        if self.growth_override is not None:
            return self.growth_override(self.face_ip, Zp)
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
            geometry, basis, c = self.correction
            xi, frame = self.correction_fields(model, geometry)
            self._correction_ip = basis.fields(c, xi[:, 0], xi[:, 1], frame)
        return corrected(G, Zp, *self._correction_ip)

    def growth_of_member(self, model, vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """The growth ``(N, 3, 3)`` at the points for the target mesh replaced by ``vertices``,
        ``normals`` (nv, 3; the reference's faces): the design of a growth history's member
        ``x_s`` (:class:`growshell.growth.mesh_history.MeshStepGrowth`), exact or first order as
        :meth:`growth_at`, at the real thickness; a compensated design's correction is not applied
        (a held shell, the only one compensated, grows along the ramp)."""
        from growshell.growth.exact_thickness import shell_metric, symmetric_root
        from growshell.growth.metric_design import metric_of_jacobians, stretch_of_metric

        x0, x1 = self._shell_jacobians(vertices, normals, self.vertex_field(model, np.asarray(normals, float)))
        X0, X1 = self._jac_ip[:2]
        if self.exact:
            return symmetric_root(shell_metric(X0, X1, x0, x1, self.Z_ip))
        U0, U1 = stretch_of_metric(*metric_of_jacobians(X0, X1, x0, x1))
        return U0 + self.Z_ip[:, None, None] * U1

    def correction_fields(self, model, geometry) -> tuple[np.ndarray, np.ndarray]:
        """``(xi (N, 2), frame (N, 3, 3))`` of a mesh correction's coordinates at the points
        (the vertex values interpolated, the frame made tangent to the interpolated normal)."""
        xi = np.stack([self.scalar_vertex_field(model, geometry.xi[:, k]) for k in range(2)], axis=1)
        return xi, geometry.frames(self.vertex_field(model, geometry.a1), self.n_ip)

    def _shell_jacobians(self, vertices, normals, n_points) -> tuple[np.ndarray, np.ndarray]:
        """``(J0, J1)`` at the points of the shell ``p + Z n`` of a mesh with the reference's
        faces: ``J0 = [p,1 | p,2 | n]``, ``J1 = [n,1 | n,2 | 0]`` (derivatives along the face's
        edges; ``n_points``: the vertex normals interpolated at the points)."""
        F, f = self.prisms.faces, self.face_ip
        V, N = np.asarray(vertices, float), np.asarray(normals, float)
        p1, p2 = (V[F[:, 1]] - V[F[:, 0]])[f], (V[F[:, 2]] - V[F[:, 0]])[f]
        n1, n2 = (N[F[:, 1]] - N[F[:, 0]])[f], (N[F[:, 2]] - N[F[:, 0]])[f]
        return np.stack([p1, p2, n_points], axis=-1), np.stack([n1, n2, np.zeros_like(n1)], axis=-1)

    def thick_fields(self, model, c: float) -> tuple[np.ndarray, np.ndarray]:
        """The shell ``c`` times thicker, ``X_c = p + c Z n``, seen from the mesh ``y = p + Z n``:
        ``gradX = dX_c/dy = J_c J^-1`` with ``J = [p,1 + Z n,1 | p,2 + Z n,2 | n]`` per point."""
        J0, J1 = self._jac_ip[:2]
        Z = self.Z_ip[:, None, None]
        J, Jc = J0 + Z * J1, J0 + c * Z * J1
        Jc[:, :, 2] *= c
        return Jc @ np.linalg.inv(J), self.growth_at(model, c * self.Z_ip, exact=self.exact and c == 1.0)

    # ------------------------------------------------------------------ states
    def at_points(self, model, points: np.ndarray) -> np.ndarray:
        values = np.asarray(model.u(self.mesh(points[:, 0], points[:, 1], points[:, 2])), float)
        return values.reshape(len(points), 3)

    def rescale_state(self, model, c_new: float) -> np.ndarray:
        """As :meth:`BoxRegion.rescale_state`: ``phi = X_c(y) + u(y)``, ``X_c(y) = y + (c - 1) Z n``,
        the base point of ``y`` is ``y - Z n`` (a hair inside)."""
        c_old = model.thickness_factor
        y, Z, n = model.ip, self.Z_ip[:, None], self.n_ip
        base = y - Z * n + 1e-9 * self.prisms.thickness * n
        phi = y + (c_old - 1.0) * Z * n + self.at_points(model, y)
        phi_0 = base + self.at_points(model, base)
        phi_new = phi_0 + (c_new / c_old) * (phi - phi_0)
        return phi_new - (y + (c_new - 1.0) * Z * n)

    def state_at_ips(self, model) -> tuple[np.ndarray, np.ndarray]:
        return model.ip.copy(), self.at_points(model, model.ip)

    def vertex_dofs(self, model) -> np.ndarray:
        """``(mesh.nv, 3)``: the x, y, z dofs of each prism vertex in the displacement space."""
        if not hasattr(self, "_vertex_dofs"):
            ngs = model.ngs
            self._vertex_dofs = np.array([[d for d in model.V.GetDofNrs(ngs.NodeId(ngs.VERTEX, v)) if d >= 0][:3]
                                          for v in range(self.mesh.nv)], dtype=np.int64).reshape(-1, 3)
        return self._vertex_dofs

    def vertex_displacements(self, model, vec=None) -> np.ndarray:
        """The displacement at every prism vertex ``((layers + 1) nv, 3)`` (vertex dofs of the H1
        space; distributed: gathered in the serial numbering on every rank)."""
        values = model.gfu.vec if vec is None else vec
        u = values[model.urange] if model.urange is not None else values
        return self.numbers.gathered(u.FV().NumPy()[self.vertex_dofs(model)])

    def current_points(self, model, vec=None, thickness_factor: float | None = None) -> np.ndarray:
        """The deformed prism vertices ``X_c + u`` (``X_c``: the reference at the thickness factor)."""
        prisms = self.prisms
        c = model.thickness_factor if thickness_factor is None else thickness_factor
        Z = np.repeat(prisms.heights, prisms.n_vertices)[:, None]
        normals = np.tile(prisms.normals, (prisms.layers + 1, 1))
        return prisms.points + (c - 1.0) * Z * normals + self.vertex_displacements(model, vec)

    def surface_points(self, model, vec=None) -> np.ndarray:
        """The grown surface ``Z = 0`` at the reference vertices, ``(nv, 3)``: a vertex layer
        where one lies at Z = 0 (the bottom on the base), else the displacement evaluated at the
        vertices (the middle of the prisms' vertical edges, for an odd number of layers)."""
        prisms = self.prisms
        nv = prisms.n_vertices
        layer = np.flatnonzero(np.abs(prisms.heights) <= 1e-12 * prisms.thickness)
        if layer.size:
            k = int(layer[0])
            return self.current_points(model, vec)[k * nv:(k + 1) * nv]
        state = model.ngs.GridFunction(model.fes)
        state.vec.data = model.gfu.vec if vec is None else vec
        u = state.components[0] if model.urange is not None else state
        from growshell.fem.parallel import evaluate_at

        p = prisms.vertices
        return p + evaluate_at(u, self.mesh, p[:, 0], p[:, 1], p[:, 2])

    # ------------------------------------------------------------------ supports and loads
    def support_nodes(self, supports):
        """``(mesh vertex number, reference position)`` of the support vertices (distributed: the
        number in this rank's part, None where the vertex is not in it)."""
        return [(self.numbers.local(v), np.asarray(self.prisms.points[v], float)) for v in supports]

    def support_info(self, supports) -> dict:
        return {"vertices": [int(v) for v in supports]}

    def held_dofs(self, model):
        """The dofs of every node (vertex, edge, face) whose vertices all lie over a held
        reference vertex, through all layers; held at ``s`` times the P1 displacement to the
        target prisms ``x_v + c Z n_t,v`` (vertex dofs; the higher-order ones 0)."""
        from growshell.fem.model.boundary import HeldDofs

        ngs, prisms, mesh = model.ngs, self.prisms, self.mesh
        nv = prisms.n_vertices
        ref = np.asarray(model.held_part, dtype=np.int64)
        column = np.concatenate([ref + k * nv for k in range(prisms.layers + 1)])
        held = np.zeros(mesh.nv, dtype=bool)
        held[column] = True
        vertex_dofs = self.vertex_dofs(model)[column]
        higher = [d for kind, nodes in ((ngs.EDGE, mesh.edges), (ngs.FACE, mesh.faces))
                  for node in nodes if all(held[v.nr] for v in node.vertices)
                  for d in model.V.GetDofNrs(ngs.NodeId(kind, node.nr)) if d >= 0]
        indices = np.concatenate([vertex_dofs.ravel(), np.asarray(higher, dtype=np.int64)])
        heights = np.repeat(prisms.heights, len(ref))[:, None]
        tiled = np.tile(ref, prisms.layers + 1)

        def values_at(c: float) -> np.ndarray:
            target = self.target_vertices[tiled] + c * heights * self.target_normals[tiled]
            reference = prisms.vertices[tiled] + c * heights * prisms.normals[tiled]
            return np.concatenate([(target - reference).ravel(), np.zeros(len(higher))])

        return HeldDofs(indices, values_at, {"clamped_vertices": int(len(ref)), "dofs": int(indices.size)})

    def pressure_potential(self, model, u):
        """``(p/3) phi . cof(F) N`` over the base or top face (``N`` the outward normal, ``F = I +
        grad u``): minus the work of the pressure on the enclosed volume, the face's edges held.
        ``phi`` is the mesh position plus ``u``: exact at the real thickness, where loads act."""
        ngs = model.ngs
        N = ngs.specialcf.normal(3)
        F = ngs.Id(3) + ngs.grad(u).Trace()     # I + grad u P: F on the tangent plane, F N = N
        col = [F[:, k] for k in range(3)]
        cof = [ngs.Cross(col[1], col[2]), ngs.Cross(col[2], col[0]), ngs.Cross(col[0], col[1])]
        area_normal = N[0] * cof[0] + N[1] * cof[1] + N[2] * cof[2]   # cof(F) N = F a x F b
        phi = ngs.CoefficientFunction((ngs.x, ngs.y, ngs.z)) + u.Trace()
        density = model.p_load * (model.loads.pressure / 3.0) * ngs.InnerProduct(phi, area_normal)
        return density, ngs.ds(definedon=self.mesh.Boundaries(model.loads.pressure_face))

    def target_displacement(self, model):
        """The displacement of the designed target prisms ``x_v + Z n_t,v``: their vertex values
        (the P1 part), the higher-order dofs zero; a new vector of the model's space."""
        from growshell.geometry.prisms import prism_points

        prisms = self.prisms
        tgt = prism_points(self.target_vertices, self.target_normals, prisms.thickness, prisms.layers, prisms.bottom)
        gf = model.ngs.GridFunction(model.V)
        gf.vec[:] = 0.0
        local = self.numbers.vertices
        gf.vec.FV().NumPy()[self.vertex_dofs(model)] = tgt[local] - prisms.points[local]
        return gf
