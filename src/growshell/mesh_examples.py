"""The bundled mesh cases, made by growshell's own code: case file and mesh files.

Each example is a function returning ``{file name: text}``: the case file ``NAME.toml`` and
the OBJ files it names (written beside it by ``growshell examples NAME``).  The meshes are
sampled from formulas here, deterministically:

- ``plate-saddle``: a square plate (reference mesh) into the saddle ``z = (x^2 - y^2) / 4``;
- ``plate-cap``: a spherical cap (target mesh) from a plate flattened by LSCM;
- ``sweet-melon-mesh``: the paper's cylinder (a formula) into the sweet melon as a mesh,
  its texture coordinates (theta1, theta2) giving the correspondence;
- ``bumpy-plate``: a plate into a bumpy surface on an irregular (Delaunay) mesh of scattered
  points with noisy heights (robustness).
"""

from __future__ import annotations

import numpy as np

from growshell.expressions import THETA, parse_formula
from growshell.geometry.surface import position_function
from growshell.geometry.mesh_files import obj_text

__all__ = ["MESH_EXAMPLES", "grid_triangles", "parameter_mesh", "mesh_example_files", "obj_text"]


def grid_triangles(n1: int, n2: int) -> np.ndarray:
    """Faces of an ``n1 x n2``-point grid (C order, theta1 slowest), two per cell,
    counter-clockwise in (theta1, theta2), diagonals alternating."""
    faces = []
    for i in range(n1 - 1):
        for j in range(n2 - 1):
            a, b, c, d = i * n2 + j, (i + 1) * n2 + j, (i + 1) * n2 + j + 1, i * n2 + j + 1
            faces += [[a, b, c], [a, c, d]] if (i + j) % 2 == 0 else [[a, b, d], [b, c, d]]
    return np.array(faces, dtype=np.int64)


def parameter_mesh(domain, points: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """``(theta (nv, 2), faces)`` of a structured triangulation of the parameter box."""
    (a1, b1), (a2, b2) = domain
    n1, n2 = points
    T1, T2 = np.meshgrid(np.linspace(a1, b1, n1), np.linspace(a2, b2, n2), indexing="ij")
    return np.column_stack([T1.ravel(), T2.ravel()]), grid_triangles(n1, n2)


def sample(position, theta: np.ndarray) -> np.ndarray:
    """The formula ``position`` (three strings in theta1, theta2) at the points ``theta``."""
    exprs = tuple(parse_formula(c, f"position[{i}]", THETA, "<example>") for i, c in enumerate(position))
    return np.asarray(position_function(exprs)(theta[:, 0], theta[:, 1]), float).reshape(-1, 3)


SADDLE = ("theta1", "theta2", "(theta1**2 - theta2**2)/4")
CAP_RADIUS = 2.0
MELON_REFERENCE = ("4*cos(theta1)", "4*sin(theta1)", "theta2")
MELON_TARGET = ("4*cos(2*theta1)*cos(9*pi/40*(theta2-2))", "4*sin(2*theta1)*cos(9*pi/40*(theta2-2))",
                "-4*cos(pi/40*(9*theta2+2))")


def _toml_list(values) -> str:
    return "[" + ", ".join(f'"{v}"' for v in values) + "]"


def plate_saddle(points: int = 64) -> dict[str, str]:
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (points, points))
    plate = np.column_stack([theta, np.zeros(len(theta))])
    saddle = sample(SADDLE, theta)
    case = f"""# Plate -> saddle: a square plate grows into the saddle z = (x^2 - y^2)/4 (mesh targets).
# Both shells are triangle meshes with the same vertices and faces ({len(faces)} faces).
name = "plate-saddle"

[reference]
mesh = "plate-saddle-reference.obj"

[target]
mesh = "plate-saddle-target.obj"

[shell]
thickness = 0.02

[simulation]
order = 2
"""
    head = "growshell example plate-saddle: "
    return {"plate-saddle.toml": case,
            "plate-saddle-reference.obj": obj_text(plate, faces, header=head + "the reference plate"),
            "plate-saddle-target.obj": obj_text(saddle, faces, header=head + "the target saddle")}


