"""The shell grown ``c`` times thicker on its growth path (``path_thickness_factor``): the
physical thickness coordinate ``Z = c z`` of the mesh coordinate z, the geometry and the growth
re-evaluated at the integration points, and the state carried between thicknesses."""

from __future__ import annotations

import numpy as np

from growshell.errors import GrowshellError
from growshell.fem import parallel

__all__ = ["ThickenedShellMixin"]


class ThickenedShellMixin:
    """The thickness factor of a :class:`growshell.fem.model.shell_model.ShellModel` (1: the real shell)."""

    thickness_factor = 1.0

    def set_thickness_factor(self, c: float) -> None:
        """Scale the shell thickness: the physical ``Z = c z`` for the mesh coordinate z.

        ``gradX`` and ``G`` are re-evaluated at the integration points (numpy, exact); used
        to follow the growth path on a thicker, stiffer-in-bending shell first.
        """
        c = float(c)
        if c == self.thickness_factor:
            return
        gX, G = self.region.thick_fields(self, c)
        det_x = np.linalg.det(gX)
        MG = self.path_growth(G) @ gX
        lowest = min(np.min(det_x, initial=np.inf), np.min(np.linalg.det(G), initial=np.inf),
                     np.min(np.linalg.det(MG), initial=np.inf))   # (a rank without elements: inf)
        if lowest <= 0 or not np.all(np.isfinite(G)):
            raise GrowshellError(f"thickness factor {c:g}: singular reference map or growth")
        n = gX.shape[0]
        self.gradX_ip, self.G_ip, self.MG_ip, self.det_gradX = gX, G, MG, det_x
        self.gf_gradX.vec.FV().NumPy()[:] = gX.transpose(1, 2, 0).reshape(9 * n)
        self.volume = float(parallel.total(np.sum(self._weights_ip() * det_x)))
        self.thickness_factor = c
        self.p_thick.Set(c)
        s, self.s = self.s, None
        if s is not None:
            self.set_growth(s)

    def rescale_state(self, c_new: float) -> None:
        """Change the thickness factor and map the state so that the base surface stays and
        the thickness fibres stretch with it (the region's :meth:`rescale_state`); the
        displacement is L2-projected from the integration points."""
        u_new = self.region.rescale_state(self, c_new)
        self.set_thickness_factor(c_new)
        self._set_displacement_at_ips(u_new)

    def _set_displacement_at_ips(self, u_new: np.ndarray) -> None:
        """The displacement L2-projected from its values ``(N, 3)`` at the integration points.

        Component by component: the mass of ``(u, v)`` is three copies of the scalar mass of
        the same order (``VectorH1`` numbers its dofs one component after the other; checked),
        so one scalar mass matrix and its factor, a ninth of the vector one's entries, serve
        the three.  They are built for the call and freed after it: a rescale or a mount
        happens a few times a run, beside the Newton solver's Hessian."""
        import ngsolve as ngs

        V = self.V
        S = ngs.H1(self.mesh, order=self.order)
        S = ngs.Periodic(S) if self.region.periodic else S
        n = S.ndof
        free = np.array(list(V.FreeDofs()), dtype=bool)
        scalar_free = np.array(list(S.FreeDofs()), dtype=bool)
        if V.ndof != 3 * n or not np.array_equal(free, np.tile(scalar_free, 3)):
            raise RuntimeError("the displacement space is not three copies of the scalar space")
        p, q = S.TnT()
        dx = ngs.dx(intrules=self.intrules)
        m = ngs.BilinearForm(S, symmetric=True)
        m += p * q * dx
        m.Assemble()
        minv = m.mat.Inverse(S.FreeDofs(), inverse="sparsecholesky")
        gir = ngs.GridFunction(self.irspace)
        f = ngs.LinearForm(S)
        f += gir * q * dx
        component = ngs.GridFunction(S)
        gv = ngs.GridFunction(V)
        for c in range(3):
            gir.vec.FV().NumPy()[:] = u_new[:, c]
            f.Assemble()
            component.vec.data = minv * f.vec
            gv.vec.FV().NumPy()[c * n:(c + 1) * n] = component.vec.FV().NumPy()
        self.u.vec.data = gv.vec
