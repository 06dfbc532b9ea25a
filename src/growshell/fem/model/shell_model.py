"""The finite element model of a growing shell on the parameter box (NGSolve).

Unknown: the displacement ``u(theta1, theta2, Z)`` (VectorH1, periodic in theta1 for a
closed reference), and for the mixed formulation a discontinuous pressure ``p``.  With
``M_s = G_s gradX`` and ``G_s = I + s (G - I)`` the energy per parameter volume is
``det(M_s) W((gradX + grad u) M_s^-1)``.  ``gradX``, ``M_s^-1`` and ``det M_s`` live at the
integration points (IntegrationRuleSpace): ``gradX`` is the region's (a formula case's: the
Jacobian of the reference interpolated in the displacement's space, isoparametric; a mesh
case's: I), and the growth is exact there, symbolic growth being compiled from sympy and
tabulated growth evaluated by bicubic splines.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from growshell.errors import GrowshellError
from growshell.fem.model.compilation import real_compile
from growshell.fem.model.boundary import Boundary, HeldShellMixin
from growshell.fem.model.thickened import ThickenedShellMixin
from growshell.fem.model.linear_solvers import BDDC_SPACE_FLAGS, LINEAR_SOLVERS, make_linear_solver
from growshell.fem.model.material import compressible_density, mixed_density
from growshell.fem import parallel
from growshell.settings import LOADS

__all__ = ["ShellModel"]

log = logging.getLogger(__name__)


def right_stretch(G):
    """``U = sqrt(G^T G)`` of each 3x3 tensor in ``G (..., 3, 3)`` (polar decomposition G = R U).

    For an isotropic law the energy ``J_G W(F G^-1)`` depends on ``G`` only through
    ``G^T G``, so ``G`` and ``U`` give the same grown state; ``U`` has no rotational part.
    """
    G = np.asarray(G, float)
    w, V = np.linalg.eigh(np.swapaxes(G, -1, -2) @ G)
    return (V * np.sqrt(np.maximum(w, 0.0))[..., None, :]) @ np.swapaxes(V, -1, -2)


class ShellModel(HeldShellMixin, ThickenedShellMixin):
    """Energy, gradient and trust-region Newton steps of one discretisation.

    Parameters
    ----------
    region : growshell.fem.discretisations.regions.BoxRegion or PrismRegion
        The mesh and its geometry: the parameter box of a formula case or the prisms of a
        mesh case (reference fields, supports, held dofs, the pressure's face).
    order : int
        Polynomial order of the displacement.
    mu : float
        Shear modulus.
    formulation : "displacement" or "mixed"
    pressure_order : int
        Order of the discontinuous pressure (mixed only).
    supports : three support nodes of the region (box: (i, j) index pairs; prisms: vertex numbers)
        Used when nothing is held: they remove the rigid motions only.
    compile : "real" (C++ code), "plain" or "none"
    boundary : growshell.fem.model.boundary.Boundary, optional
        What is clamped and loaded, and how the loads and clamps follow the growth.
    linear_solver : "direct" or "iterative"
        The solver of the Newton steps (:mod:`growshell.fem.model.linear_solvers`): sparse
        Cholesky, or BDDC-preconditioned CG inside an inexact Newton method.
    """

    def __init__(self, region, order: int, mu: float, *, formulation: str = "displacement",
                 pressure_order: int | None = None, supports=None, compile: str = "real",
                 length_scale: float = 1.0, load: str = "linear", boundary: Boundary | None = None,
                 linear_solver: str = "direct"):
        import ngsolve as ngs

        if linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"unknown linear solver {linear_solver!r}")
        self.linear_solver_kind = linear_solver

        t0 = time.perf_counter()
        self.ngs, self.region, self.mesh = ngs, region, region.mesh
        self.order, self.formulation = int(order), formulation
        if load not in LOADS:
            raise ValueError(f"unknown load {load!r}")
        self.load = load
        self.mu_value = float(mu)
        self.length_scale = float(length_scale)
        self._set_boundary(boundary or Boundary())
        self.p_load = ngs.Parameter(0.0)   # the load factor
        self.p_thick = ngs.Parameter(1.0)  # the thickness factor (in the pressure's face map)
        self.load_factor = 0.0
        self._spaces(formulation, pressure_order)
        self._fields_at_points()
        self.s = None

        # --- material parameters (changeable without rebuilding the forms)
        self.p_mu = ngs.Parameter(self.mu_value)
        self.p_lam = ngs.Parameter(0.0)       # displacement: lambda
        self.p_invlam = ngs.Parameter(0.0)    # mixed: 1/lambda (0: incompressible)
        self.p_invrho = ngs.Parameter(0.0)    # mixed: augmented Lagrangian 1/rho
        self.gf_pk = ngs.GridFunction(self.Q) if self.Q is not None else None
        self.incompressible = False
        self._compile_mode = compile
        self._build_forms(compile)

        # --- supports: three base vertices, 3 + 2 + 1 components
        self.freedofs = ngs.BitArray(self.fes.FreeDofs(True))  # coupling dofs (static condensation)
        self.support_info = self._constrain(supports)
        self.volume = float(parallel.total(np.sum(self._weights_ip() * self.det_gradX)))
        self.timings = {"setup": time.perf_counter() - t0}
        self.counters = {"hessian": 0, "factor": 0, "energy": 0, "gradient": 0, "krylov": 0}
        self.linear_solver = make_linear_solver(self, linear_solver)
        #: True where the Newton steps are solved inexactly (the solver passes a forcing term).
        self.inexact = self.linear_solver.inexact
        log.info("model: %d elements, order %d, %s, %d dofs (%d coupling)", parallel.total(self.mesh.ne), self.order,
                 formulation, self.fes.ndofglobal, self.free_coupling_dofs())

    def _set_boundary(self, boundary: Boundary) -> None:
        self.held_part = tuple(boundary.held)
        self.mount_later = bool(boundary.mount_later) and bool(self.held_part)
        self.loads = boundary.loads if boundary.loads is not None and boundary.loads.any else None
        self.loads_follow_growth = bool(boundary.loads_follow_growth)

    def _spaces(self, formulation: str, pressure_order: int | None) -> None:
        """The displacement space (periodic in theta1 where the region is) and, for the mixed
        formulation, the discontinuous pressure."""
        ngs, mesh = self.ngs, self.mesh
        # the iterative solver's BDDC: vertices only in the coarse space (the edges, one dof each
        # at order 2, would make the coarse problem as large as a direct solve's)
        extra = dict(BDDC_SPACE_FLAGS) if self.linear_solver_kind == "iterative" else {}
        V = ngs.VectorH1(mesh, order=self.order, **extra)
        self.V = ngs.Periodic(V) if self.region.periodic else V
        if formulation == "mixed":
            self.pressure_order = max(0, self.order - 2) if pressure_order is None else int(pressure_order)
            self.Q = ngs.L2(mesh, order=self.pressure_order)
            self.fes = ngs.FESpace([self.V, self.Q])
            self.urange, self.prange = self.fes.Range(0), self.fes.Range(1)
        elif formulation == "displacement":
            self.pressure_order = self.Q = self.urange = self.prange = None
            self.fes = self.V
        else:
            raise ValueError(f"unknown formulation {formulation!r}")
        self.gfu = ngs.GridFunction(self.fes)
        self.u = self.gfu.components[0] if self.Q is not None else self.gfu

    def _fields_at_points(self) -> None:
        """The integration points, and ``gradX``, ``G``, ``G gradX`` there (the region's)."""
        from ngsolve.comp import IntegrationRuleSpace

        ngs = self.ngs
        self.irspace = IntegrationRuleSpace(self.mesh, order=self.order)
        self.intrules = self.irspace.GetIntegrationRules()
        self.ir9 = ngs.VectorValued(self.irspace, 9)
        coords = []
        for c in (ngs.x, ngs.y, ngs.z):
            g = ngs.GridFunction(self.irspace)
            g.Interpolate(c)
            coords.append(g.vec.FV().NumPy().copy())
        self.ip = np.stack(coords, axis=1)  # (N, 3): the mesh coordinates (theta1, theta2, Z on the box)
        n = self.ip.shape[0]
        self.gf_gradX = ngs.GridFunction(self.ir9)
        gradX, G = self.region.reference_fields(self)
        self.gf_gradX.vec.FV().NumPy()[:] = gradX.transpose(1, 2, 0).reshape(9 * n)
        self.gradX_ip = gradX
        if not np.all(np.isfinite(G)):
            raise GrowshellError("the growth tensor is not finite at some integration points")
        self.G_ip = G
        self.MG_ip = self.path_growth(G) @ gradX  # G gradX (U gradX for the stretch load)
        self.det_gradX = np.linalg.det(gradX)
        if not np.all(self.det_gradX > 0):   # (a NaN fails too; a rank without elements passes)
            raise GrowshellError("the reference shell map X = s + Z n is singular or inverted "
                                 "(shell too thick for its curvature?)")
        if not (np.all(np.linalg.det(G) > 0) and np.all(np.linalg.det(self.MG_ip) > 0)):
            raise GrowshellError("the growth tensor has det G <= 0 or not finite at some integration points")
        self.gf_Minv = ngs.GridFunction(self.ir9)
        self.gf_detM = ngs.GridFunction(self.irspace)
        self.gf_w0 = ngs.GridFunction(self.irspace)
        self.gf_w0.vec.FV().NumPy()[:] = self.det_gradX

    # ------------------------------------------------------------------ forms
    def _weights_ip(self):
        """Integration weights times |parameter Jacobian| at the integration points."""
        if not hasattr(self, "_w_ip"):
            ngs = self.ngs
            g = ngs.GridFunction(self.irspace)
            g.vec[:] = 1.0
            # integrate each basis function: the IR space dofs are point values, so the
            # weights follow from the linear form of the constant 1
            v = self.irspace.TestFunction()
            f = ngs.LinearForm(self.irspace)
            f += v * ngs.dx(intrules=self.intrules)
            f.Assemble()
            self._w_ip = f.vec.FV().NumPy().copy()
        return self._w_ip

    def _matrix(self, gf):
        return self.ngs.CoefficientFunction(tuple(gf[i] for i in range(9)), dims=(3, 3))

    def _build_forms(self, compile_mode: str):
        ngs = self.ngs
        dx = ngs.dx(intrules=self.intrules)
        gradX = self._matrix(self.gf_gradX)
        Minv = self._matrix(self.gf_Minv)
        detM = self.gf_detM
        if self.Q is None:
            u = self.fes.TrialFunction()
            A = (gradX + ngs.grad(u)) * Minv
            dens = detM * compressible_density(A, self.p_mu, self.p_lam)
            mass = self.gf_w0 * ngs.InnerProduct(u, u)
        else:
            u, p = self.fes.TrialFunction()
            A = (gradX + ngs.grad(u)) * Minv
            dens = detM * mixed_density(A, p, self.p_mu, self.p_invlam, self.gf_pk, self.p_invrho)
            mass = self.gf_w0 * ngs.InnerProduct(u, u)
        if self.loads is not None and any(self.loads.body_force):
            from growshell.fem.model.boundary import gravity_potential

            dens = dens + gravity_potential(self, u)

        self.compile_time = 0.0

        def compiled(cf):
            t0 = time.perf_counter()
            if compile_mode == "real":
                cf = real_compile(cf)
            elif compile_mode == "plain":
                cf = cf.Compile()
            self.compile_time += time.perf_counter() - t0
            return cf

        dens_c = compiled(dens)
        self.a = ngs.BilinearForm(self.fes, symmetric=True, condense=True)
        self.a += ngs.Variation(dens_c * dx)
        if self.loads is not None and self.loads.pressure:
            surface, ds = self._pressure_potential(u)
            self.a += ngs.Variation(compiled(surface) * ds)
        # (the pressure term only makes the local blocks invertible: it has no coupling to u,
        # so the condensed shift matrix on the coupling dofs is the displacement mass alone)
        self._condensed_mass = 0.5 * (mass + (self.gf_w0 * p * p if self.Q is not None else 0)) * dx
        # the displacement mass as an energy, never assembled: d^T M d = 2 Energy(d) (mass_energy)
        self.mass_full = ngs.BilinearForm(self.fes, symmetric=True)
        self.mass_full += ngs.Variation(0.5 * mass * dx)
        if self.Q is not None:
            p_t = self.Q.TrialFunction()
            q_t = self.Q.TestFunction()
            self.mass_p = ngs.BilinearForm(self.Q, symmetric=True)
            self.mass_p += detM * p_t * q_t * dx

    def condensed_mass_form(self):
        """A new condensed form of the mass ``1/2 w0 |u|^2`` (the trust-region shift's D on the
        coupling dofs), assembled: the direct solver takes its values and drops it."""
        ngs = self.ngs
        form = ngs.BilinearForm(self.fes, symmetric=True, condense=True)
        form += ngs.Variation(self._condensed_mass)
        zero = self.gfu.vec.CreateVector()
        zero[:] = 0.0
        form.AssembleLinearization(zero)
        return form

    # ------------------------------------------------------------------ memory
    #: The forms :meth:`release` drops and their first use rebuilds.
    _FORMS = ("a", "_condensed_mass", "mass_full", "mass_p")

    def release(self) -> None:
        """Free what the model holds beyond its state and its fields: the assembled Hessian,
        its factor (direct) or preconditioner and shifted form (iterative), the mass matrices,
        the pressure mass and its inverse.

        The state ``gfu`` (a transfer's source) and the solver's record stay; a later use of an
        energy form rebuilds the forms (compiling the energy again, the same numbers)."""
        self.linear_solver.release()
        for name in self._FORMS:
            self.__dict__.pop(name, None)
        self._mass_p_inv = None
        self._released = True

    def rescale_state(self, c_new: float) -> None:
        """:meth:`ThickenedShellMixin.rescale_state` without holding two factors at once: the
        linear solver's factor (direct) or preconditioner (iterative) of the old thickness is
        dropped before the L2 projection is factorised (the next solve builds it afresh, the same
        numbers; the projection is freed after its call)."""
        self.linear_solver.release_factor()
        super().rescale_state(c_new)

    @property
    def released(self) -> bool:
        """True between :meth:`release` and the next use of the forms."""
        return bool(self.__dict__.get("_released"))

    def __getattr__(self, name):
        # only after release(): the first use of a dropped form rebuilds the forms
        if name in ShellModel._FORMS and self.__dict__.get("_released"):
            self._released = False
            self._build_forms(self._compile_mode)
            return getattr(self, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # ------------------------------------------------------------------ supports
    def _constrain(self, supports):
        ngs = self.ngs
        if self.held_part and not self.mount_later:
            return {**self._hold_held_part(),
                    "held_at": "the target shell x + Z n_t, moved there from the reference with the growth s"}
        if supports is None:
            raise ValueError("supports are required")
        nodes = self.region.support_nodes(supports)
        a, b, c = (p for _, p in nodes)
        t = b - a
        kb = int(np.argmax(np.abs(t)))  # B slides along this axis
        nrm = np.cross(b - a, c - a)
        kc = int(np.argmax(np.abs(nrm)))  # C is held in this component
        fixed = []
        for (v, _), comps in zip(nodes, ([0, 1, 2], [k for k in range(3) if k != kb], [kc])):
            if v is None:   # distributed: the vertex lies in another rank's part
                continue
            dofs = self.fes.GetDofNrs(ngs.NodeId(ngs.VERTEX, v))
            dofs = [d for d in dofs if d >= 0]
            if len(dofs) < 3:
                raise GrowshellError(f"support vertex {v} has no displacement dofs")
            for k in comps:
                self.freedofs.Clear(dofs[k])
                fixed.append(dofs[k])
        return {**self.region.support_info(supports),
                "components": [[0, 1, 2], [k for k in range(3) if k != kb], [kc]],
                "dofs": fixed}

    # ------------------------------------------------------------------ loading / material
    def path_growth(self, G):
        """The tensor ramped by the load: ``G`` itself, or its right stretch ``U``."""
        return right_stretch(G) if self.load == "stretch" else G

    #: A designed growth history: ``G(s)`` at the integration points (a
    #: :class:`growshell.growth.history.StepGrowth`), or None for the ramp.
    history = None

    def set_history(self, step_growth) -> None:
        """Grow along a designed history: ``G_s = step_growth(s)`` for 0 < s < 1 (the design at s = 1)."""
        if self.thickness_factor != 1.0:
            raise ValueError("a designed growth history runs at the real thickness")
        self.history = step_growth
        self.s = None

    def path_tensor(self, s: float):
        """``M_s = G_s gradX`` at the integration points: the history's ``G_s`` where one is
        set (0 < s < 1), else the ramp ``I + s (G - I)`` (``U_s`` for the stretch load)."""
        if self.history is not None and 0.0 < s < 1.0:
            G = self.history(s)
            if not np.all(np.isfinite(G)):
                raise GrowshellError(f"the growth of the history is not finite at s = {s:.6g}")
            return self.path_growth(G) @ self.gradX_ip
        return self.gradX_ip + s * (self.MG_ip - self.gradX_ip)

    def set_growth_tensor(self, G: np.ndarray) -> None:
        """Replace the growth at the integration points (the real thickness; e.g. a corrected
        design, :mod:`growshell.fem.compensation.fit`) and re-apply the current s."""
        if self.thickness_factor != 1.0:
            raise ValueError("the growth tensor is replaced at the real thickness")
        G = np.asarray(G, float)
        MG = self.path_growth(G) @ self.gradX_ip
        lowest = min(np.min(np.linalg.det(G), initial=np.inf), np.min(np.linalg.det(MG), initial=np.inf))
        if not np.all(np.isfinite(G)) or lowest <= 0:
            raise GrowshellError("the growth tensor has det G <= 0 at some integration points")
        self.G_ip, self.MG_ip = G, MG
        s, self.s = self.s, None
        if s is not None:
            self.set_growth(s)

    def set_growth(self, s: float) -> None:
        """Apply the growth of load step ``s`` (:meth:`path_tensor`; updates ``M_s^-1``, ``det M_s``)."""
        s = float(s)
        if self.s == s:
            return
        Ms = self.path_tensor(s)
        det = np.linalg.det(Ms)
        if not np.all(det > 0):
            raise GrowshellError(f"det(G_s gradX) <= 0 at s = {s:.4g}: the growth path is singular")
        Minv = np.linalg.inv(Ms)
        n = Ms.shape[0]
        self.gf_Minv.vec.FV().NumPy()[:] = Minv.transpose(1, 2, 0).reshape(9 * n)
        self.gf_detM.vec.FV().NumPy()[:] = det
        self.s = s
        if self.loads_follow_growth:
            self.set_load_factor(s)
        self._mass_p_inv = None   # the pressure mass of det M_s: assembled where needed (pressure_mass)

    def set_load_factor(self, f: float) -> None:
        """Scale the loads by ``f`` (0: unloaded, 1: the case's loads)."""
        self.load_factor = float(f)
        self.p_load.Set(self.load_factor)

    def where(self) -> str:
        """``"s = 0.5"`` (the growth) and, for a loaded model, its load factor: where a path failed."""
        text = f"s = {0.0 if self.s is None else self.s:.4g}"
        return text + (f", load factor {self.load_factor:.4g}" if self.loads is not None else "")

    def set_material(self, lam: float | None, rho: float | None = None) -> None:
        """``lam`` = Lame's first parameter, None for incompressible (mixed only);
        ``rho`` = augmented-Lagrangian penalty (mixed only, None: no proximal term)."""
        if self.Q is None:
            if lam is None:
                raise ValueError("the displacement formulation needs a finite lambda")
            self.p_lam.Set(float(lam))
        else:
            self.p_invlam.Set(0.0 if lam is None else 1.0 / float(lam))
            self.p_invrho.Set(0.0 if rho is None else 1.0 / float(rho))
        self.incompressible = lam is None
        self.lam_value = lam
        self.rho_value = rho

    def set_multiplier(self, vec) -> None:
        """The centre ``p_k`` of the proximal term (mixed only) from a full state vector."""
        if self.Q is not None:
            self.gf_pk.vec.data = vec[self.prange]

    # ------------------------------------------------------------------ evaluation
    def new_vector(self):
        v = self.gfu.vec.CreateVector()
        v[:] = 0.0
        return v

    _mass_p_inv = None

    def pressure_mass(self):
        """The mass matrix of the pressure weighted by ``det M_s`` (mixed only), and its inverse,
        assembled once per growth state."""
        if self._mass_p_inv is None:
            self.mass_p.Assemble()
            self._mass_p_inv = self.mass_p.mat.Inverse(inverse="sparsecholesky")
        return self.mass_p.mat, self._mass_p_inv

    def _pressure_update(self, x) -> None:
        """Replace the pressure part of ``x`` by its maximiser p*(u) (mixed only)."""
        r = self.new_vector()
        self.a.Apply(x, r)
        c = 1.0 / (self.p_invlam.Get() + self.p_invrho.Get())
        xp = x[self.prange]
        xp.data += c * (self.pressure_mass()[1] * r[self.prange])

    def energy(self, x) -> float:
        """Energy at ``x`` (for the mixed formulation after maximising over p, in place)."""
        self.counters["energy"] += 1
        if self.Q is not None:
            if self.p_invlam.Get() + self.p_invrho.Get() <= 0:
                raise ValueError("the mixed formulation needs a finite lambda or a proximal term")
            self._pressure_update(x)
            if not np.all(np.isfinite(x.FV().NumPy())):
                return math.nan
        e = parallel.total(float(self.a.Energy(x)))   # (each rank's part: summed where distributed)
        return float(e) if math.isfinite(e) else math.nan

    def gradient(self, x):
        self.counters["gradient"] += 1
        g = self.new_vector()
        self.a.Apply(x, g)
        return g

    @property
    def _factor(self):
        """The factorised tangent of the direct solver (None: none yet); set to None to make the
        next solve start afresh (other free dofs, :meth:`mount`)."""
        return getattr(self.linear_solver, "factor", None)

    @_factor.setter
    def _factor(self, value) -> None:
        if value is not None:
            raise ValueError("only None may be set: the solver makes its own factor")
        self.linear_solver.reset()

    def assemble_hessian(self, x) -> None:
        """Assemble (and condense) the Hessian of the energy at ``x`` (the iterative solver
        assembles it with the shift of the next :meth:`solve`)."""
        self.linear_solver.assemble(x)
        self.counters["hessian"] += 1

    @property
    def holds_tangent(self) -> bool:
        """Whether the linear solver holds the unshifted tangent of the last assembly, ready
        for another right-hand side (the next :meth:`solve` with shift 0 neither assembles
        nor factorises: a chord step)."""
        return self.linear_solver.tangent_shift == 0.0

    def solve(self, g, shift: float, rtol: float | None = None):
        """Newton step ``d`` solving ``(H + shift D) d = -g`` with the last assembled Hessian.

        D is the mass matrix (condensed on the coupling dofs for the direct solver).  ``rtol``:
        the relative residual of an iterative solve (the forcing term; unused by the direct
        solver).  Returns ``(d, dDd)``, or ``(None, nan)`` when the factorisation fails (the
        iterative solver: when the Krylov method does not converge).
        """
        shift = float(shift)
        solver = self.linear_solver
        self.counters["factor"] += 1
        if not solver.prepare(shift):
            return None, math.nan
        d = self._apply_inverse(g, rtol)
        if d is None:
            return None, math.nan
        dc = self.new_vector()
        dc.data = d
        dc.FV().NumPy()[~self.free_mask] = 0.0
        dDd = solver.shift_energy(dc, d)  # Hessian of 0.5 * mass: the mass matrix
        return d, dDd

    def back_substitute(self, g, rtol: float | None = None):
        """``d = -K^-1 g`` with the tangent of the last :meth:`solve` (no new factorisation)."""
        d = self._apply_inverse(g, rtol)
        if d is None:
            raise GrowshellError("the iterative solver did not converge on a back substitution")
        return d

    def _apply_inverse(self, g, rtol=None):
        """``d = -K^-1 g``: condense, solve on the coupling dofs, extend (None: no convergence)."""
        form = self.linear_solver.form
        rhs = self.new_vector()
        rhs.data = -1.0 * g
        rhs.data += form.harmonic_extension_trans * rhs
        d = self.new_vector()
        its0 = sum(self.linear_solver.stats.per_newton)
        ok = self.linear_solver.apply(rhs, d, rtol)
        self.counters["krylov"] += sum(self.linear_solver.stats.per_newton) - its0
        if not ok:
            return None
        d.data += form.harmonic_extension * d
        d.data += form.inner_solve * rhs
        return d

    @property
    def free_mask(self) -> np.ndarray:
        if getattr(self, "_free_mask", None) is None:
            self._free_mask = np.array(list(self.freedofs), dtype=bool)
        return self._free_mask

    def mass_energy(self, d) -> float:
        """``d^T M d`` of the displacement mass ``M`` (weights ``w0``) of the whole ``d``, by
        integration (twice the energy of ``1/2 w0 |u|^2``): no mass matrix is held."""
        if parallel.active():
            d.Cumulate()               # (the same vector: its values made consistent on every rank)
        return 2.0 * float(parallel.total(float(self.mass_full.Energy(d))))

    def mass_norm(self, d) -> float:
        """RMS of the displacement part of ``d`` over the reference shell."""
        return math.sqrt(max(0.0, self.mass_energy(d)) / self.volume)

    def energy_noise(self) -> float:
        """Rounding level of energy differences: ``1e-19 mu V sqrt(#integration points)``."""
        return 1e-19 * self.mu_value * self.volume * math.sqrt(parallel.total(self.ip.shape[0]))

    def free_coupling_dofs(self) -> int:
        """The number of free coupling dofs (distributed: a dof shared by ranks counted once)."""
        if not parallel.active():
            return int(self.freedofs.NumSet())
        ones = self.new_vector()
        ones.FV().NumPy()[:] = self.free_mask
        ones.SetParallelStatus(self.ngs.la.PARALLEL_STATUS.CUMULATED)
        return int(round(self.ngs.InnerProduct(ones, ones)))

    def free_norm(self, g) -> float:
        """Euclidean norm of ``g`` on the free coupling dofs (distributed: every dof once, its
        value summed over the ranks that share it)."""
        if not parallel.active():
            return float(np.linalg.norm(g.FV().NumPy()[self.free_mask]))
        free = g.CreateVector()
        free.data = g
        free.Cumulate()
        free.FV().NumPy()[~self.free_mask] = 0.0
        return float(free.Norm())

    # ------------------------------------------------------------------ post-processing
    def elastic_energy(self, x) -> float:
        """The energy at ``x`` (the mixed formulation at converged multipliers, p = p*(u))."""
        return float(parallel.total(float(self.a.Energy(x))))
