"""Shape error against the thickness 2h, first-order and exact-in-thickness designs side by side.

    python benchmarks/thickness_sweep.py [--cases morning-glory trachea] [--thicknesses 0.01 0.02 ...]
                                         [--results rows.jsonl] [--figure docs/thickness_sweep.png]

Each bundled case is designed and simulated (defaults of its case file, 2 threads) at each 2h
with ``[design] thickness_order = "first"`` and ``"exact"``; one line per run, a Markdown table
and a log-log figure of RMS shape error against 2h.  With ``--results`` each row is appended
to that JSON-lines file and the table and figure show every row in it (a sweep run in parts;
a later row of the same case, 2h and design replaces an earlier one).  Time on an idle machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))


def run(name: str, thickness: float, order: str) -> dict:
    import growshell as gs

    text = gs.bundled_examples()[name].replace("thickness = 0.02", f"thickness = {thickness!r}")
    case = gs.parse_case(text + f'\n[design]\nthickness_order = "{order}"\n', source=f"{name}.toml")
    design = gs.design(case, grid=(41, 41))
    kappa = design.checks["validity"]
    t0 = time.perf_counter()
    sim = gs.simulate(design)
    return {"case": name, "thickness": thickness, "order": order, "rms": sim.shape_error.rms,
            "max": sim.shape_error.max, "seconds": time.perf_counter() - t0,
            "2h_max_kappa": max(kappa.get("thickness_curvature_reference", 0.0),
                                kappa.get("thickness_curvature_target", 0.0))}


def figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for k, name in enumerate(sorted({r["case"] for r in rows})):
        for order, style in (("first", "o-"), ("exact", "s--")):
            pts = sorted((r["thickness"], r["rms"]) for r in rows if r["case"] == name and r["order"] == order)
            if pts:
                ax.loglog(*zip(*pts), style, color=f"C{k}", label=f"{name}, {order}")
    ax.axhline(1e-5, color="0.5", lw=0.8, ls=":", label="target of the exact design (1e-5)")
    ax.set_xlabel("thickness 2h")
    ax.set_ylabel("RMS shape error / bbox diagonal")
    ax.set_title("shape error against thickness: first-order and exact designs")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["morning-glory", "trachea"])
    parser.add_argument("--thicknesses", nargs="+", type=float, default=[0.01, 0.02, 0.04, 0.08, 0.16])
    parser.add_argument("--figure", type=Path, default=None)
    parser.add_argument("--results", type=Path, default=None, help="JSON-lines file the rows are appended to")
    args = parser.parse_args()
    rows = []
    for name in args.cases:
        for thickness in args.thicknesses:
            for order in ("first", "exact"):
                try:
                    row = run(name, thickness, order)
                except Exception as error:  # a thickness the shell does not admit: say so, go on
                    print(f"{name} 2h = {thickness:g} {order}: {type(error).__name__}: {error}", flush=True)
                    continue
                rows.append(row)
                print(json.dumps(row), flush=True)
                if args.results is not None:
                    with args.results.open("a", encoding="utf-8") as fh:
                        fh.write(json.dumps(row) + "\n")
    if args.results is not None:
        rows = _all_rows(args.results)
    table(rows)
    if args.figure is not None and rows:
        figure(rows, args.figure)
        print(f"figure: {args.figure}")


def _all_rows(path: Path) -> list[dict]:
    """The rows of a results file, the last of each (case, 2h, design) kept."""
    latest = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            row = json.loads(line)
            latest[(row["case"], row["thickness"], row["order"])] = row
    return list(latest.values())


def table(rows: list[dict]) -> None:
    print("\n| case | 2h | 2h max|κ| | RMS first order | RMS exact | time first / exact |")
    print("|---|---|---|---|---|---|")
    for name in sorted({r["case"] for r in rows}):
        for thickness in sorted({r["thickness"] for r in rows if r["case"] == name}):
            pair = {r["order"]: r for r in rows if r["case"] == name and r["thickness"] == thickness}
            if len(pair) == 2:
                f, e = pair["first"], pair["exact"]
                print(f"| {name} | {thickness:g} | {f['2h_max_kappa']:.3f} | {f['rms']:.2e} | {e['rms']:.2e} | "
                      f"{f['seconds']:.0f} s / {e['seconds']:.0f} s |")


if __name__ == "__main__":
    main()
