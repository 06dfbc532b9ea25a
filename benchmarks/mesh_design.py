"""Mesh designs: convergence to the analytic design, and the time and memory of large meshes.

    python benchmarks/mesh_design.py [--sizes 9 17 33 65] [--large 181]

1. Convergence: the paper's sweet melon sampled on n x n meshes (formula reference, target
   mesh), the mesh design against Eq:GT1 at the face centroids: max error of G0 over all
   faces, of G1 over the faces away from the boundary, and the observed orders.
2. Scale: the plate -> saddle on an n x n grid (2 (n - 1)^2 faces; 181: 64 800 faces), the
   whole design (reading the OBJ files, checks included) timed, with the peak resident memory.
Run on an idle machine (``uptime``) for the timings.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))

import growshell as gs  # noqa: E402
from growshell.expressions import THETA, THETA1, THETA2, parse_formula  # noqa: E402
from growshell.geometry.triangle_mesh import TriangleMesh  # noqa: E402
from growshell.growth.mesh_design import design_mesh, mesh_growth  # noqa: E402
from growshell.mesh_examples import MELON_REFERENCE, MELON_TARGET, parameter_mesh, plate_saddle, sample  # noqa: E402


def melon_errors(n: int, G0f, G1f) -> tuple[float, float, float]:
    theta, faces = parameter_mesh(((0.0, np.pi), (0.0, 4.0)), (n, n))
    target = TriangleMesh(sample(MELON_TARGET, theta), faces)
    surf = gs.ParametricSurface(tuple(parse_formula(c, "s", THETA) for c in MELON_REFERENCE))
    s = surf.evaluate(theta[:, 0], theta[:, 1])
    parts = mesh_growth(TriangleMesh(s.r, faces, normals=s.n), target)
    c = theta[faces].mean(axis=1)
    G0a = np.array([np.asarray(G0f(a, b), float) for a, b in c])
    G1a = np.array([np.asarray(G1f(a, b), float) for a, b in c])
    inner = ~np.any(np.isin(faces, target.boundary_vertices), axis=1)
    e0 = np.abs(parts["G0_faces"] - G0a).max(axis=(1, 2)).max()
    e1 = np.abs(parts["G1_faces"] - G1a).max(axis=(1, 2))[inner].max()
    return float(e0), float(e1), float(np.pi / (n - 1))


def convergence(sizes) -> None:
    design = gs.design(gs.load_example("sweet-melon"), grid=(11, 11))
    G0f = sympy.lambdify((THETA1, THETA2), design.G0_symbolic, "numpy")
    G1f = sympy.lambdify((THETA1, THETA2), design.G1_symbolic, "numpy")
    print("| mesh | faces | max err G0 | order | max err G1 (interior) | order |")
    print("|---|---|---|---|---|---|")
    prev = None
    for n in sizes:
        e0, e1, h = melon_errors(n, G0f, G1f)
        o0 = o1 = "-"
        if prev is not None:
            o0 = f"{np.log(prev[0] / e0) / np.log(prev[2] / h):.2f}"
            o1 = f"{np.log(prev[1] / e1) / np.log(prev[2] / h):.2f}"
        print(f"| {n} x {n} | {2 * (n - 1) ** 2} | {e0:.3e} | {o0} | {e1:.3e} | {o1} |")
        prev = (e0, e1, h)


def scale(n: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in plate_saddle(n).items():
            (Path(tmp) / name).write_text(text)
        case = gs.load_case(Path(tmp) / "plate-saddle.toml")
        t0 = time.perf_counter()
        design = design_mesh(case)
        wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"design of {design.reference.n_faces} faces ({design.reference.n_vertices} vertices): {wall:.2f} s "
          f"(read {design.timings['read_meshes']:.2f} s, design {design.timings['design']:.2f} s, "
          f"checks {design.timings['checks']:.2f} s), peak memory {peak:.0f} MiB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[9, 17, 33, 65])
    parser.add_argument("--large", type=int, default=181)
    args = parser.parse_args()
    convergence(args.sizes)
    scale(args.large)


if __name__ == "__main__":
    main()