def plate_cap(points: int = 48) -> dict[str, str]:
    """A spherical cap of radius 2 over the square [-1, 1]^2, flattened by LSCM into the plate."""
    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (points, points))
    u, v = theta[:, 0], theta[:, 1]
    R = CAP_RADIUS
    cap = np.column_stack([u, v, np.sqrt(R ** 2 - u ** 2 - v ** 2) - R])
    case = f"""# Plate -> spherical cap (radius {R:g}): only the target is a mesh ({len(faces)} faces); the
# reference plate is its least-squares conformal flattening (libigl), area preserved.
name = "plate-cap"

[reference]
flatten = "lscm"

[target]
mesh = "plate-cap-target.obj"

[shell]
thickness = 0.02

[simulation]
order = 2
"""
    return {"plate-cap.toml": case,
            "plate-cap-target.obj": obj_text(cap, faces, header="growshell example plate-cap: a spherical cap")}


def sweet_melon_mesh(points: tuple[int, int] = (64, 64)) -> dict[str, str]:
    theta, faces = parameter_mesh(((0.0, np.pi), (0.0, 4.0)), points)
    melon = sample(MELON_TARGET, theta)
    case = f"""# Cylinder -> sweet melon as a mesh: the paper's reference cylinder (a formula) and its
# sweet-melon target as a triangle mesh ({len(faces)} faces) whose texture coordinates
# (vt) are (theta1, theta2) of each vertex: the correspondence.
name = "sweet-melon-mesh"

[reference]
position = {_toml_list(MELON_REFERENCE)}

[target]
mesh = "sweet-melon-mesh-target.obj"

[shell]
thickness = 0.02

[simulation]
order = 2
"""
    return {"sweet-melon-mesh.toml": case,
            "sweet-melon-mesh-target.obj": obj_text(melon, faces, uv=theta,
                                                    header="growshell example sweet-melon-mesh: the target, vt = theta")}


def bumpy_plate(points: int = 2500, noise: float = 2e-3, seed: int = 7) -> dict[str, str]:
    """Scattered points (a jittered grid and its boundary), Delaunay triangulated, heights of three
    Gaussian bumps plus uniform noise of amplitude ``noise``."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    m = int(np.sqrt(points))
    g = np.linspace(-1.0, 1.0, m)
    X, Y = np.meshgrid(g, g, indexing="ij")
    jitter = 0.35 * (g[1] - g[0]) * rng.uniform(-1, 1, size=(2, m, m))
    inner = np.zeros((m, m), bool)
    inner[1:-1, 1:-1] = True
    P = np.column_stack([(X + jitter[0] * inner).ravel(), (Y + jitter[1] * inner).ravel()])
    faces = Delaunay(P).simplices.astype(np.int64)
    a, b, c = (P[faces[:, k]] for k in range(3))
    flip = ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]) < 0
    faces[flip] = faces[flip][:, ::-1]
    x, y = P[:, 0], P[:, 1]
    z = (0.25 * np.exp(-((x - 0.35) ** 2 + (y - 0.3) ** 2) / 0.12) - 0.2 * np.exp(-((x + 0.4) ** 2 + (y + 0.2) ** 2) / 0.1)
         + 0.15 * np.exp(-((x + 0.1) ** 2 + (y - 0.6) ** 2) / 0.05) + noise * rng.uniform(-1, 1, size=len(x)))
    plate = np.column_stack([P, np.zeros(len(P))])
    bumpy = np.column_stack([P, z])
    case = f"""# Plate -> bumpy surface on an irregular mesh: {len(P)} scattered points, Delaunay triangulated
# ({len(faces)} faces), three Gaussian bumps with noisy heights (amplitude {noise:g}): robustness.
name = "bumpy-plate"

[reference]
mesh = "bumpy-plate-reference.obj"

[target]
mesh = "bumpy-plate-target.obj"

[shell]
thickness = 0.01

[simulation]
order = 2
"""
    head = "growshell example bumpy-plate: "
    return {"bumpy-plate.toml": case,
            "bumpy-plate-reference.obj": obj_text(plate, faces, header=head + "the reference plate"),
            "bumpy-plate-target.obj": obj_text(bumpy, faces, header=head + "the bumpy target")}


#: name -> (one-line title, the function making its files)
MESH_EXAMPLES = {
    "plate-saddle": ("Plate -> saddle, two meshes (mesh target)", plate_saddle),
    "plate-cap": ("Plate -> spherical cap, the plate flattened from the target by LSCM (mesh target)", plate_cap),
    "sweet-melon-mesh": ("Cylinder formula -> the sweet melon as a mesh with texture coordinates (mesh target)",
                         sweet_melon_mesh),
    "bumpy-plate": ("Plate -> bumpy surface, irregular noisy mesh (mesh target)", bumpy_plate),
}


def mesh_example_files(name: str) -> dict[str, str]:
    """``{file name: text}`` of the mesh example ``name`` (the case file first)."""
    return MESH_EXAMPLES[name][1]()
