"""A layered program: per layer and point an in-plane growth within bounds, :class:`LayerProgram`.

The projection (:func:`project_design`) of a design's exact growth ``G(theta, Z)``
(``sqrt C(Z)``, the symmetric root of the target shell metric pulled back into the
reference frame, :mod:`growshell.growth.exact_thickness`): on each of ``L`` equal layers
``[Z_k, Z_k+1]`` of ``[z_bottom, z_bottom + 2h]``

1. ``G_k = (1 / (Z_k+1 - Z_k)) int G(Z) dZ`` by Gauss-Legendre points in Z; with
   ``projection = "moments"`` (the default) shifted by ``beta (z_k - zbar)`` so that the
   piecewise-constant growth has the exact first moment ``int G Z dZ`` too
   (:func:`moment_matched`): plain averages of a growth linear in Z give only
   ``1 - 1/L^2`` of its bending (3/4 for a bilayer);
2. its symmetric part in the reference tangent plane, ``P sym(G_k) P`` (``P = I - n n``),
   with principal stretches ``w1 >= w2`` and unit directions ``v1, v2``;
3. orthotropic: the layer's direction ``d`` is the principal direction, ``v1`` or ``v2``, whose
   assignment (``stretch_along`` = the stretch along ``d``) needs the smaller clipping (in
   log-stretch); isotropic: one stretch ``sqrt(w1 w2)`` (the area stretch kept), ``d = v1``
   (the paths follow the design's larger principal stretch); where ``w1 ~ w2`` (an umbilic
   point: relative difference below :data:`ISOTROPY_TOLERANCE`, or for an isotropic program
   :data:`ISOTROPIC_PATH_TOLERANCE`) ``d`` is the tangent projection of the points' first
   principal axis, and the stretches are the normal ones along ``d`` and ``d_perp``;
4. each stretch clipped to its bounds; ``binding`` records the fraction of points per layer
   and bound where a bound binds.

The program's growth in a layer is ``G = a d (x) d + c d_perp (x) d_perp + n (x) n``
(:meth:`LayerProgram.tensors`): the normal stretch 1, the material's thickness growth left out
(a layer grows in its plane; :mod:`growshell.fabrication.verify`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from growshell.errors import GrowshellError
from growshell.fabrication.settings import FabricationSettings
from growshell.growth.exact_thickness import shell_metric, symmetric_root

__all__ = ["LayerProgram", "project_design", "project_growth", "layer_bounds", "layer_average", "design_points",
           "tangent_basis", "fallback_direction", "clip_to_bounds", "binding_records", "GAUSS_POINTS"]

#: Gauss-Legendre points per layer of the average in Z.
GAUSS_POINTS = 4
#: Where the principal stretches differ by less than this (relative) the direction is the
#: tangent projection of the points' first principal axis (an umbilic point has no principal
#: direction of its own; the paths stay smooth).
ISOTROPY_TOLERANCE = 1e-6
#: The same for an isotropic program, whose direction only guides the print paths: below this
#: anisotropy (a discretised sphere's 1%) the paths run parallel to the principal axis.
ISOTROPIC_PATH_TOLERANCE = 0.05
#: A stretch counts as clipped when it lies outside its bounds by more than this (relative).
BINDING_TOLERANCE = 1e-9


@dataclass(frozen=True)
class LayerProgram:
    """What each layer of a fabricated shell is programmed to grow.

    Attributes
    ----------
    kind : str
        ``"mesh"`` (per reference face) or ``"formula"`` (per grid point).
    growth : str
        ``"orthotropic"`` or ``"isotropic"``.
    z_bottom, z_top : (L,)
        The layers' bounds in Z.
    stretch_along, stretch_across : (L, P)
        The stretches along and across ``direction`` (equal for an isotropic program).
    direction : (L, P, 3)
        The unit direction ``d`` in the reference tangent plane.
    normal : (P, 3)
        The reference unit normal ``n``.
    points : (P, 3)
        Where the values hold: face centroids (mesh) or grid points (formula, C order).
    where : dict
        ``{"face": (P,)}`` or ``{"theta1": (P,), "theta2": (P,), "shape": (n1, n2)}``.
    binding : list of dict
        Per layer the fraction of points at each bound: ``along_lo``, ``along_hi``,
        ``across_lo``, ``across_hi``, and ``any``.
    unclipped : dict
        ``stretch_along``, ``stretch_across`` (L, P) before the clipping.
    """

    kind: str
    growth: str
    z_bottom: np.ndarray
    z_top: np.ndarray
    stretch_along: np.ndarray
    stretch_across: np.ndarray
    direction: np.ndarray
    normal: np.ndarray
    points: np.ndarray
    where: dict
    binding: list = field(default_factory=list)
    unclipped: dict = field(default_factory=dict, repr=False)

    @property
    def layers(self) -> int:
        return int(self.z_bottom.size)

    @property
    def n_points(self) -> int:
        return int(self.normal.shape[0])

    @property
    def across_direction(self) -> np.ndarray:
        """``d_perp = n x d`` (L, P, 3)."""
        return np.cross(self.normal[None], self.direction)

    def tensors(self) -> np.ndarray:
        """``G = a d (x) d + c d_perp (x) d_perp + n (x) n`` per layer and point, (L, P, 3, 3)."""
        d, e, n = self.direction, self.across_direction, self.normal
        return (self.stretch_along[..., None, None] * d[..., :, None] * d[..., None, :]
                + self.stretch_across[..., None, None] * e[..., :, None] * e[..., None, :]
                + (n[:, :, None] * n[:, None, :])[None])

    def layer_of(self, Zv) -> np.ndarray:
        """The layer index of each ``Z`` (clipped into ``0 .. L-1``)."""
        edges = self.z_top[:-1]
        return np.searchsorted(edges, np.asarray(Zv, float), side="right")

    def with_layers(self, stretch_along, stretch_across, direction, binding=None) -> "LayerProgram":
        """A copy with other stretches and directions (same layers and points)."""
        from dataclasses import replace

        return replace(self, stretch_along=np.asarray(stretch_along, float),
                       stretch_across=np.asarray(stretch_across, float), direction=np.asarray(direction, float),
                       binding=self.binding if binding is None else binding)


def layer_bounds(z_bottom: float, thickness: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
    """``(z_bottom, z_top)`` of ``layers`` equal layers of ``[z_bottom, z_bottom + thickness]``."""
    edges = z_bottom + thickness * np.linspace(0.0, 1.0, int(layers) + 1)
    return edges[:-1].copy(), edges[1:].copy()


def tangent_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(e1, e2)`` spanning the plane normal to each ``normal`` (P, 3)."""
    n = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    helper = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = helper - np.sum(helper * n, axis=-1, keepdims=True) * n
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return e1, np.cross(n, e1)


