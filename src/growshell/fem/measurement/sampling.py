"""Sampling of a solved model: base surface, volume fields of growth stages, final measures."""

from __future__ import annotations

import math

import numpy as np

from growshell.fem import parallel
from growshell.fem.model.coefficients import lambdify_matrix

__all__ = ["base_sample", "sample_stage", "final_measures", "evaluate", "distortion", "target_distortion"]


def _inside(values, lo, hi):
    """Pull points on the box faces a hair inside (robust point location)."""
    eps = 1e-12 * max(1.0, abs(hi - lo))
    return np.clip(values, lo + eps, hi - eps)


def evaluate(model, cf, t1, t2, z):
    """Evaluate a CoefficientFunction at parameter points -> (N, dim) array."""
    box = model.region.box
    a = _inside(np.asarray(t1, float).ravel(), box.t1[0], box.t1[-1])
    b = _inside(np.asarray(t2, float).ravel(), box.t2[0], box.t2[-1])
    c = _inside(np.asarray(z, float).ravel(), box.z[0], box.z[-1])
    return parallel.evaluate_at(cf, model.mesh, a, b, c)


def base_grid(model) -> tuple[np.ndarray, np.ndarray]:
    """The theta grid ``(T1, T2)`` of the base samples: the elements' vertices refined ``order``
    times per element."""
    box = model.region.box
    p = model.order
    n1, n2, _ = box.elements
    t1 = np.linspace(box.t1[0], box.t1[-1], n1 * p + 1)
    t2 = np.linspace(box.t2[0], box.t2[-1], n2 * p + 1)
    return np.meshgrid(t1, t2, indexing="ij")


def base_sample(model, x, reference_fn, target_fn) -> dict:
    """The base surface Z = 0 on the grid of :func:`base_grid`."""
    p = model.order
    n1, n2, _ = model.region.box.elements
    T1, T2 = base_grid(model)
    model.gfu.vec.data = x
    u = evaluate(model, model.u, T1, T2, np.zeros_like(T1))
    X = reference_fn(T1, T2).reshape(-1, 3)
    I, J = np.meshgrid(np.arange(n1 * p + 1), np.arange(n2 * p + 1), indexing="ij")
    mask = ((I % p == 0) & (J % p == 0)).ravel()
    return {"theta1": T1.ravel(), "theta2": T2.ravel(), "simulated": X + u,
            "target": target_fn(T1, T2).reshape(-1, 3), "node_mask": mask, "shape": T1.shape}


def _stress(A, q, mu):
    J = np.linalg.det(A)
    B = A @ np.swapaxes(A, -1, -2)
    eye = np.eye(3)
    return (mu * (B - eye) + q[..., None, None] * eye) / J[..., None, None]


def _von_mises(S):
    dev = S - np.trace(S, axis1=-2, axis2=-1)[..., None, None] / 3 * np.eye(3)
    return np.sqrt(1.5 * np.sum(dev * dev, axis=(-2, -1)))


def sample_stage(model, vec, s: float, phase: str, reference_fn, subdivision: int = 2,
                 thickness_factor: float = 1.0, lam: float | None = None) -> dict:
    """Volume fields of a growth stage on a grid refined ``subdivision`` times per element.

    ``thickness_factor``: the stage was solved on a shell ``c`` times thicker (Z = c z)."""
    import ngsolve as ngs

    box = model.region.box
    n1, n2, n3 = box.elements
    m = int(subdivision)
    t1 = np.linspace(box.t1[0], box.t1[-1], n1 * m + 1)
    t2 = np.linspace(box.t2[0], box.t2[-1], n2 * m + 1)
    zz = np.linspace(box.z[0], box.z[-1], n3 * 2 + 1)
    T1, T2, ZZ = np.meshgrid(t1, t2, zz, indexing="ij")
    model.gfu.vec.data = vec
    u = evaluate(model, model.u, T1, T2, ZZ)
    gu = evaluate(model, ngs.grad(model.u), T1, T2, ZZ).reshape(-1, 3, 3)
    c = float(thickness_factor)
    Zc = c * ZZ.ravel()
    gX = lambdify_matrix(model.region.refmap.gradX)(T1.ravel(), T2.ravel(), Zc)
    gX[:, :, 2] *= c
    X = model.region.position()(T1.ravel(), T2.ravel(), Zc)
    with np.errstate(invalid="ignore", divide="ignore"):
        G = model.region.growth(T1.ravel(), T2.ravel(), Zc)
    # where the growth degenerates (a pole of the target: lambda = 0, or 0/0 in its formula)
    # the stage's growth and stress are undefined: NaN there (blank in ParaView)
    undefined = ~np.all(np.isfinite(G), axis=(1, 2))
    G[undefined] = np.eye(3)
    history = getattr(model, "history", None)
    if history is not None and 0.0 < s < 1.0:  # a designed history: the design of x_s
        with np.errstate(invalid="ignore", divide="ignore"):
            Gs = model.path_growth(np.nan_to_num(history.at_points(T1, T2, Zc)(s), nan=0.0))
        Gs[undefined] = np.eye(3)
    else:
        Gs = np.eye(3) + s * (model.path_growth(G) - np.eye(3))
    Ms = Gs @ gX
    det_m = np.linalg.det(Ms)
    undefined |= ~(det_m > 1e-12 * np.median(np.abs(det_m)))
    Ms[undefined] = np.eye(3)
    A = (gX + gu) @ np.linalg.inv(Ms)
    A[undefined] = np.nan
    Gs[undefined] = np.nan
    mu = model.p_mu.Get()
    with np.errstate(invalid="ignore"):  # NaN where undefined
        if model.Q is not None:
            q = evaluate(model, model.gfu.components[1], T1, T2, ZZ).ravel()
        else:
            q = (model.p_lam.Get() if lam is None else lam) * np.log(np.linalg.det(A))
        S = _stress(A, q, mu)
        vm, det_a = _von_mises(S), np.linalg.det(A)
    return {"s": float(s), "phase": phase, "shape": T1.shape, "theta1": T1.ravel(), "theta2": T2.ravel(),
            "Z": Zc, "thickness_factor": c, "reference": X, "displacement": u, "position": X + u, "growth": Gs,
            "stress": S, "von_mises": vm, "elastic_stretch_det": det_a}


