"""Mesh refinement and thickness studies of the forward simulation.

    python benchmarks/fem_refinement.py [--mesh] [--thickness] [--example sweet-melon]

``--mesh``: the sweet melon grown once (default discretisation), then its fully grown
state re-solved (:func:`growshell.fem.resolve_on_mesh`) on a sequence of meshes and orders;
prints dofs, shape error (RMS / max over the bbox diagonal) and observed orders of
convergence in the element size.

``--thickness``: full simulations for 2h = 0.01 ... 0.08 of the sweet melon (whose
printed growth is exactly stress-free: no error of order h is expected) and of the
morning glory (growth designed to first order in Z: the residual incompatibility is
O(Z^2)); prints the shape error against 2h and the observed order in h.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tests" / "fem"))  # the paper's printed growth (test data)

from growshell.fem import SimulationSettings, resolve_on_mesh, simulate_growth  # noqa: E402
from paper_examples import paper_problem  # noqa: E402


def _rate(e0, e1, h0, h1):
    if e0 <= 0 or e1 <= 0:
        return float("nan")
    return math.log(e0 / e1) / math.log(h0 / h1)


def mesh_study(name: str, meshes, orders, threads: int, rows: list) -> None:
    problem = paper_problem(name)
    t0 = time.perf_counter()
    base = simulate_growth(problem, SimulationSettings(threads=threads, record_states=False))
    bs = base.summary
    print(f"# {name}: path on {bs['mesh']['path_elements']} Q{bs['mesh']['path_order']}, final "
          f"{bs['mesh']['elements']} Q{bs['mesh']['order']}: RMS {base.rms_error:.3e}, {time.perf_counter() - t0:.0f} s")
    print(f"{'order':>5s} {'elements':>10s} {'dofs':>7s} {'newton':>6s} {'time/s':>7s} {'RMS':>10s} {'max':>10s} "
          f"{'rate RMS':>8s} {'rate max':>8s} {'energy/(mu V)':>13s}")
    for order in orders:
        prev = None
        for el in meshes:
            st = SimulationSettings(elements=el, order=order, threads=threads, record_states=False)
            t1 = time.perf_counter()
            try:
                r = resolve_on_mesh(problem, base, st)
            except Exception as exc:  # report and go on with the study
                print(f"{order:>5d} {'x'.join(map(str, el)):>10s} failed: {exc}")
                continue
            dt = time.perf_counter() - t1
            h = (problem.domain[0][1] - problem.domain[0][0]) / el[0]
            rr = (_rate(prev[0], r.rms_error, prev[2], h), _rate(prev[1], r.max_error, prev[2], h)) if prev else \
                (float("nan"), float("nan"))
            s = r.summary
            print(f"{order:>5d} {'x'.join(map(str, el)):>10s} {s['mesh']['dofs']:>7d} "
                  f"{s['newton_iterations']['final']:>6d} {dt:7.1f} {r.rms_error:10.3e} {r.max_error:10.3e} "
                  f"{rr[0]:8.2f} {rr[1]:8.2f} {s['energy']['elastic_energy_per_mu_volume']:13.3e}", flush=True)
            rows.append({"study": "mesh", "example": name, "order": order, "elements": list(el),
                         "dofs": s["mesh"]["dofs"], "rms": r.rms_error, "max": r.max_error, "time": dt,
                         "newton": s["newton_iterations"]["final"],
                         "energy_per_mu_volume": s["energy"]["elastic_energy_per_mu_volume"]})
            prev = (r.rms_error, r.max_error, h)


def thickness_study(names, thicknesses, threads: int, rows: list) -> None:
    for name in names:
        print(f"# {name}: shape error against the thickness 2h (default discretisation)")
        print(f"{'2h':>7s} {'elements':>10s} {'dofs':>7s} {'time/s':>7s} {'RMS':>10s} {'max':>10s} "
              f"{'order RMS':>9s} {'energy/(mu V)':>13s}")
        prev = None
        for t in thicknesses:
            t0 = time.perf_counter()
            try:
                r = simulate_growth(paper_problem(name, thickness=t),
                                    SimulationSettings(threads=threads, record_states=False))
            except Exception as exc:
                print(f"{t:7.3f} failed: {exc}")
                continue
            dt = time.perf_counter() - t0
            s = r.summary
            rate = _rate(prev[0], r.rms_error, prev[1], t) if prev else float("nan")
            print(f"{t:7.3f} {'x'.join(map(str, s['mesh']['elements'])):>10s} {s['mesh']['dofs']:>7d} {dt:7.1f} "
                  f"{r.rms_error:10.3e} {r.max_error:10.3e} {rate:9.2f} "
                  f"{s['energy']['elastic_energy_per_mu_volume']:13.3e}", flush=True)
            rows.append({"study": "thickness", "example": name, "thickness": t, "elements": s["mesh"]["elements"],
                         "rms": r.rms_error, "max": r.max_error, "time": dt,
                         "energy_per_mu_volume": s["energy"]["elastic_energy_per_mu_volume"]})
            prev = (r.rms_error, t)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", action="store_true", help="mesh refinement study (sweet melon)")
    ap.add_argument("--thickness", action="store_true", help="error against the thickness")
    ap.add_argument("--example", default="sweet-melon")
    ap.add_argument("--thickness-examples", nargs="+", default=["sweet-melon", "morning-glory"])
    ap.add_argument("--thicknesses", type=float, nargs="+", default=[0.01, 0.02, 0.04, 0.08])
    ap.add_argument("--orders", type=int, nargs="+", default=[3, 4])
    ap.add_argument("--meshes", nargs="+", default=["6x3", "8x4", "10x5", "13x7", "16x8", "20x10"],
                    help="element counts N1xN2 of the mesh study (one element through the thickness)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path)
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING)
    if not (args.mesh or args.thickness):
        args.mesh = args.thickness = True
    rows: list = []
    if args.mesh:
        meshes = [tuple(int(n) for n in m.split("x")) + (1,) for m in args.meshes]
        mesh_study(args.example, meshes, args.orders, args.threads, rows)
    if args.thickness:
        thickness_study(args.thickness_examples, args.thicknesses, args.threads, rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
