"""Growth compensation of the bundled held, loaded cases: shape error before and after.

    python benchmarks/compensate.py [--cases sweet-melon-gravity trachea-pressure] [--degree 3]
                                    [--mesh-cases sweet-melon-mesh] [--tolerance X]
                                    [--elements N1 N2 N3 --order P] [--out DIR] [-v]

Each case is designed on a 41 x 41 grid, simulated held and loaded (its case file's settings,
2 threads) and its growth corrected (``growshell.compensate``).  ``--mesh-cases`` (default
none) runs mesh examples at ``--mesh-points`` vertices per direction, held and loaded as
:data:`HELD_MESH` says (the sweet melon as a mesh: its seam clamped, its weight as in
``sweet-melon-gravity``).  One line per case, then a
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

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))


def _seam(theta):
    """The vertices on the edges theta1 = 0 and theta1 = pi (the melon's seam)."""
    return [int(v) for v in ((theta[:, 0] < 1e-9) | (theta[:, 0] > np.pi - 1e-9)).nonzero()[0]]


#: The mesh examples held and loaded: their files at ``points`` per direction, the vertices
#: clamped (of the parameter points) and the loads table.
HELD_MESH = {
    "sweet-melon-mesh": ("sweet_melon_mesh", _seam, '[simulation.loads]\ngravity = [0.0, 0.0, -9.81]\ndensity = 20.0\n'),
}


def held_mesh_design(name: str, directory: Path, points: int):
    """The design of the mesh example ``name`` at ``points`` x ``points`` vertices, its case held
    and loaded as :data:`HELD_MESH` says (path ``compressible-start``, like ``sweet-melon-gravity``)."""
    import growshell as gs
    from growshell import mesh_examples
    from growshell.mesh_examples import parameter_mesh

    maker, clamped, loads = HELD_MESH[name]
    files = getattr(mesh_examples, maker)((points, points))
    for file_name, text in files.items():
        (directory / file_name).write_text(text)
    theta, _ = parameter_mesh(((0.0, np.pi), (0.0, 4.0)), (points, points))
    case = directory / f"{name}.toml"
    case.write_text(case.read_text() + f'path = "compressible-start"\n[simulation.supports]\n'
                                       f'clamped = {clamped(theta)}\n{loads}')
    return gs.design(gs.load_case(case))


def run(name: str, degree: int, tolerance, overrides: dict, out: Path | None, mesh_points: int | None = None) -> dict:
    import tempfile

    import growshell as gs

    mesh = mesh_points is not None
    if mesh:
        design = held_mesh_design(name, Path(tempfile.mkdtemp(prefix=f"{name}-")), mesh_points)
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
    parser.add_argument("--cases", nargs="*", default=["sweet-melon-gravity", "trachea-pressure"])
    parser.add_argument("--mesh-cases", nargs="*", default=[], choices=sorted(HELD_MESH))
    parser.add_argument("--mesh-points", type=int, default=17, help="mesh vertices per direction (default 17)")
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
    for name, points in [(n, None) for n in args.cases] + [(n, args.mesh_points) for n in args.mesh_cases]:
        row = run(name, args.degree, args.tolerance, overrides, args.out, points)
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
