"""Forward-simulate every bundled example to full growth and print a table.

    python benchmarks/simulate_examples.py [NAME ...] [--out DIR] [--path PATH] [--threads 2]

For each case in ``src/growshell/examples``: design the growth tensor
(:func:`growshell.growth.design.design`), simulate it at the default resolution
(``[simulation]`` of the case, else growshell.fem defaults) and report dofs, wall time,
load steps, Newton iterations (and per load step of the growth path), the largest
distortion along a designed growth history, the shape error (RMS and max distance over the target's
bounding-box diagonal) and the path used.  Targets: RMS < 0.05 % (sweet melon < 0.01 %),
wall time < 5 min (sweet melon < 2 min) on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from growshell.case import load_case  # noqa: E402
from growshell.errors import GrowshellError  # noqa: E402
from growshell.fem import settings_from_case, simulate_growth, write_outputs  # noqa: E402
from growshell.fem.pipeline.simulate import problem_from_design  # noqa: E402
from growshell.growth.design import design  # noqa: E402
from growshell.growth.history import history_of  # noqa: E402
from growshell.settings import PATHS  # noqa: E402

EXAMPLES = ROOT / "src" / "growshell" / "examples"
TARGET_RMS = {"sweet-melon": 1e-4}
TARGET_TIME = {"sweet-melon": 120.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", help="example names (default: all)")
    ap.add_argument("--out", type=Path, help="write the outputs of each example into OUT/NAME")
    ap.add_argument("--path", choices=PATHS,
                    help="override the load path (from-target: no growth, Newton from the target shell; "
                         "designed: the case's [growth_path]; blend: the straight blend)")
    ap.add_argument("--incompressible", action="store_true", help="exactly incompressible material")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--grid", type=int, nargs=2, default=(101, 101), help="design grid")
    ap.add_argument("--json", type=Path, help="write the table as JSON")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(relativeCreated)9.0f %(name)s: %(message)s")
    files = sorted(EXAMPLES.glob("*.toml"))
    if args.names:
        files = [f for f in files if f.stem in args.names]
    rows = []
    header = (f"{'example':26s} {'elements':>10s} {'p':>2s} {'dofs':>7s} {'time/s':>7s} {'path/s':>7s} "
              f"{'steps':>5s} {'cut':>4s} {'newton':>6s} {'n/step':>6s} {'max dist':>9s} {'RMS':>9s} {'max':>9s}  path")
    print(header)
    print("-" * len(header))
    ok = True
    for f in files:
        case = load_case(f)
        overrides = {"threads": args.threads}
        if args.path:
            overrides["path"] = args.path
        if args.incompressible:
            overrides["incompressible"] = True
        settings = settings_from_case(case.simulation, **overrides)
        t0 = time.perf_counter()
        try:
            d = design(case, grid=tuple(args.grid))
            problem = problem_from_design(case, d, history=history_of(case, settings.path))
            t_design = time.perf_counter() - t0
            res = simulate_growth(problem, settings)
        except GrowshellError as exc:
            print(f"{case.name:26s} FAILED: {exc}")
            rows.append({"example": case.name, "error": str(exc)})
            ok = False
            continue
        total = time.perf_counter() - t0
        s = res.summary
        el = "x".join(str(n) for n in s["mesh"]["elements"])
        rms, mx = s["shape_error"]["rms"], s["shape_error"]["max"]
        sim_time = s["wall_time"]["total"]
        path = s["path_used"] + ("/incompressible" if settings.incompressible else "")
        history = s.get("growth_history") or {}
        per_step = s["newton_iterations"]["path"] / max(1, s["steps"]["accepted"])
        max_distortion = history.get("max_distortion") or float("nan")
        print(f"{case.name:26s} {el:>10s} {s['mesh']['order']:>2d} {s['mesh']['dofs']:>7d} {sim_time:7.1f} "
              f"{s['wall_time']['path']:7.1f} {s['steps']['accepted']:>5d} {s['steps']['cutbacks']:>4d} "
              f"{s['newton_iterations']['total']:>6d} {per_step:6.2f} {max_distortion:9.2e} {rms:9.2e} {mx:9.2e}  {path}"
              + ("  [another equilibrium: distortion %.1e vs target %.1e, RMS %.1e after a reflection]"
                 % (s["energy"]["distortion"], s["energy"]["target_distortion"], s["shape_error"]["mirror_rms"])
                 if s["warnings"] else ""), flush=True)
        good = rms < TARGET_RMS.get(case.name, 5e-4) and sim_time < TARGET_TIME.get(case.name, 300.0)
        ok &= good
        rows.append({"example": case.name, "elements": s["mesh"]["elements"], "order": s["mesh"]["order"],
                     "dofs": s["mesh"]["dofs"], "design_time": t_design, "simulation_time": sim_time,
                     "path_time": s["wall_time"]["path"], "total_time": total, "steps": s["steps"]["accepted"],
                     "cutbacks": s["steps"]["cutbacks"], "newton": s["newton_iterations"]["total"],
                     "newton_per_path_step": per_step, "max_path_distortion": history.get("max_distortion"), "rms": rms,
                     "max": mx, "mirror_rms": s["shape_error"]["mirror_rms"], "path": path, "growth": s["growth"]["kind"],
                     "energy_per_mu_volume": s["energy"]["elastic_energy_per_mu_volume"],
                     "distortion": s["energy"]["distortion"], "target_distortion": s["energy"]["target_distortion"],
                     "warnings": s["warnings"], "passed": s["passed"], "meets_targets": good})
        if args.out:
            out = args.out / case.name
            out.mkdir(parents=True, exist_ok=True)
            write_outputs(res, out)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    print("all targets met" if ok else "some targets NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