def final_measures(model, x) -> dict:
    """Elastic energy and strain / stress measures of the solved state at the integration points."""
    import ngsolve as ngs

    model.gfu.vec.data = x
    energy = model.elastic_energy(x)
    dx = ngs.dx(intrules=model.intrules)
    gradX = model._matrix(model.gf_gradX)
    Minv = model._matrix(model.gf_Minv)
    A = (gradX + ngs.grad(model.u)) * Minv
    C = A.trans * A
    E = C - ngs.Id(3)
    J = ngs.Det(A)
    mu = model.p_mu.Get()
    q = model.gfu.components[1] if model.Q is not None else model.p_lam * ngs.log(J)
    S = (mu * (A * A.trans - ngs.Id(3)) + q * ngs.Id(3)) / J
    dev = S - ngs.Trace(S) / 3 * ngs.Id(3)
    vm = ngs.sqrt(1.5 * ngs.InnerProduct(dev, dev))
    strain = ngs.sqrt(ngs.InnerProduct(E, E))
    vol = parallel.integrate(model.gf_detM * dx, model.mesh)
    out = {"elastic_energy": energy, "grown_volume": vol,
           "elastic_energy_per_mu_volume": energy / (mu * vol)}
    for name, cf in (("strain", strain), ("von_mises_over_mu", vm / mu), ("volume_change", ngs.log(J))):
        g = ngs.GridFunction(model.irspace)
        g.Interpolate(cf)
        vals = g.vec.FV().NumPy()
        rms = math.sqrt(max(0.0, parallel.integrate(cf * cf * model.gf_detM * dx, model.mesh)) / vol)
        out[f"{name}_rms"] = rms
        out[f"{name}_max"] = parallel.maximum(np.max(np.abs(vals), initial=-np.inf))
    return out


def distortion(model, u=None) -> float:
    """Mean distortion of the elastic deformation ``A = grad(phi) (G gradX)^-1`` of a state:
    ``(1/V) int (I1(A) - 3 - 2 ln J(A)) / 2 dV`` over the grown volume.

    Non-negative, zero exactly where every ``A`` is a rotation (the stress-free state of
    ``Eq:Sufficient``), and independent of the bulk modulus, so final states of different
    laws and the designed target can be compared.  ``u``: a displacement GridFunction of
    ``model.V`` (default: the model's current displacement).
    """
    import ngsolve as ngs

    u = model.u if u is None else u
    dx = ngs.dx(intrules=model.intrules)
    A = (model._matrix(model.gf_gradX) + ngs.grad(u)) * model._matrix(model.gf_Minv)
    J = ngs.Det(A)
    w = 0.5 * (ngs.InnerProduct(A, A) - 3 - 2 * ngs.log(J))
    vol = parallel.integrate(model.gf_detM * dx, model.mesh)
    value = float(parallel.integrate(w * model.gf_detM * dx, model.mesh)) / vol
    return value if math.isfinite(value) else math.nan


def target_displacement(model, target):
    """The designed target shell ``x(theta) + Z n_t(theta)`` (``Eq:posiV`` with the target's
    base surface) as a displacement ``GridFunction`` of the model's space, or ``None`` where
    it cannot be evaluated (e.g. at a pole of the target, where n_t is undefined)."""
    import ngsolve as ngs

    from growshell.errors import GrowshellError
    from growshell.fem.model.coefficients import matrix_to_cf
    from growshell.fem.model.reference_map import reference_map
    from growshell.fem.model.symbols import Z

    c = model.thickness_factor
    try:  # the target shell x + Z n_t is the shell map of the target base surface
        cf = matrix_to_cf((reference_map(target).X - model.region.refmap.X).subs(Z, c * Z))
    except GrowshellError:
        return None
    gf = ngs.GridFunction(model.V)
    gf.Set(ngs.CoefficientFunction(tuple(cf[i, 0] for i in range(3))))
    if not parallel.all_true(np.all(np.isfinite(gf.vec.FV().NumPy()))):
        return None
    return gf


def target_distortion(model, target) -> float:
    """:func:`distortion` of the designed target shell ``x(theta) + Z n_t(theta)``
    interpolated into the model's displacement space (NaN where it cannot be evaluated,
    e.g. at a pole of the target); the yardstick for the final state's distortion."""
    gf = target_displacement(model, target)
    return math.nan if gf is None else distortion(model, gf)

