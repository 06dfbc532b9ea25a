"""Layered programs of issue 25: ideal, projected and optimised shape errors side by side, with times.

    python benchmarks/fabrication.py [--points 12] [--melon-grid 41 41] [--only plate-cap plate-saddle sweet-melon]

1. plate -> spherical cap and plate -> saddle (the bundled mesh examples, ``--points`` per side)
   as (a) an isotropic bilayer with stretch in [1.0, 1.2] and (b) a 10-layer orthotropic
   program with the Shrink-Morph bounds (0.58 .. 1.0 along the print direction, 1.0 .. 1.08
   across);
2. cylinder -> sweet melon (the formula example) with a 4-layer isotropic program in [1.0, 1.2].

Every program is the projection (``projection = "moments"``), then optimised within its bounds
(:mod:`growshell.fabrication.optimise`: Levenberg-Marquardt on the FE equilibrium, ``--iterations``
at most, correction fields of ``--degree``).  The table says where the bounds bind (the largest
fraction of points of a layer at a bound, projected -> optimised), the iterations and why the
loop stopped, and the times (the projected program's simulation, the optimisation) with the load
average beside them.  Run on an idle machine (``uptime``) for the timings; the defaults are
small meshes (minutes, not hours).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))

import growshell as gs  # noqa: E402
from growshell.mesh_examples import plate_cap, plate_saddle  # noqa: E402

PROGRAMS = {
    "isotropic bilayer [1, 1.2]": dict(layers=2, growth="isotropic", stretch=(1.0, 1.2)),
    "10 layers, Shrink-Morph bounds": dict(layers=10, growth="orthotropic", stretch_along=(0.58, 1.0),
                                           stretch_across=(1.0, 1.08)),
}
MELON_PROGRAM = {"4 isotropic layers [1, 1.2]": dict(layers=4, growth="isotropic", stretch=(1.0, 1.2))}


def mesh_case(name: str, points: int, folder: Path):
    files = {"plate-cap": plate_cap, "plate-saddle": plate_saddle}[name](points=points)
    for file_name, text in files.items():
        (folder / file_name).write_text(text)
    return gs.load_case(folder / f"{name}.toml")


def row(label: str, program: str, design, keys: dict, ideal_error, options) -> float | None:
    t0 = time.perf_counter()
    fab = gs.fabricate(design, ideal=ideal_error is None, max_iterations=options.iterations, degree=options.degree,
                       **keys)
    seconds = time.perf_counter() - t0
    errors, timings = fab.summary["shape_error"], fab.summary["timings"]
    ideal = errors["ideal"]["rms"] if errors["ideal"] else ideal_error
    before = max(b["any"] for b in fab.projected.binding)
    after = max(b["any"] for b in fab.program.binding)
    done = fab.summary["optimisation"]
    optimised = f"{errors['optimised']['rms']:.2e}" if errors["optimised"] else "-"
    print(f"| {label} | {program} | {ideal:.2e} | {errors['program']['rms']:.2e} | {optimised} | "
          f"{fab.summary['iterations']} | {100 * before:.0f} % -> {100 * after:.0f} % | "
          f"{timings['program_simulation']:.0f} s + {timings.get('optimisation', 0.0):.0f} s "
          f"({seconds:.0f} s in all) | {os.getloadavg()[0]:.1f} |", flush=True)
    print(f"  stopped: {done.get('reason')}", flush=True)
    return ideal


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=12, help="mesh points per side of the plates (default 12)")
    parser.add_argument("--melon-grid", type=int, nargs=2, default=(41, 41), help="design grid of the melon")
    parser.add_argument("--only", nargs="*", default=["plate-cap", "plate-saddle", "sweet-melon"])
    parser.add_argument("--programs", nargs="*", type=int, help="only these programs (0: bilayer, 1: 10 layers)")
    parser.add_argument("--iterations", type=int, default=8, help="most Levenberg-Marquardt iterations (default 8)")
    parser.add_argument("--degree", type=int, default=2, help="degree of the correction fields (default 2)")
    parser.add_argument("--no-ideal", action="store_true", help="do not simulate the ideal designs (nan)")
    args = parser.parse_args(argv)
    print(f"load: {os.getloadavg()[0]:.2f}")
    print("| case | program | ideal RMS | projected RMS | optimised RMS | iterations | bounds bind | "
          "time (projected + optimisation) | load |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in [n for n in args.only if n != "sweet-melon"]:
            folder = Path(tmp) / name
            folder.mkdir()
            design = gs.design(mesh_case(name, args.points, folder))
            ideal = float("nan") if args.no_ideal else None
            for k, (program, keys) in enumerate(PROGRAMS.items()):
                if args.programs is None or k in args.programs:
                    ideal = row(f"{name} ({design.reference.n_faces} faces)", program, design, keys, ideal, args)
        if "sweet-melon" in args.only:
            design = gs.design(gs.load_example("sweet-melon"), grid=tuple(args.melon_grid))
            for program, keys in MELON_PROGRAM.items():
                row("sweet-melon", program, design, keys, float("nan") if args.no_ideal else None, args)


if __name__ == "__main__":
    main()