def design_points(design) -> dict:
    """The shell Jacobians and where the program's values hold, for either kind of design:
    ``jacobians`` ``(X0, X1, x0, x1)`` each (P, 3, 3), ``normal`` (P, 3), ``points`` (P, 3), ``where``."""
    if getattr(design, "kind", "formula") == "mesh":
        from growshell.geometry.triangle_mesh import face_jacobians

        ref = design.reference
        return {"jacobians": (*face_jacobians(ref), *face_jacobians(design.target)),
                "normal": np.asarray(ref.face_normals, float), "points": np.asarray(ref.centroids, float),
                "where": {"face": np.arange(ref.n_faces)}}
    from growshell.growth.metric_design import shell_jacobians

    T1, T2 = np.meshgrid(np.asarray(design.theta1, float), np.asarray(design.theta2, float), indexing="ij")
    ref, tgt = design.reference.evaluate(T1.ravel(), T2.ravel()), design.target.evaluate(T1.ravel(), T2.ravel())
    n = np.asarray(ref.n, float)
    return {"jacobians": (*shell_jacobians(ref), *shell_jacobians(tgt)), "normal": n / np.linalg.norm(n, axis=-1,
            keepdims=True), "points": np.asarray(ref.r, float),
            "where": {"theta1": T1.ravel(), "theta2": T2.ravel(), "shape": T1.shape}}


