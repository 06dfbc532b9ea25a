"""FE verification of the mesh examples: shape error, Newton iterations, dofs, time and memory.

    python benchmarks/simulate_meshes.py [--cases plate-saddle:64 bumpy-plate sweet-melon-mesh:64]
                                         [--order 2] [--layers 1] [--path compressible-start]

Each entry ``NAME[:N]`` is a bundled mesh example (``N``: its grid points per side, where the
example has a grid) designed and simulated in a fresh process, so that the peak resident
memory is that run's.  One line per run; a Markdown table at the end.  Time on an idle
machine (``uptime``).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))


def _files(name: str, n: int | None) -> dict[str, str]:
    from growshell.mesh_examples import MESH_EXAMPLES

    make = MESH_EXAMPLES[name][1]
    if n is None:
        return make()
    if name == "sweet-melon-mesh":
        return make((n, n))
    if name == "bumpy-plate":
        return make(points=n * n)
    return make(n)


def smooth_error(name: str, n: int, sim) -> float | None:
    """RMS distance of the grown base surface from the analytic target at the face centroids
    (the examples sampled from formulas), relative to the bounding-box diagonal."""
    import numpy as np

    from growshell.mesh_examples import MELON_TARGET, SADDLE, parameter_mesh, sample

    if name == "plate-saddle":
        theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
        formula = SADDLE
    elif name == "sweet-melon-mesh":
        theta, faces = parameter_mesh(((0.0, np.pi), (0.0, 4.0)), (n, n))
        formula = MELON_TARGET
    else:
        return None
    exact = sample(formula, theta[faces].mean(axis=1))
    grown = sim.grown_at(np.arange(len(faces)), np.full((len(faces), 3), 1 / 3))
    return float(np.sqrt(np.mean(np.sum((grown - exact) ** 2, axis=1))) / sim.shape_error.bbox_diagonal)


def one(name: str, n: int | None, order: int, layers: int, path: str) -> dict:
    import growshell as gs

    with tempfile.TemporaryDirectory() as tmp:
        for file_name, text in _files(name, n).items():
            (Path(tmp) / file_name).write_text(text)
        case = gs.load_case(Path(tmp) / f"{name}.toml")
        t0 = time.perf_counter()
        design = gs.design(case)
        t1 = time.perf_counter()
        sim = gs.simulate(design, order=order, layers=layers, path=path)
        t2 = time.perf_counter()
        between = smooth_error(name, n, sim) if n is not None else None
    s = sim.summary
    return {"case": name, "n": n, "faces": s["mesh"]["faces"], "layers": layers, "order": order,
            "dofs": s["mesh"]["dofs"], "steps": s["steps"]["accepted"], "newton_growth": s["newton_iterations"]["path"],
            "newton_final": s["newton_iterations"]["final"], "rms": s["shape_error"]["rms"],
            "max": s["shape_error"]["max"], "rms_centroids_vs_formula": between, "design_s": t1 - t0, "simulate_s": t2 - t1,
            "path_s": s["wall_time"].get("path"), "final_s": s["wall_time"].get("final"),
            "peak_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "passed": s["passed"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["plate-saddle:64", "bumpy-plate", "sweet-melon-mesh:64"])
    parser.add_argument("--order", type=int, default=2)
    parser.add_argument("--layers", type=int, default=1)
    parser.add_argument("--path", default="compressible-start")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        name, _, n = args.one.partition(":")
        print(json.dumps(one(name, int(n) if n else None, args.order, args.layers, args.path)))
        return
    rows = []
    for entry in args.cases:
        cmd = [sys.executable, __file__, "--one", entry, "--order", str(args.order), "--layers", str(args.layers),
               "--path", args.path]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            print(f"{entry}: failed: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else done.returncode}")
            continue
        row = json.loads(done.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row), flush=True)
    print("\n| case | faces | layers | order | dofs | load steps | Newton (path + final) | RMS | max | "
          "RMS at centroids vs formula | simulate (path, final) | peak memory |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['faces']} | {r['layers']} | {r['order']} | {r['dofs']} | {r['steps']} | "
              f"{r['newton_growth']} + {r['newton_final']} | {r['rms']:.2e} | {r['max']:.2e} | "
              f"{'-' if r['rms_centroids_vs_formula'] is None else format(r['rms_centroids_vs_formula'], '.2e')} | "
              f"{r['simulate_s']:.0f} s ({r['path_s']:.0f}, {r['final_s']:.0f}) | {r['peak_MiB']:.0f} MiB |")


if __name__ == "__main__":
    main()
