"""Mesh size sweep: direct against iterative solver against ``mpirun -np 2``, the command line as
a user runs it (one fresh process, or two ranks, per run).

    python benchmarks/scaling_sweep.py [--points 64 128 180 254] [--layers 1] [--modes direct iterative np2]
                                       [--path compressible-start] [--max-memory 22GB] [--out DIR]
    python benchmarks/scaling_sweep.py --largest 22000 [--layers 1]

The case is the bundled plate -> saddle mesh example (``growshell.mesh_examples.plate_saddle``) on a
``points x points`` grid: 64, 128, 180, 254 points give 7 938, 32 258, 64 082, 128 018 faces. Each
run writes its case (order 2, ``layers``, ``path``, the solver) into a directory of its own and
runs ``growshell simulate`` (``npN``: under ``mpirun -np N``, the iterative solver on the
distributed prisms, which needs ``--path direct`` or ``from-target``: the default path's
thickness continuation is not distributed); a run the cost estimate refuses is reported with
its one-line refusal.
Per run: faces, dofs, the solver, Newton iterations (path + final), Krylov iterations, the peak
resident memory (one process: ``cost.measured_peak_MiB``; two ranks: each rank's), KiB per dof,
the process wall clock, ``wall_time.total``, the shape error RMS and the verdict; the load
average before and after. One JSON line per run, a Markdown table at the end. Time it on an idle
machine (``uptime``) and give the load beside the figures. ``--largest MIB``: no simulation, the
largest grid whose estimated peak (the cost model of ``growshell.fem.pipeline.cost``, default
path) fits ``MIB``, for each solver.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))

BIN = Path(sys.executable).parent
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1"}


def write_case(directory: Path, points: int, layers: int, path: str, solver: str) -> Path:
    """The plate -> saddle case on ``points x points`` vertices with the sweep's settings."""
    from growshell.mesh_examples import plate_saddle

    for name, text in plate_saddle(points).items():
        if name.endswith(".toml"):
            text = text.replace("order = 2", f'order = 2\nlayers = {layers}\npath = "{path}"\nsolver = "{solver}"')
        (directory / name).write_text(text)
    return directory / "plate-saddle.toml"


def one(points: int, layers: int, mode: str, path: str, max_memory: str, keep: Path | None) -> dict:
    """Run one case and mode; the row of the table."""
    work = Path(tempfile.mkdtemp(prefix=f"sweep-{points}-{mode}-"))
    try:
        ranks = int(mode[2:]) if mode.startswith("np") else 1
        case = write_case(work, points, layers, path, "iterative" if ranks > 1 else mode)
        command = [str(BIN / "growshell"), "simulate", str(case), "--out", str(work / "out"), "--no-progress",
                   "--max-memory", max_memory]
        if ranks > 1:
            mpirun = shutil.which("mpirun", path=str(BIN)) or "mpirun"
            command = [mpirun, "-np", str(ranks), "--oversubscribe", *command]
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, env={**os.environ, **MPI_ENV})
        wall = time.perf_counter() - t0
        row = {"points": points, "layers": layers, "mode": mode, "path": path, "load_before": round(load, 2),
               "load_after": round(os.getloadavg()[0], 2), "process_s": round(wall, 1), "rc": done.returncode}
        summary_file = work / "out" / "simulation.json"
        if not summary_file.exists():
            lines = [ln for ln in done.stderr.splitlines() if ln.startswith("growshell: error")]
            row["error"] = lines[0] if lines else done.stderr.strip().splitlines()[-1:]
            return row
        s = json.loads(summary_file.read_text())
        peaks = s["parallel"].get("measured_peak_MiB_per_rank") if ranks > 1 else [s["cost"]["measured_peak_MiB"]]
        models = s["solver"]["models"]
        row.update(faces=s["mesh"]["faces"], dofs=s["mesh"]["dofs"], solver=s["solver"]["kind"],
                   newton=s["newton_iterations"], krylov={k: m.get("krylov_iterations") for k, m in models.items()},
                   peak_MiB=[round(float(p), 1) for p in peaks], estimate_MiB=s["cost"]["estimate"]["peak_MiB"],
                   KiB_per_dof=round(1024 * max(peaks) / s["mesh"]["dofs"], 2),
                   total_s=round(float(s["wall_time"]["total"]), 1), rms=s["shape_error"]["rms"],
                   passed=s["passed"])
        if keep is not None:
            shutil.copy(summary_file, keep / f"simulation-{points}-{layers}-{mode}.json")
        return row
    finally:
        shutil.rmtree(work, ignore_errors=True)