def clip_to_bounds(values: np.ndarray, bounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(clipped, below, above)``: ``values`` clipped into ``bounds = (lo, hi)`` and where they lay
    below ``lo`` or above ``hi`` by more than :data:`BINDING_TOLERANCE` (relative)."""
    lo, hi = bounds
    tol = BINDING_TOLERANCE * max(abs(lo), abs(hi))
    return np.clip(values, lo, hi), values < lo - tol, values > hi + tol


def binding_records(a_lo, a_hi, c_lo, c_hi, isotropic: bool) -> list[dict]:
    """Per layer the fraction of points at each bound (the masks ``(L, P)`` of
    :func:`clip_to_bounds` of the stretches along and across): ``along_lo``, ``along_hi``,
    ``across_lo``, ``across_hi`` (isotropic: ``stretch_lo``, ``stretch_hi``) and ``any``."""
    binding = []
    for k in range(a_lo.shape[0]):
        record = {"along_lo": float(a_lo[k].mean()), "along_hi": float(a_hi[k].mean()),
                  "across_lo": float(c_lo[k].mean()), "across_hi": float(c_hi[k].mean()),
                  "any": float((a_lo[k] | a_hi[k] | c_lo[k] | c_hi[k]).mean())}
        if isotropic:
            record = {"stretch_lo": record["along_lo"], "stretch_hi": record["along_hi"], "any": record["any"]}
        binding.append(record)
    return binding


def _log_excess(values: np.ndarray, bounds) -> np.ndarray:
    lo, hi = bounds
    v = np.maximum(values, 1e-300)
    return np.log(np.maximum(v / hi, 1.0)) ** 2 + np.log(np.maximum(lo / v, 1.0)) ** 2


def fallback_direction(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The points' first principal axis projected on each tangent plane (unit; (P, 3))."""
    centred = points - points.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0] if len(points) > 1 else np.array([1.0, 0.0, 0.0])
    d = axis[None] - np.sum(axis[None] * normal, axis=-1, keepdims=True) * normal
    bad = np.linalg.norm(d, axis=-1) < 1e-6
    d[bad] = tangent_basis(normal[bad])[0]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def project_growth(layer_growth: np.ndarray, normal: np.ndarray, settings: FabricationSettings,
                   points: np.ndarray | None = None):
    """The clipped in-plane program of the layer-averaged growth ``layer_growth`` (L, P, 3, 3).

    Returns ``(along, across, direction, binding, unclipped)`` (module docstring, steps 2 to 4).
    """
    e1, e2 = tangent_basis(normal)
    S = 0.5 * (layer_growth + np.swapaxes(layer_growth, -1, -2))
    E = np.stack([e1, e2], axis=-1)[None]                       # (1, P, 3, 2)
    M = np.swapaxes(E, -1, -2) @ S @ E                          # (L, P, 2, 2) in the tangent basis
    w, V = np.linalg.eigh(M)                                    # ascending
    w1, w2 = w[..., 1], w[..., 0]
    v1 = np.einsum("lpij,lpj->lpi", np.broadcast_to(E, V.shape[:2] + (3, 2)), V[..., :, 1])
    if points is not None:
        tolerance = ISOTROPIC_PATH_TOLERANCE if settings.isotropic else ISOTROPY_TOLERANCE
        umbilic = (w1 - w2) <= tolerance * np.abs(w1 + w2)
        v1 = np.where(umbilic[..., None], fallback_direction(points, normal)[None], v1)
    v2 = np.cross(normal[None], v1)
    if points is not None and not settings.isotropic:   # the stretches along the fallback directions
        w1 = np.where(umbilic, np.einsum("lpi,lpij,lpj->lp", v1, S, v1), w1)
        w2 = np.where(umbilic, np.einsum("lpi,lpij,lpj->lp", v2, S, v2), w2)
    if settings.isotropic:
        along = across = np.sqrt(np.maximum(w1 * w2, 0.0))
        direction = v1
    else:
        first = _log_excess(w1, settings.stretch_along) + _log_excess(w2, settings.stretch_across)
        second = _log_excess(w2, settings.stretch_along) + _log_excess(w1, settings.stretch_across)
        swap = second < first
        along, across = np.where(swap, w2, w1), np.where(swap, w1, w2)
        direction = np.where(swap[..., None], v2, v1)
    a, a_lo, a_hi = clip_to_bounds(along, settings.stretch_along)
    c, c_lo, c_hi = clip_to_bounds(across, settings.stretch_across)
    binding = binding_records(a_lo, a_hi, c_lo, c_hi, settings.isotropic)
    direction = direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    return a, (a if settings.isotropic else c), direction, binding, {"stretch_along": along,
                                                                      "stretch_across": across}


