"""Structured hexahedral meshes of the parameter box ``Omega_r x [0, 2h]``."""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import dataclass

import numpy as np

from growshell.fem.measurement.shape_error import bounding_box_diagonal
from growshell.geometry.surface import ParametricSurface

__all__ = ["BoxMesh", "box_mesh", "auto_elements", "choose_supports", "BOUNDARIES"]

#: auto_elements: largest turning of the target normal (rad) and change of the log metric
#: per element, for order 4 (proportional to the order).
ALPHA = 0.5
BETA = 0.6

log = logging.getLogger(__name__)

#: Boundary names: base (Z = 0), top (Z = 2h), and the four lateral faces.
BOUNDARIES = ("base", "top", "theta1_start", "theta1_end", "theta2_start", "theta2_end")


@dataclass
class BoxMesh:
    """An NGSolve mesh of the parameter box and its structured numbering.

    ``vertex[i, j, k]`` is the netgen point number (0-based) of the grid point
    ``(t1[i], t2[j], z[k])``; with ``periodic`` the faces theta1 = a1 and theta1 = b1 are
    identified (their vertices stay distinct mesh vertices).
    """

    mesh: object
    t1: np.ndarray
    t2: np.ndarray
    z: np.ndarray
    vertex: np.ndarray
    periodic: bool

    @property
    def elements(self) -> tuple[int, int, int]:
        return (self.t1.size - 1, self.t2.size - 1, self.z.size - 1)


def box_mesh(domain, thickness: float, elements, periodic: bool = False, bottom: float = 0.0) -> BoxMesh:
    """A mesh of ``[a1, b1] x [a2, b2] x [bottom, bottom + thickness]`` with ``n1 x n2 x n3``
    hexahedra (``bottom``: 0 on the base, ``-h`` on the mid-surface, :mod:`growshell.geometry.placement`).

    The coordinates x, y, z of the mesh are theta1, theta2 and Z.  Boundaries are named
    as in :data:`BOUNDARIES`; the volume is ``"shell"``.
    """
    import ngsolve as ngs
    from netgen.meshing import Element2D, Element3D, FaceDescriptor, Mesh, MeshPoint
    from netgen.meshing import IdentificationType
    from netgen.csg import Pnt

    (a1, b1), (a2, b2) = domain
    n1, n2, n3 = (int(n) for n in elements)
    if periodic and n1 < 3:
        raise ValueError("a periodic mesh needs at least 3 elements along theta1")
    t1 = np.linspace(a1, b1, n1 + 1)
    t2 = np.linspace(a2, b2, n2 + 1)
    zz = np.linspace(bottom, bottom + thickness, n3 + 1)
    m = Mesh(dim=3)
    vertex = np.empty((n1 + 1, n2 + 1, n3 + 1), dtype=np.int64)
    pids = {}
    for i in range(n1 + 1):
        for j in range(n2 + 1):
            for k in range(n3 + 1):
                p = m.Add(MeshPoint(Pnt(float(t1[i]), float(t2[j]), float(zz[k]))))
                pids[i, j, k] = p
                vertex[i, j, k] = p.nr - 1
    m.SetMaterial(1, "shell")
    for i in range(n1):
        for j in range(n2):
            for k in range(n3):
                v = [pids[i, j, k], pids[i + 1, j, k], pids[i + 1, j + 1, k], pids[i, j + 1, k],
                     pids[i, j, k + 1], pids[i + 1, j, k + 1], pids[i + 1, j + 1, k + 1], pids[i, j + 1, k + 1]]
                m.Add(Element3D(1, v))
    for q, name in enumerate(BOUNDARIES):
        m.Add(FaceDescriptor(surfnr=q + 1, domin=1, bc=q + 1))
        m.SetBCName(q, name)
    P = pids
    for i in range(n1):
        for j in range(n2):
            m.Add(Element2D(1, [P[i, j, 0], P[i, j + 1, 0], P[i + 1, j + 1, 0], P[i + 1, j, 0]]))
            m.Add(Element2D(2, [P[i, j, n3], P[i + 1, j, n3], P[i + 1, j + 1, n3], P[i, j + 1, n3]]))
    for j in range(n2):
        for k in range(n3):
            m.Add(Element2D(3, [P[0, j, k], P[0, j, k + 1], P[0, j + 1, k + 1], P[0, j + 1, k]]))
            m.Add(Element2D(4, [P[n1, j, k], P[n1, j + 1, k], P[n1, j + 1, k + 1], P[n1, j, k + 1]]))
    for i in range(n1):
        for k in range(n3):
            m.Add(Element2D(5, [P[i, 0, k], P[i + 1, 0, k], P[i + 1, 0, k + 1], P[i, 0, k + 1]]))
            m.Add(Element2D(6, [P[i, n2, k], P[i, n2, k + 1], P[i + 1, n2, k + 1], P[i + 1, n2, k]]))
    if periodic:
        for j in range(n2 + 1):
            for k in range(n3 + 1):
                m.AddPointIdentification(P[0, j, k], P[n1, j, k], identnr=1, type=IdentificationType.PERIODIC)
    return BoxMesh(mesh=ngs.Mesh(m), t1=t1, t2=t2, z=zz, vertex=vertex, periodic=periodic)