def estimated_peak(points: int, layers: int, solver: str) -> float:
    """The cost model's peak (MiB, ``growshell.fem.pipeline.cost.estimate``) of the default path
    on the ``points x points`` plate -> saddle, designed but not simulated."""
    import growshell as gs
    from growshell.fem.discretisations.shells import shell_of
    from growshell.fem.pipeline.cost import estimate
    from growshell.fem.pipeline.plan import plan
    from growshell.settings import settings_from_case

    with tempfile.TemporaryDirectory() as tmp:
        case = write_case(Path(tmp), points, layers, "compressible-start", solver)
        design = gs.design(gs.load_case(case))
    shell = shell_of(design)
    settings = settings_from_case(design.case.simulation)
    return float(estimate(shell, plan(shell, settings), settings, solver).peak_mib)


def largest(limit_mib: float, layers: int, solver: str) -> dict:
    """The largest grid whose estimated peak fits ``limit_mib`` (bisection on the points per side)."""
    lo, hi = 16, 64
    while estimated_peak(hi, layers, solver) <= limit_mib:
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if estimated_peak(mid, layers, solver) <= limit_mib else (lo, mid)
    return {"solver": solver, "layers": layers, "points": lo, "faces": 2 * (lo - 1) ** 2,
            "estimate_MiB": round(estimated_peak(lo, layers, solver), 1), "limit_MiB": limit_mib}


def table(rows: list[dict]) -> str:
    head = ("| faces | layers | mode | dofs | Newton (path + final) | Krylov | peak MiB (per rank) | KiB/dof | "
            "simulate s | process s | RMS | load |")
    out = [head, "|" + "---|" * 12]
    for r in rows:
        if "dofs" not in r:
            out.append(f"| {r['points']} pts | {r['layers']} | {r['mode']} | | | | | | | {r['process_s']} | "
                       f"{r.get('error')} | {r['load_before']}–{r['load_after']} |")
            continue
        n = r["newton"]
        out.append(f"| {r['faces']} | {r['layers']} | {r['mode']} | {r['dofs']} | {n.get('path')} + {n.get('final')} | "
                   f"{r['krylov']} | {', '.join(f'{p:.0f}' for p in r['peak_MiB'])} | {r['KiB_per_dof']} | "
                   f"{r['total_s']:.0f} | {r['process_s']:.0f} | {r['rms']:.2e} | {r['load_before']}–{r['load_after']} |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, nargs="+", default=[64, 128, 180, 254])
    parser.add_argument("--layers", type=int, default=1)
    parser.add_argument("--modes", nargs="+", default=["direct", "iterative", "np2"],
                        help="direct, iterative, npN (mpirun -np N, the iterative solver)")
    parser.add_argument("--path", default="compressible-start")
    parser.add_argument("--max-memory", default="22GB")
    parser.add_argument("--out", type=Path, default=None, help="keep each run's simulation.json here")
    parser.add_argument("--largest", type=float, default=None, metavar="MIB",
                        help="only the largest grid whose estimate fits MIB, per solver (no simulation)")
    args = parser.parse_args()
    if args.largest is not None:
        for solver in ("direct", "iterative"):
            print(json.dumps(largest(args.largest, args.layers, solver)), flush=True)
        return
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
    print(f"load: {os.getloadavg()}", flush=True)
    rows = []
    for points in args.points:
        for mode in args.modes:
            rows.append(one(points, args.layers, mode, args.path, args.max_memory, args.out))
            print(json.dumps(rows[-1]), flush=True)
    print(f"\nload after: {os.getloadavg()}\n")
    print(table(rows))


if __name__ == "__main__":
    main()
