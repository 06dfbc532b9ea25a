"""Direct against iterative linear solver on the mesh examples: Newton and Krylov iterations,
linear-solve time, wall time, peak memory and the shape error.

    python benchmarks/solvers.py [--cases plate-saddle:32] [--order 2] [--layers 1]
                                 [--solvers direct iterative] [--poisson-ratio 0.4995]
                                 [--path compressible-start]

Each run (a case and a solver) is designed and simulated in a fresh process, so that its peak
resident memory (``VmHWM``) is that run's; the high-water mark is also read after each phase
(the phases' progress reports), which shows where the memory goes.  One JSON line per run and a
Markdown table at the end.  Give the machine's load (``uptime``) beside the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))


def vm_hwm_mib() -> float:
    """The peak resident memory of this process so far (MiB, ``VmHWM`` of /proc/self/status)."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024
    return float("nan")


def one(name: str, n: int | None, order: int, layers: int, solver: str, nu: float, path: str) -> dict:
    import growshell as gs
    from growshell.mesh_examples import MESH_EXAMPLES

    make = MESH_EXAMPLES[name][1]
    phases = {}

    def progress(s, info):
        phases.setdefault(info.get("phase", "?"), vm_hwm_mib())
        phases[info.get("phase", "?")] = vm_hwm_mib()

    with tempfile.TemporaryDirectory() as tmp:
        for file_name, text in (make() if n is None else make(n)).items():
            (Path(tmp) / file_name).write_text(text)
        case = gs.load_case(Path(tmp) / f"{name}.toml")
        design = gs.design(case)
        before = vm_hwm_mib()
        t0 = time.perf_counter()
        sim = gs.simulate(design, order=order, layers=layers, solver=solver, poisson_ratio=nu, path=path,
                          progress=progress)
        wall = time.perf_counter() - t0
    s = sim.summary
    models = s["solver"]["models"]
    return {"case": name, "n": n, "faces": s["mesh"]["faces"], "layers": layers, "order": order, "nu": nu,
            "solver": s["solver"]["kind"], "dofs": s["mesh"]["dofs"], "newton": s["newton_iterations"]["total"],
            "krylov": {role: m["krylov_iterations"] for role, m in models.items()},
            "krylov_per_newton": {role: m["krylov_per_newton_step"] for role, m in models.items()},
            "linear_solve_s": {role: m["linear_solve_s"] for role, m in models.items()},
            "rms": s["shape_error"]["rms"], "simulate_s": wall, "peak_MiB": vm_hwm_mib(),
            "peak_before_MiB": before, "peak_after_phase_MiB": phases,
            "estimate_MiB": s["cost"]["estimate"]["peak_MiB"], "passed": s["passed"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["plate-saddle:32"])
    parser.add_argument("--order", type=int, default=2)
    parser.add_argument("--layers", type=int, default=1)
    parser.add_argument("--solvers", nargs="+", default=["direct", "iterative"])
    parser.add_argument("--poisson-ratio", type=float, default=0.4995)
    parser.add_argument("--path", default="compressible-start")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--solver", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        name, _, n = args.one.partition(":")
        print(json.dumps(one(name, int(n) if n else None, args.order, args.layers, args.solver, args.poisson_ratio,
                             args.path)))
        return
    print(f"load: {os.getloadavg()}", flush=True)
    rows = []
    for entry in args.cases:
        for solver in args.solvers:
            cmd = [sys.executable, __file__, "--one", entry, "--solver", solver, "--order", str(args.order),
                   "--layers", str(args.layers), "--poisson-ratio", str(args.poisson_ratio), "--path", args.path]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                tail = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else done.returncode
                print(f"{entry} {solver}: failed: {tail}")
                continue
            row = json.loads(done.stdout.strip().splitlines()[-1])
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(f"\nload after: {os.getloadavg()}")
    print("\n| case | faces | order | nu | solver | dofs | Newton | Krylov (per model) | linear solve s | "
          "simulate s | peak MiB | estimate MiB | RMS |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['faces']} | {r['order']} | {r['nu']} | {r['solver']} | {r['dofs']} | {r['newton']} | "
              f"{r['krylov']} | {r['linear_solve_s']} | {r['simulate_s']:.0f} | {r['peak_MiB']:.0f} | "
              f"{r['estimate_MiB']:.0f} | {r['rms']:.4e} |")


if __name__ == "__main__":
    main()