def layer_average(G, z_bottom: np.ndarray, z_top: np.ndarray, points: int = GAUSS_POINTS) -> np.ndarray:
    """``(1 / dZ) int G(Z) dZ`` over each layer (Gauss-Legendre): (L, ...) for ``G(Z) -> (...)``."""
    x, w = np.polynomial.legendre.leggauss(int(points))
    out = []
    for lo, hi in zip(z_bottom, z_top):
        Zs = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x
        out.append(sum(0.5 * wk * G(Zk) for wk, Zk in zip(w, Zs)))
    return np.stack(out)


def moment_matched(G, averages: np.ndarray, z_bottom: np.ndarray, z_top: np.ndarray,
                   points: int = GAUSS_POINTS) -> np.ndarray:
    """The layer values ``c_k = avg_k + beta (z_k - zbar)`` closest to the averages ``avg_k`` (L, ...)
    whose piecewise-constant field has the exact zeroth and first moments of ``G(Z)`` through the
    thickness, ``int c dZ = int G dZ`` and ``int c Z dZ = int G Z dZ`` (the membrane and the
    bending growth of the shell); one layer: the average."""
    if averages.shape[0] < 2:
        return averages
    x, w = np.polynomial.legendre.leggauss(int(points))
    h = z_top - z_bottom
    zm = 0.5 * (z_bottom + z_top)
    zbar = np.sum(h * zm) / np.sum(h)
    first = 0.0
    for lo, hi in zip(z_bottom, z_top):
        Zs = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x
        first = first + sum(0.5 * (hi - lo) * wk * Zk * G(Zk) for wk, Zk in zip(w, Zs))
    shape = (-1,) + (1,) * (averages.ndim - 1)
    missing = first - np.sum((h * zm).reshape(shape) * averages, axis=0)
    beta = missing / np.sum(h * (zm - zbar) ** 2)
    return averages + ((zm - zbar).reshape(shape)) * beta[None]


def project_design(design, settings: FabricationSettings) -> LayerProgram:
    """The program of ``design`` (a formula or a mesh design): its exact growth averaged over
    each layer, projected on the plane and clipped (module docstring)."""
    case = design.case
    parts = design_points(design)
    X0, X1, x0, x1 = parts["jacobians"]
    zb, zt = layer_bounds(case.z_bottom, case.thickness, settings.layers)
    def exact(Zv):
        return symmetric_root(shell_metric(X0, X1, x0, x1, Zv))

    G = layer_average(exact, zb, zt)
    if settings.projection == "moments":
        G = moment_matched(exact, G, zb, zt)
    if not np.all(np.isfinite(G)):
        bad = int(np.argmax(~np.all(np.isfinite(G), axis=(-1, -2)).any(axis=0)))
        raise GrowshellError(f"{case.source}: fabrication: the design's growth is singular at point {bad} "
                             "(the target shell folds within the thickness)")
    along, across, direction, binding, unclipped = project_growth(G, parts["normal"], settings, parts["points"])
    return LayerProgram(kind=design.kind, growth=settings.growth, z_bottom=zb, z_top=zt, stretch_along=along,
                        stretch_across=across, direction=direction, normal=parts["normal"],
                        points=parts["points"], where=parts["where"], binding=binding, unclipped=unclipped)