def auto_elements(target, domain, order: int, periodic: bool, thickness: float,
                  samples: int = 161) -> tuple[int, int, int]:
    """Element counts from the target: the turning of its normal and the variation of its metric.

    Along each parameter direction the number of elements is chosen such that one element
    spans at most ``ALPHA (order / 4)`` radians of turning of the target normal and at most a
    change of ``log sqrt(E)`` and ``log sqrt(G)`` of ``BETA (order / 4)``, with at least 6
    elements (8 around a closed shell).  One element through the thickness.
    """
    (a1, b1), (a2, b2) = domain
    # staggered interior sample (avoids exactly singular parameter lines)
    u = a1 + (b1 - a1) * (np.arange(samples) + 0.5) / samples
    v = a2 + (b2 - a2) * (np.arange(samples) + 0.5) / samples
    U, V = np.meshgrid(u, v, indexing="ij")
    sample = ParametricSurface(tuple(target)).evaluate(U, V)
    x1, x2 = sample.g1, sample.g2
    nrm = np.cross(x1, x2)
    ln = np.linalg.norm(nrm, axis=-1, keepdims=True)
    n = nrm / np.where(ln > 0, ln, 1.0)
    logs = [np.log(np.maximum(w, 1e-3 * np.max(w))) for w in (np.linalg.norm(x1, axis=-1), np.linalg.norm(x2, axis=-1))]

    def turning(axis):
        dn = np.linalg.norm(np.diff(n, axis=axis), axis=-1)
        dn = np.where(np.isfinite(dn), np.minimum(dn, 2.0), 0.0)
        return float(np.max(np.sum(2 * np.arcsin(np.clip(dn / 2, 0, 1)), axis=axis)))

    def metric(axis):
        return max(float(np.max(np.sum(np.abs(np.diff(lv, axis=axis)), axis=axis))) for lv in logs)

    alpha = ALPHA * order / 4
    beta = BETA * order / 4
    n1 = max(math.ceil(turning(0) / alpha), math.ceil(metric(0) / beta), 8 if periodic else 6)
    n2 = max(math.ceil(turning(1) / alpha), math.ceil(metric(1) / beta), 6)
    log.debug("auto elements: turning %.3g %.3g rad, metric %.3g %.3g -> %d x %d", turning(0), turning(1),
              metric(0), metric(1), n1, n2)
    return (int(n1), int(n2), 1)


def choose_supports(box, reference_fn, target_fn, candidates: int = 7):
    """Three base vertices (i, j) spanning a large triangle in the reference and the target.

    The supports (one vertex fixed, one held in two components, one in one component)
    remove the rigid motions only, so they carry no load at an equilibrium.
    """
    n1, n2, _ = box.elements
    imax = n1 - 1 if box.periodic else n1
    I = np.unique(np.round(np.linspace(0, imax, min(candidates, imax + 1))).astype(int))
    J = np.unique(np.round(np.linspace(0, n2, min(candidates, n2 + 1))).astype(int))
    ii, jj = (a.ravel() for a in np.meshgrid(I, J, indexing="ij"))
    t1 = box.t1[ii]
    t2 = box.t2[jj]
    P = reference_fn(t1, t2)
    Q = target_fn(t1, t2)
    dP = bounding_box_diagonal(P) or 1.0
    dQ = bounding_box_diagonal(Q) or 1.0
    combos = np.array(list(itertools.combinations(range(len(ii)), 3)))

    def area(X):
        a, b, c = X[combos[:, 0]], X[combos[:, 1]], X[combos[:, 2]]
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    score = np.minimum(area(P) / dP ** 2, area(Q) / dQ ** 2)
    best = combos[int(np.argmax(score))]
    # the fully fixed vertex: the one closest to the middle of the parameter domain
    mid = np.array([0.5 * (box.t1[0] + box.t1[-1]), 0.5 * (box.t2[0] + box.t2[-1])])
    order = sorted(best, key=lambda k: np.hypot(t1[k] - mid[0], t2[k] - mid[1]))
    return [(int(ii[k]), int(jj[k])) for k in order]
