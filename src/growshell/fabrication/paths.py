"""Print paths: polylines that follow a layer's direction field on the reference surface.

The field is one unit direction per face of a triangle mesh (a mesh case's reference mesh;
a formula case's theta grid mapped to 3D and triangulated, the grid points' directions
averaged per face), a line field (``d`` and ``-d`` alike).  :func:`trace_paths` seeds
streamlines over the surface (greedily, from the face centroids, wherever no line is within
``spacing``), integrates each both ways exactly across the faces (a straight segment per
face, along the face's direction) and stops it at the boundary, where the field turns by more
than :data:`MAX_TURN` degrees between faces, or closer than ``spacing / 2`` to another line
(or to itself, further back along it than ``2 spacing``).

Files (:func:`write_path_file`): the Shrink-Morph polyline format, one block per polyline,
a line with the count ``N`` and then ``N`` lines ``x y z``; suffix ``.path``.  A flat reference
(every z equal) also gets an SVG of the paths (:func:`path_svg`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["trace_paths", "face_directions", "write_path_file", "read_path_file", "path_svg", "is_flat",
           "grid_faces", "MAX_TURN"]

#: A streamline stops where the direction field turns by more than this between faces (degrees).
MAX_TURN = 60.0
#: A polyline shorter than this many spacings is dropped.
MIN_LENGTH = 1.0


def grid_faces(n1: int, n2: int) -> np.ndarray:
    """Two triangles per cell of an ``n1 x n2`` grid of points in C order."""
    i, j = np.meshgrid(np.arange(n1 - 1), np.arange(n2 - 1), indexing="ij")
    a = (i * n2 + j).ravel()
    b, c, d = a + n2, a + n2 + 1, a + 1
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def face_directions(vertices: np.ndarray, faces: np.ndarray, vertex_directions: np.ndarray) -> np.ndarray:
    """A face's direction from its vertices' (a line field: signs aligned with the first corner),
    projected into the face's plane and normalised, (nf, 3)."""
    d = vertex_directions[faces]                                        # (nf, 3, 3)
    sign = np.sign(np.einsum("fj,fkj->fk", d[:, 0], d))
    sign[sign == 0] = 1.0
    mean = np.einsum("fk,fkj->fj", sign, d)
    V = vertices[faces]
    n = np.cross(V[:, 1] - V[:, 0], V[:, 2] - V[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    mean -= np.sum(mean * n, axis=1, keepdims=True) * n
    return mean / np.maximum(np.linalg.norm(mean, axis=1, keepdims=True), 1e-300)


def is_flat(vertices: np.ndarray, tolerance: float = 1e-9) -> bool:
    """Whether every vertex has the same z (relative to the bounding-box diagonal)."""
    v = np.asarray(vertices, float)
    diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) or 1.0
    return bool(np.ptp(v[:, 2]) <= tolerance * diagonal)


class _Mesh:
    """What the tracer asks of a triangle mesh: per face its corners, edges and neighbours."""

    def __init__(self, vertices, faces, directions):
        self.V, self.F = np.asarray(vertices, float), np.asarray(faces, np.int64)
        self.D = np.asarray(directions, float)
        nf = len(self.F)
        # neighbour across the edge opposite corner k: the edge (k+1, k+2)
        self.neighbour = -np.ones((nf, 3), np.int64)
        edges: dict = {}
        for f, tri in enumerate(self.F):
            for k in range(3):
                key = tuple(sorted((int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3]))))
                edges.setdefault(key, []).append((f, k))
        for pairs in edges.values():
            if len(pairs) == 2:
                (f, k), (g, m) = pairs
                self.neighbour[f, k], self.neighbour[g, m] = g, f
        P = self.V[self.F]
        self.origin, self.e1, self.e2 = P[:, 0], P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
        g11 = np.sum(self.e1 * self.e1, 1)
        g12 = np.sum(self.e1 * self.e2, 1)
        g22 = np.sum(self.e2 * self.e2, 1)
        det = g11 * g22 - g12 ** 2
        self.ginv = np.stack([np.stack([g22, -g12], 1), np.stack([-g12, g11], 1)], 1) / det[:, None, None]

    def local(self, f: int, vector: np.ndarray) -> np.ndarray:
        """The coefficients ``(a, b)`` of ``vector`` in the face's edge basis (least squares)."""
        rhs = np.array([vector @ self.e1[f], vector @ self.e2[f]])
        return self.ginv[f] @ rhs

    def barycentric(self, f: int, p: np.ndarray) -> np.ndarray:
        a, b = self.local(f, p - self.origin[f])
        return np.array([1.0 - a - b, a, b])

    def point(self, f: int, w: np.ndarray) -> np.ndarray:
        return self.origin[f] + w[1] * self.e1[f] + w[2] * self.e2[f]


def _trace_one_way(mesh: _Mesh, face: int, start: np.ndarray, sign: float, max_faces: int,
                   too_close) -> list[np.ndarray]:
    """Points of a streamline from ``start`` in ``face`` along ``sign * d`` until it stops."""
    points, own = [start], []
    f, p = face, start
    direction = sign * mesh.D[f]
    cos_turn = np.cos(np.radians(MAX_TURN))
    for _ in range(max_faces):
        w = np.clip(mesh.barycentric(f, p), 0.0, 1.0)
        w /= w.sum()
        a, b = mesh.local(f, direction)
        rate = np.array([-a - b, a, b])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(rate < -1e-14, -w / rate, np.inf)
        k = int(np.argmin(t))
        if not np.isfinite(t[k]):
            break
        exit_w = w + t[k] * rate
        exit_w[k] = 0.0
        exit_w = np.clip(exit_w, 0.0, 1.0)
        exit_w /= exit_w.sum()
        q = mesh.point(f, exit_w)
        if too_close(p, q, own):
            break
        points.append(q)
        g = int(mesh.neighbour[f, k])
        if g < 0:
            break
        new = mesh.D[g] * (1.0 if mesh.D[g] @ direction >= 0 else -1.0)
        if new @ direction < cos_turn:
            break
        f, p, direction = g, q, new
    return points


