"""Peak memory of a mesh simulation against a bare sparse Cholesky of the same system.

    python benchmarks/memory.py [--faces 2000 4000 8000] [--solvers direct iterative]
                                [--label after] [--no-bare]

The bundled ``plate-saddle`` example at about ``FACES`` faces (an ``n x n`` grid, ``2 (n - 1)^2``
faces) is designed and simulated at order 2, one layer, on the default path, each run in a
fresh process, so that its peak resident memory (``VmHWM`` of /proc/self/status) is that run's.
``bare``: the same prisms (order 2, one layer) with linear elasticity, statically condensed and
factorised once by NGSolve's ``sparsecholesky``, also in a fresh process: the floor a direct
solver of this system reaches.  One JSON line per run, then a Markdown table of dofs, peak
MiB, KiB per dof, the estimate of ``simulation.json`` and the ratio to the bare factorisation.

``--label`` only tags the rows: the growshell that runs is the one Python imports, so a
before/after comparison runs this script twice, e.g. once with ``PYTHONPATH`` set to a copy of
the older source tree.  Memory figures are reliable on a shared machine, times are not:
``uptime`` is printed first.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASE = "plate-saddle"


def vm_hwm_mib() -> float:
    """The peak resident memory of this process so far (MiB, ``VmHWM``)."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024
    return math.nan


def grid_points(faces: int) -> int:
    """Points per side of the plate grid with about ``faces`` triangles (2 (n - 1)^2)."""
    return int(round(math.sqrt(faces / 2.0))) + 1


def _design(n: int, tmp: str):
    import growshell as gs
    from growshell.mesh_examples import MESH_EXAMPLES

    for file_name, text in MESH_EXAMPLES[CASE][1](n).items():
        (Path(tmp) / file_name).write_text(text)
    return gs.design(gs.load_case(Path(tmp) / f"{CASE}.toml"))


def simulate_one(n: int, solver: str) -> dict:
    import growshell as gs

    with tempfile.TemporaryDirectory() as tmp:
        design = _design(n, tmp)
        before = vm_hwm_mib()
        t0 = time.perf_counter()
        sim = gs.simulate(design, order=2, layers=1, solver=solver)
        wall = time.perf_counter() - t0
    s = sim.summary
    return {"faces": s["mesh"]["faces"], "solver": s["solver"]["kind"], "dofs": s["mesh"]["dofs"],
            "path_dofs": s["path"]["growth_path"]["dofs"], "peak_MiB": vm_hwm_mib(), "before_simulate_MiB": before,
            "estimate_MiB": s["cost"]["estimate"]["peak_MiB"], "simulate_s": wall, "rms": s["shape_error"]["rms"]}


def bare_one(n: int) -> dict:
    """Linear elasticity on the prisms of the case (order 2, one layer), condensed and factorised."""
    import ngsolve as ngs

    from growshell.fem.discretisations.prisms import prism_mesh

    with tempfile.TemporaryDirectory() as tmp:
        design = _design(n, tmp)
        mesh = prism_mesh(design.reference, design.case.thickness, 1).mesh
    before = vm_hwm_mib()
    t0 = time.perf_counter()
    with ngs.TaskManager():
        fes = ngs.VectorH1(mesh, order=2)
        u, v = fes.TnT()
        eps_u, eps_v = ngs.Sym(ngs.Grad(u)), ngs.Sym(ngs.Grad(v))
        a = ngs.BilinearForm(fes, symmetric=True, condense=True)
        a += (2 * ngs.InnerProduct(eps_u, eps_v) + ngs.Trace(eps_u) * ngs.Trace(eps_v)) * ngs.dx
        a.Assemble()
        free = ngs.BitArray(fes.FreeDofs(True))
        for d in range(3):   # the rigid motions: one vertex held (enough for a factorisation)
            free.Clear(d)
        inverse = a.mat.Inverse(free, inverse="sparsecholesky")
        del inverse
    return {"faces": int(design.reference.n_faces), "solver": "bare", "dofs": int(fes.ndof), "path_dofs": None,
            "peak_MiB": vm_hwm_mib(), "before_simulate_MiB": before, "estimate_MiB": None,
            "simulate_s": time.perf_counter() - t0, "rms": None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", nargs="+", type=int, default=[2000, 4000, 8000])
    parser.add_argument("--solvers", nargs="+", default=["direct", "iterative"])
    parser.add_argument("--label", default="")
    parser.add_argument("--no-bare", action="store_true")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        kind, _, n = args.one.partition(":")
        row = bare_one(int(n)) if kind == "bare" else simulate_one(int(n), kind)
        print(json.dumps(row))
        return
    print("uptime:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip(), flush=True)
    rows = []
    for faces in args.faces:
        n = grid_points(faces)
        kinds = ([] if args.no_bare else ["bare"]) + list(args.solvers)
        for kind in kinds:
            done = subprocess.run([sys.executable, __file__, "--one", f"{kind}:{n}"], capture_output=True, text=True)
            if done.returncode != 0:
                tail = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else done.returncode
                print(f"{faces} {kind}: failed: {tail}", flush=True)
                continue
            row = {"label": args.label, "load": os.getloadavg()[0],
                   **json.loads(done.stdout.strip().splitlines()[-1])}
            rows.append(row)
            print(json.dumps(row), flush=True)
    print("uptime:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    bare = {r["faces"]: r["peak_MiB"] for r in rows if r["solver"] == "bare"}
    print("\n| label | faces | solver | dofs | peak MiB | KiB/dof | estimate MiB | x bare | simulate s | load |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = r["peak_MiB"] / bare[r["faces"]] if r["faces"] in bare else math.nan
        estimate = "-" if r["estimate_MiB"] is None else f"{r['estimate_MiB']:.0f}"
        print(f"| {r['label']} | {r['faces']} | {r['solver']} | {r['dofs']} | {r['peak_MiB']:.0f} | "
              f"{1024 * r['peak_MiB'] / r['dofs']:.1f} | {estimate} | {ratio:.2f} | {r['simulate_s']:.0f} | "
              f"{r['load']:.1f} |")


if __name__ == "__main__":
    main()
