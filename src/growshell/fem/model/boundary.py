"""Supports and loads of a shell model (NGSolve): held dofs, gravity and follower pressure.

- **Held faces** (``[simulation.supports] clamped``): every displacement dof on the named box
  faces is removed from the unknowns and set to ``s`` times the displacement that puts the
  face on the target shell ``x + Z n_t`` (:class:`HeldDofs`); ``s`` is the growth parameter,
  so the support moves from the reference to the target with the growth and has the
  target's shape at s = 1.
- **Gravity**: the potential ``-f . u`` per reference volume, ``f = density * gravity``
  (:func:`gravity_potential`), times the load factor.
- **Pressure** ``p`` on the base (``Z = 0``) or top face: the potential ``-+ p V`` with the
  enclosed volume ``V = 1/3 int phi . (phi,1 x phi,2) dtheta1 dtheta2`` over the face
  (:func:`pressure_potential`); its first variation is ``p int n . dphi da`` (the follower
  pressure) wherever the face's boundary is held or closed, since the edge terms of the
  variation then vanish (:func:`growshell.loads.check_formula_supports` ensures it).

A model carries the load factor in the parameter ``p_load`` (0..1) and the thickness factor
of its continuation in ``p_thick``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Boundary", "HeldDofs", "held_face_dofs", "gravity_potential", "pressure_potential", "ramp_load_factor",
           "loads_record", "LOAD_INITIAL_STEP"]

#: First step of the load ramp (the grown shell's response to its loads is smooth); a given
#: ``initial_step`` applies instead.
LOAD_INITIAL_STEP = 0.1


@dataclass(frozen=True)
class Boundary:
    """What holds and loads a model.

    ``held``: what is clamped (box face names; prisms: reference vertex numbers), held at
    ``s`` times its displacement to the target shell; ``loads``: a
    :class:`growshell.loads.Loads`, times the load factor; ``loads_follow_growth``: the load
    factor is the growth parameter s, else it is set apart; ``mount_later``: the shell grows
    free (on three supports) and is put on its held supports by ``mount`` at s = 1.
    """

    held: tuple = ()
    loads: Any = None
    loads_follow_growth: bool = True
    mount_later: bool = False


class HeldDofs:
    """Dofs held at ``s`` times their target values.

    ``indices`` into the model's state vector; ``values_at(c)`` returns their displacement at
    the target for thickness factor ``c`` (recomputed when ``c`` changes).
    """

    def __init__(self, indices: np.ndarray, values_at, description: dict):
        self.indices = np.asarray(indices, dtype=np.int64)
        self._values_at = values_at
        self._cache: tuple[float, np.ndarray] | None = None
        self.description = description

    def values(self, c: float) -> np.ndarray:
        if self._cache is None or self._cache[0] != c:
            self._cache = (c, np.asarray(self._values_at(c), float))
        return self._cache[1]

    def apply(self, x, s: float, c: float) -> None:
        """Write ``s`` times the target displacement into the held entries of ``x``."""
        x.FV().NumPy()[self.indices] = s * self.values(c)


def held_face_dofs(model, faces) -> HeldDofs:
    """The displacement dofs on the box ``faces`` of a formula model, held at the target."""
    import ngsolve as ngs

    from growshell.errors import GrowshellError
    from growshell.fem.model.coefficients import matrix_to_cf
    from growshell.fem.model.reference_map import reference_map
    from growshell.fem.model.symbols import Z

    region = model.mesh.Boundaries("|".join(faces))
    indices = np.flatnonzero(np.array(list(model.V.GetDofs(region)), dtype=bool))
    if indices.size == 0:
        raise GrowshellError(f"simulation.supports.clamped: no displacement dofs on {', '.join(faces)}")
    target_map = reference_map(model.region.target)

    def values_at(c: float) -> np.ndarray:
        cf = matrix_to_cf((target_map.X - model.region.refmap.X).subs(Z, c * Z))
        gf = ngs.GridFunction(model.V)
        gf.Set(ngs.CoefficientFunction(tuple(cf[i, 0] for i in range(3))), definedon=region)
        vals = gf.vec.FV().NumPy()[indices].copy()
        if not np.all(np.isfinite(vals)):
            raise GrowshellError(f"simulation.supports.clamped: the target shell x + Z n_t is not finite on "
                                 f"{', '.join(faces)} (a pole of the target?)")
        return vals

    return HeldDofs(indices, values_at, {"clamped": list(faces), "dofs": int(indices.size)})


def gravity_potential(model, u):
    """``-load * f . u * det(gradX)``: the potential of the body force per parameter volume."""
    import ngsolve as ngs

    f = ngs.CoefficientFunction(tuple(float(c) for c in model.loads.body_force))
    return -model.p_load * ngs.InnerProduct(f, u) * model.gf_w0


def pressure_potential(model, u):
    """``(energy density, ds)`` of the pressure on the base or top face of a formula model:
    ``-load * p * sign * 1/3 phi . (phi,1 x phi,2)``, sign +1 on the base (the pressure pushes
    along +n), -1 on the top face."""
    import ngsolve as ngs

    from growshell.fem.model.coefficients import coordinate_cfs, matrix_to_cf

    face = model.loads.pressure_face
    variables = {**coordinate_cfs(), "Z": model.p_thick * ngs.z}
    X = matrix_to_cf(model.region.refmap.X, variables)
    gX = matrix_to_cf(model.region.refmap.gradX, variables)
    grad_u = ngs.grad(u).Trace()
    phi = ngs.CoefficientFunction(tuple(X[i, 0] for i in range(3))) + u.Trace()
    phi1 = ngs.CoefficientFunction(tuple(gX[i, 0] for i in range(3))) + grad_u[:, 0]
    phi2 = ngs.CoefficientFunction(tuple(gX[i, 1] for i in range(3))) + grad_u[:, 1]
    sign = 1.0 if face == "base" else -1.0
    density = -model.p_load * (sign * model.loads.pressure / 3.0) * ngs.InnerProduct(phi, ngs.Cross(phi1, phi2))
    return density, ngs.ds(definedon=model.mesh.Boundaries(face))


def ramp_load_factor(model, x, control, scales, settings, rho, glog, on_step=None) -> None:
    """The load factor from 0 to 1 on the grown shell (``x`` in place): every step to the step
    tolerance (the last one too; the caller's final solve tightens it), from
    :data:`LOAD_INITIAL_STEP` unless ``initial_step`` was given."""
    from dataclasses import replace

    from growshell.fem.solver import grow

    first = (settings.initial_step if "initial_step" in settings.given
             else max(settings.initial_step, LOAD_INITIAL_STEP))
    control = replace(control, final_tolerance=control.step_tolerance, initial_step=first)
    model.set_load_factor(0.0)
    grow(model, x, control, scales, rho=rho, glog=glog, phase="load", on_step=on_step,
         parameter=model.set_load_factor)


def loads_record(loads, after: bool, logs: dict, after_note: str = "") -> dict:
    """The ``loads`` entry of ``simulation.json``: the loads in SI units, how they were ramped
    (``after`` the growth or with it), the load steps and where a step snapped."""
    glog = logs["load"] if after else logs["growth"]
    return {**loads.as_dict(), "body_force": list(loads.body_force),
            "units": {"gravity": "m/s^2", "density": "kg/m^3", "pressure": "Pa", "body_force": "N/m^3",
                      "lengths": "m (the case's)", "youngs_modulus": "Pa"},
            "ramp": "after the growth, at s = 1" + after_note if after else "with the growth (load factor = s)",
            "load_steps": logs["load"].steps if after else None,
            "snaps": glog.snapped,
            "pressure_potential": "(p/3) int phi . cof(F) N dA over the loaded face (N its outward normal): the "
                                  "follower pressure, the face's edges being held or closed"}


class HeldShellMixin:
    """The clamps of a :class:`growshell.fem.model.shell_model.ShellModel`: its held dofs, held from the
    start (:meth:`hold` before each solve) or mounted after a free growth (:meth:`mount`), and
    its pressure potential (subclasses: other face geometries)."""

    def _pressure_potential(self, u):
        """``(density, ds)`` of the pressure potential (the region's face geometry)."""
        return self.region.pressure_potential(self, u)

    def _held_dofs(self):
        """The :class:`growshell.fem.model.boundary.HeldDofs` of the held part (the region's)."""
        return self.region.held_dofs(self)

    #: The held dofs (None: the three supports remove the rigid motions only).
    held = None

    def hold(self, x) -> None:
        """Put the held entries of ``x`` where the supports hold them at the current s."""
        if self.held is not None:
            self.held.apply(x, 0.0 if self.s is None else self.s, self.thickness_factor)

    def _hold_held_part(self) -> dict:
        """Remove the held dofs from the unknowns (:meth:`_held_dofs`)."""
        self.held = self._held_dofs()
        for d in self.held.indices:
            self.freedofs.Clear(int(d))
        self._free_mask = None
        return {**self.held.description, "held_at": "the target shell x + Z n_t"}

    def mount(self, rotation, translation) -> None:
        """Put the freely grown shell on its supports: move the state by the rigid motion
        ``R x + t`` (onto the target), then hold the held part there (at s = 1) instead of the
        three supports.  The next solve re-equilibrates the small mismatch."""
        X, u = self.region.state_at_ips(self)
        R, t = np.asarray(rotation, float), np.asarray(translation, float)
        self._set_displacement_at_ips((X + u) @ R.T + t - X)
        self.freedofs = self.ngs.BitArray(self.fes.FreeDofs(True))
        self.support_info = {**self._hold_held_part(),
                             "mounted": "grown free on three supports, then moved by the best rigid motion onto "
                                        "the target and held there at s = 1"}
        self._factor = None          # other free dofs: a new factorisation
        self.mount_later = False