def _arc(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def _resampled(points: np.ndarray, step: float) -> np.ndarray:
    """Points along a polyline at most ``step`` apart (its corners kept)."""
    out = [points[:1]]
    for p, q in zip(points[:-1], points[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(q - p) / step)))
        out.append(p + (q - p) * (np.arange(1, n + 1)[:, None] / n))
    return np.concatenate(out)


def trace_paths(vertices, faces, directions, spacing: float, max_lines: int = 100000) -> list[np.ndarray]:
    """Polylines ``(N, 3)`` following the per-face ``directions`` (nf, 3) of a triangle mesh,
    about ``spacing`` apart (module docstring)."""
    from scipy.spatial import cKDTree

    mesh = _Mesh(vertices, faces, directions)
    spacing = float(spacing)
    step = spacing / 4.0
    centroids = mesh.V[mesh.F].mean(axis=1)
    taken = np.empty((0, 3))                    # samples of the accepted lines
    tree = None
    lines: list[np.ndarray] = []
    max_faces = 4 * len(mesh.F) + 10
    # seeds in a spatially spread order: a coarse grid of cells of the spacing, first centroid of each cell
    cells = np.floor((centroids - centroids.min(axis=0)) / spacing).astype(np.int64)
    _, first = np.unique(cells, axis=0, return_index=True)
    order = np.concatenate([np.sort(first), np.setdiff1d(np.arange(len(centroids)), first)])

    def too_close(p, q, own):
        """Whether the segment ``p q`` comes within spacing/2 of another line, or of its own
        half-line further back than 2 spacings."""
        samples = _resampled(np.stack([p, q]), step)[1:]
        if tree is not None and np.any(tree.query(samples)[0] < 0.5 * spacing):
            return True
        behind = np.concatenate(own)[:-8] if own else np.empty((0, 3))
        if len(behind) and np.min(np.linalg.norm(behind[None] - samples[:, None], axis=-1)) < 0.5 * spacing:
            return True
        own.append(samples)
        return False

    from collections import deque

    face_tree = cKDTree(centroids)
    normals = np.cross(mesh.e1, mesh.e2)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    queue = deque((int(f), centroids[f]) for f in order)

    def beside(line):
        """Seeds ``spacing`` either side of a new line, every ``spacing`` along it (Jobard-Lefer)."""
        found = []
        for p, q in zip(line[:-1], line[1:]):
            for point in _resampled(np.stack([p, q]), spacing)[:-1]:
                f = int(face_tree.query(point)[1])
                side = np.cross(normals[f], q - p)
                side /= max(np.linalg.norm(side), 1e-300)
                for sign in (1.0, -1.0):
                    x = point + sign * spacing * side
                    g = int(face_tree.query(x)[1])
                    w = mesh.barycentric(g, x)
                    if np.all(w > -1e-6):
                        found.append((g, mesh.point(g, w)))
        return found

    while queue and len(lines) < max_lines:
        seed, c = queue.popleft()
        if tree is not None and tree.query(c)[0] < 0.9 * spacing:
            continue
        forward = _trace_one_way(mesh, seed, c, 1.0, max_faces, too_close)
        backward = _trace_one_way(mesh, seed, c, -1.0, max_faces, too_close)
        line = np.concatenate([np.asarray(backward[::-1]), np.asarray(forward[1:]).reshape(-1, 3)])
        if len(line) < 2 or _arc(line)[-1] < MIN_LENGTH * spacing:
            continue
        lines.append(line)
        taken = np.concatenate([taken, _resampled(line, step)])
        tree = cKDTree(taken)
        queue.extendleft(reversed(beside(line)))
    return lines


def write_path_file(path, lines) -> Path:
    """The Shrink-Morph polyline file: per line the count ``N``, then ``N`` lines ``x y z``."""
    chunks = []
    for line in lines:
        chunks.append(f"{len(line)}\n")
        chunks.extend(f"{x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in np.asarray(line, float))
    path = Path(path)
    path.write_text("".join(chunks), encoding="utf-8")
    return path


def read_path_file(path) -> list[np.ndarray]:
    """The polylines of a ``.path`` file (:func:`write_path_file`)."""
    rows = Path(path).read_text(encoding="utf-8").split("\n")
    lines, k = [], 0
    while k < len(rows) and rows[k].strip():
        n = int(rows[k])
        lines.append(np.array([[float(v) for v in rows[k + 1 + i].split()] for i in range(n)]).reshape(n, 3))
        k += n + 1
    return lines


def path_svg(lines, size: float = 800.0, stroke: float = 0.8) -> str:
    """An SVG drawing of polylines of a flat reference, x right and y up, ``size`` pixels wide."""
    pts = np.concatenate([np.asarray(line)[:, :2] for line in lines]) if lines else np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = max(float(np.max(hi - lo)), 1e-300)
    scale = (size - 20.0) / span
    width, height = (hi - lo) * scale + 20.0
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.1f}" height="{height:.1f}" '
           f'viewBox="0 0 {width:.1f} {height:.1f}">',
           f'<g fill="none" stroke="black" stroke-width="{stroke}">']
    for line in lines:
        xy = (np.asarray(line)[:, :2] - lo) * scale
        coords = " ".join(f"{10 + x:.2f},{height - 10 - y:.2f}" for x, y in xy)
        out.append(f'<polyline points="{coords}"/>')
    out += ["</g>", "</svg>", ""]
    return "\n".join(out)
