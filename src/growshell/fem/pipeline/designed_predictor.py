"""The designed shell of each step of a growth history and the Newton predictor built on it (NGSolve).

:class:`DesignedPredictor` moves the state of step s to step s' by the change of the designed
shell ``x_s + Z n_s``, turned with the state (the supports only remove rigid motions, so the
grown shell sits turned against the design), plus the small rigid motion that keeps the support
components where they were: Newton starts next to the solution and needs few iterations.  The
designed shells are the kind's (the shell's ``predictor``, :mod:`growshell.fem.discretisations.shells`):
:class:`DesignedShapes` (the formula ``x_s + Z n_s`` interpolated in the box's space) or
:class:`MeshDesignedShapes` (the prisms ``x_s,v + Z n_s,v`` at the vertices, the P1 part).
The phase that uses them is :func:`growshell.fem.pipeline.designed_path.grow_along_history`.
"""

from __future__ import annotations

import math

import numpy as np

from growshell.geometry.rigid_motion import kabsch

__all__ = ["DesignedShapes", "MeshDesignedShapes", "DesignedPredictor", "END_OFFSET"]

#: The designed shell at s = 1 where the target's own normal is undefined (a pole): x_s at 1 - 1e-9.
END_OFFSET = 1e-9


class DesignedShapes:
    """``x~_s + Z n~_s - X`` (the designed shell of step s, moved so that ``x~_0 = s(theta)``)
    as displacements of ``model.V``; s is an NGSolve Parameter, the formula compiled once.

    What :class:`DesignedPredictor` asks of the designed shells of a kind: :meth:`displacement`,
    :meth:`base_points` (the base surface of a displacement at ``samples`` x ``samples``
    parameter points), :meth:`support_points` (the three support vertices) and
    :meth:`reference_cf` (the reference position ``X``)."""

    def __init__(self, model, history, samples: int = 13):
        import ngsolve as ngs

        from growshell.fem.model.coefficients import coordinate_cfs, matrix_to_cf
        from growshell.growth.history import shell_map

        self.model = model
        self.param = ngs.Parameter(0.5)
        shell = shell_map(history.aligned_position)
        cf = matrix_to_cf(shell - model.region.refmap.X, {**coordinate_cfs(), "s": self.param})
        self.cf = ngs.CoefficientFunction(tuple(cf[i, 0] for i in range(3)))
        self.gf = ngs.GridFunction(model.V)
        box = model.region.box
        T1, T2 = np.meshgrid(np.linspace(box.t1[0], box.t1[-1], samples),
                             np.linspace(box.t2[0], box.t2[-1], samples), indexing="ij")
        self.points = (T1.ravel(), T2.ravel(), np.zeros(T1.size))
        X = model.region.refmap.numeric_position()
        self.X_points = X(*self.points)
        self.support_theta = np.array(model.support_info["theta"], float)
        self.support_Z = np.full(len(self.support_theta), box.z[0])     # the support vertices: on the bottom face
        self.support_X = X(self.support_theta[:, 0], self.support_theta[:, 1], self.support_Z)
        self.work = ngs.GridFunction(model.V)

    def displacement(self, s: float):
        """A new vector of ``model.V`` (None where the shell cannot be evaluated).

        Where the target has a pole (the apple's, closing at s = 1) its normal is undefined
        there; the shell of s = 1 is then taken as the limit, at ``1 - END_OFFSET``.
        """
        for value in ((s, 1.0 - END_OFFSET) if s == 1.0 else (s,)):
            if value == 0.0:
                self.gf.vec[:] = 0.0
            else:
                self.param.Set(float(value))
                self.gf.Set(self.cf)
            if np.all(np.isfinite(self.gf.vec.FV().NumPy())):
                return self.gf.vec.CreateVector(copy=True)
        return None

    def _evaluate(self, vec, t1, t2, z) -> np.ndarray:
        from growshell.fem.measurement.sampling import evaluate

        self.work.vec.data = vec
        return evaluate(self.model, self.work, t1, t2, z)

    def base_points(self, vec) -> np.ndarray:
        """``X + u`` on the base at the sample points, ``(samples**2, 3)``; ``vec`` of ``model.V``."""
        return self.X_points + self._evaluate(vec, *self.points)

    def support_points(self, vec) -> np.ndarray:
        """``X + u`` at the three support vertices, ``(3, 3)``."""
        theta = self.support_theta
        return self.support_X + self._evaluate(vec, theta[:, 0], theta[:, 1], self.support_Z)

    def reference_cf(self):
        """The reference position ``X`` as a vector CoefficientFunction of the box coordinates."""
        import ngsolve as ngs

        from growshell.fem.model.coefficients import matrix_to_cf

        cf = matrix_to_cf(self.model.region.refmap.X)
        return ngs.CoefficientFunction(tuple(cf[i, 0] for i in range(3)))


