"""The cost estimate against the measured cost: peak memory and time of bundled mesh examples.

    python benchmarks/cost_estimate.py [--cases plate-saddle:32 plate-saddle:64 bumpy-plate]

Each entry ``NAME[:N]`` (as in ``benchmarks/simulate_meshes.py``) is designed and simulated
with its case file's settings in a fresh process, so that the measured peak resident memory
(``ru_maxrss``) is that run's.  Printed: the dofs of each model, the estimated peak memory
and time bracket (:func:`growshell.fem.pipeline.cost.estimate`, recorded in ``simulation.json``
under ``"cost"``) beside the measured ones; a Markdown table at the end.  Check ``uptime``
first: the time bracket is of an idle 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def one(name: str, n: int | None) -> dict:
    import growshell as gs
    from simulate_meshes import _files

    with tempfile.TemporaryDirectory() as tmp:
        for file_name, text in _files(name, n).items():
            (Path(tmp) / file_name).write_text(text)
        case = gs.load_case(Path(tmp) / f"{name}.toml")
        design = gs.design(case)
        t0 = time.perf_counter()
        sim = gs.simulate(design)
        seconds = time.perf_counter() - t0
    cost = sim.summary["cost"]
    est = cost["estimate"]
    return {"case": name if n is None else f"{name}:{n}", "faces": sim.summary["mesh"]["faces"],
            "dofs": " + ".join(f"{m['dofs']}" for m in est["models"]),
            "orders": " + ".join(f"{m['order']} {m['formulation']}" for m in est["models"]),
            "estimated_MiB": est["peak_MiB"], "measured_MiB": cost["measured_peak_MiB"],
            "time_low_s": est["time_s"]["low"], "time_high_s": est["time_s"]["high"], "time_s": round(seconds, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=["plate-saddle:32", "plate-saddle:64", "bumpy-plate"])
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one is not None:
        name, _, n = args.one.partition(":")
        print(json.dumps(one(name, int(n) if n else None)))
        return 0
    rows = []
    for entry in args.cases:
        out = subprocess.run([sys.executable, __file__, "--one", entry], capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row), flush=True)
    print("\n| case | faces | models (order) | dofs | estimated peak | measured peak | ratio | time bracket | time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['faces']} | {r['orders']} | {r['dofs']} | {r['estimated_MiB']:.0f} MiB | "
              f"{r['measured_MiB']:.0f} MiB | {r['estimated_MiB'] / r['measured_MiB']:.2f} | "
              f"{r['time_low_s']:.0f} - {r['time_high_s']:.0f} s | {r['time_s']:.0f} s |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
