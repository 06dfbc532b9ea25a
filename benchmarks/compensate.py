"""Growth compensation of the bundled held, loaded cases: shape error before and after.

    python benchmarks/compensate.py [--cases sweet-melon-gravity trachea-pressure] [--degree 3]
                                    [--mesh-cases sweet-melon-mesh] [--tolerance X]
                                    [--elements N1 N2 N3 --order P] [--out DIR] [-v]

Each case is designed on a 41 x 41 grid, simulated held and loaded (its case file's settings,
2 threads) and its growth corrected (``growshell.compensate``).  ``--mesh-cases`` (default
none) runs bundled mesh examples held and loaded as :data:`HELD_MESH` says (the sweet melon
as a mesh: its seam clamped, its weight as in ``sweet-melon-gravity``).  One line per case, then a
Markdown table: uncorrected and corrected RMS and max shape error (of the bounding-box
diagonal), iterations, coefficients, time.  With ``--out`` the outputs of each case are
written to ``DIR/<case>``.  Time on an idle machine (``uptime``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))


#: Supports and loads of the mesh examples: the vertices clamped (a function of the reference
#: mesh) and the case-file tables.
HELD_MESH = {
    "sweet-melon-mesh": (lambda ref: [int(v) for v in ((ref.uv[:, 0] < 1e-9) | (ref.uv[:, 0] > 3.14159265)).nonzero()[0]],
                         '[simulation.loads]\ngravity = [0.0, 0.0, -9.81]\ndensity = 20.0\n'),
}


def held_mesh_design(name: str, directory: Path):
    """The design of the bundled mesh example ``name``, its case held and loaded (:data:`HELD_MESH`)."""
    import growshell as gs

    case = gs.load_example(name, directory)
    clamped, loads = HELD_MESH[name]
    text = Path(case.source).read_text() + (f'path = "compressible-start"\n[simulation.supports]\n'
                                            f'clamped = {clamped(gs.design(case).reference)}\n{loads}')
    Path(case.source).write_text(text)
    return gs.design(gs.load_case(case.source))


def run(name: str, degree: int, tolerance, overrides: dict, out: Path | None, mesh: bool = False) -> dict:
    import tempfile

    import growshell as gs

    if mesh:
        design = held_mesh_design(name, Path(tempfile.mkdtemp(prefix=f"{name}-")))
    else:
        design = gs.design(gs.load_example(name), grid=(41, 41))
    t0 = time.perf_counter()
    result = gs.compensate(design, degree=degree, tolerance=tolerance, **overrides)
    seconds = time.perf_counter() - t0
    if out is not None:
        result.save(out / name, force=True)
    err, s = result.summary["shape_error"], result.corrected.summary
    elements = [s["mesh"]["prisms"], s["mesh"]["layers"]] if mesh else s["mesh"]["elements"]
    return {"case": name, "degree": degree, "coefficients": result.basis.size,
            "elements": elements, "order": s["mesh"]["order"], "dofs": s["mesh"]["dofs"],
            "uncorrected_rms": err["uncorrected"]["rms"], "uncorrected_max": err["uncorrected"]["max"],
            "corrected_rms": err["corrected"]["rms"], "corrected_max": err["corrected"]["max"],
            "iterations": len(result.summary["history"]) - 1, "reached": result.reached,
            "reason": result.summary["reason"], "seconds": seconds,
            "uncorrected_seconds": result.summary["wall_time"]["uncorrected"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["sweet-melon-gravity", "trachea-pressure"])
    parser.add_argument("--mesh-cases", nargs="*", default=[], choices=sorted(HELD_MESH))
    parser.add_argument("--degree", type=int, default=3)
    parser.add_argument("--tolerance", type=float, default=None, help="default: the cases' shape_tolerance")
    parser.add_argument("--elements", nargs=3, type=int, default=None)
    parser.add_argument("--order", type=int, default=None)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("-v", action="store_true", help="log the phases and iterations to stderr")
    args = parser.parse_args()
    if args.v:
        import logging

        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
        logging.getLogger("growshell.fem.solver").setLevel(logging.WARNING)
    overrides = {k: v for k, v in (("elements", tuple(args.elements) if args.elements else None),
                                   ("order", args.order)) if v is not None}
    rows = []
    for name, mesh in [(n, False) for n in args.cases] + [(n, True) for n in args.mesh_cases]:
        row = run(name, args.degree, args.tolerance, overrides, args.out, mesh)
        print(json.dumps(row), flush=True)
        rows.append(row)
    print("\n| case | mesh (order) | dofs | coefficients | RMS before | RMS after | max after | iterations | time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        cells = (f"{r['elements'][0]} prisms x {r['elements'][1]}" if len(r['elements']) == 2
                 else "x".join(map(str, r['elements'])))
        print(f"| {r['case']} | {cells} ({r['order']}) | {r['dofs']} | "
              f"{r['coefficients']} | {r['uncorrected_rms']:.2e} | {r['corrected_rms']:.2e} | "
              f"{r['corrected_max']:.2e} | {r['iterations']} | {r['seconds']:.0f} s |")


if __name__ == "__main__":
    main()