class MeshDesignedShapes:
    """The designed prisms ``x_s,v + Z_k n_s,v - X`` of a mesh history at the prism vertices (the
    P1 part of a displacement of ``model.V``, the higher-order dofs zero, as
    :meth:`growshell.fem.discretisations.regions.PrismRegion.target_displacement`); the same questions as
    :class:`DesignedShapes`, answered at the reference mesh's vertices."""

    def __init__(self, model, history):
        self.model, self.history = model, history
        region = model.region
        self.prisms = prisms = region.prisms
        self.dofs = region.vertex_dofs(model)            # (mesh.nv, 3) of model.V
        self.base_dofs = self.dofs[:prisms.n_vertices]
        self.support_vertices = np.array(model.support_info["vertices"], int)
        self.gf = model.ngs.GridFunction(model.V)

    def displacement(self, s: float):
        """A new vector of ``model.V`` (None where the designed shell is not finite)."""
        from growshell.geometry.prisms import prism_points

        prisms, h = self.prisms, self.history
        x = h.positions(s)
        shell = prism_points(x, h.normals(s, x), prisms.thickness, prisms.layers, prisms.bottom)
        if not np.all(np.isfinite(shell)):
            return None
        self.gf.vec[:] = 0.0
        self.gf.vec.FV().NumPy()[self.dofs] = shell - prisms.points
        return self.gf.vec.CreateVector(copy=True)

    def base_points(self, vec) -> np.ndarray:
        """The bottom layer's vertices ``X + u``, ``(nv, 3)``; ``vec`` of ``model.V``."""
        return self.prisms.points[:self.prisms.n_vertices] + vec.FV().NumPy()[self.base_dofs]

    def support_points(self, vec) -> np.ndarray:
        """``X + u`` at the three support vertices, ``(3, 3)``."""
        v = self.support_vertices
        return self.prisms.points[v] + vec.FV().NumPy()[self.base_dofs[v]]

    def reference_cf(self):
        """The reference position: the prism mesh's own coordinates (``gradX = I``)."""
        import ngsolve as ngs

        return ngs.CoefficientFunction((ngs.x, ngs.y, ngs.z))


class DesignedPredictor:
    """``predictor(x, s, s_new)`` of :func:`growshell.fem.solver.grow` for a designed history;
    ``shapes``: the kind's designed shells (:class:`DesignedShapes`, :class:`MeshDesignedShapes`)."""

    def __init__(self, model, shapes):
        import ngsolve as ngs

        self.ngs, self.model, self.shapes = ngs, model, shapes
        info = model.support_info
        self.support_rows = [(v, k) for v, comps in enumerate(info["components"]) for k in comps]
        self.support_dofs = np.array(info["dofs"], int)
        self.X_h = ngs.GridFunction(model.V)          # the reference position in the FE space
        self.X_h.Set(shapes.reference_cf())
        self.work = [ngs.GridFunction(model.V) for _ in range(3)]
        self.cache: tuple | None = None

    def _design(self, s: float):
        if self.cache is not None and self.cache[0] == s:
            return self.cache[1]
        vec = self.shapes.displacement(s)
        self.cache = (s, vec)
        return vec

    def _support_motion(self, u_old, u_new) -> tuple[np.ndarray, np.ndarray] | None:
        """The rigid motion ``(Q, c)`` that puts the held components of the support vertices
        of the state ``u_new`` back where ``u_old`` has them (Newton on the rotation vector and
        the translation; None when there is no such motion)."""
        p = self.shapes.support_points(u_new)
        goal = self.shapes.support_points(u_old)
        rows = self.support_rows

        def residual(v):
            moved = p @ _rotation_matrix(v[:3]).T + v[3:]
            return np.array([moved[i, k] - goal[i, k] for i, k in rows])

        v = np.zeros(6)
        scale = float(np.abs(p).max()) or 1.0
        for _ in range(30):
            r = residual(v)
            if np.abs(r).max() <= 1e-13 * scale:
                return _rotation_matrix(v[:3]), v[3:]
            J = np.empty((len(rows), 6))
            for j in range(6):
                dv = np.zeros(6)
                dv[j] = 1e-7
                J[:, j] = (residual(v + dv) - residual(v - dv)) / 2e-7
            v = v - np.linalg.lstsq(J, r, rcond=None)[0]
        return None

    def __call__(self, x, s: float, s_new: float) -> bool:
        ngs, model = self.ngs, self.model
        old, new = self._design(s), self.shapes.displacement(s_new)
        if old is None or new is None:
            return False
        model.gfu.vec.data = x
        u_old = model.u.vec.CreateVector(copy=True)
        phi = self.shapes.base_points(u_old)
        designed = self.shapes.base_points(old)
        R = kabsch(designed, phi)[0]               # the state turned against the design
        step, moved = self.work[0], self.work[2]
        step.vec.data = new - old
        moved.Set(_matrix_cf(ngs, R) * step)           # exact: an FE function times a constant matrix
        u_new = u_old.CreateVector(copy=True)
        u_new.data += moved.vec
        motion = self._support_motion(u_old, u_new)
        if motion is None:
            return False
        Q, c = motion
        moved.vec.data = u_new
        step.Set(_matrix_cf(ngs, Q) * (self.X_h + moved) + ngs.CoefficientFunction(tuple(c)))
        u_new.data = step.vec - self.X_h.vec
        u_new.FV().NumPy()[self.support_dofs] = u_old.FV().NumPy()[self.support_dofs]
        if not np.all(np.isfinite(u_new.FV().NumPy())):
            return False
        model.u.vec.data = u_new
        x.data = model.gfu.vec
        self.cache = (s_new, new)
        return True


def _matrix_cf(ngs, A: np.ndarray):
    return ngs.CoefficientFunction(tuple(float(v) for v in np.asarray(A).ravel()), dims=(3, 3))


def _rotation_matrix(w: np.ndarray) -> np.ndarray:
    """The rotation by the angle ``|w|`` about ``w`` (Rodrigues)."""
    angle = float(np.linalg.norm(w))
    if angle == 0.0:
        return np.eye(3)
    k = w / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)
