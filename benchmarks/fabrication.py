"""Layered programs of issue 25: ideal and projected shape errors side by side, with times.

    python benchmarks/fabrication.py [--points 12] [--melon-grid 41 41] [--only plate-cap plate-saddle sweet-melon]

1. plate -> spherical cap and plate -> saddle (the bundled mesh examples, ``--points`` per side)
   as (a) an isotropic bilayer with stretch in [1.0, 1.2] and (b) a 10-layer orthotropic
   program with the Shrink-Morph bounds (0.58 .. 1.0 along the print direction, 1.0 .. 1.08
   across);
2. cylinder -> sweet melon (the formula example) with a 4-layer isotropic program in [1.0, 1.2].

Every program is the projection (``projection = "moments"``); the improvement by the compensate
machinery is not implemented, so there is no "optimised" column.  The table says where the
bounds bind (the largest fraction of points of a layer at a bound).  Run on an idle machine
(``uptime``) for the timings; the defaults are small meshes (minutes, not hours).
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


def row(label: str, program: str, design, keys: dict, ideal_error) -> float | None:
    t0 = time.perf_counter()
    fab = gs.fabricate(design, ideal=ideal_error is None, **keys)
    seconds = time.perf_counter() - t0
    errors = fab.summary["shape_error"]
    ideal = errors["ideal"]["rms"] if errors["ideal"] else ideal_error
    bind = max(b["any"] for b in fab.program.binding)
    print(f"| {label} | {program} | {ideal:.2e} | {errors['program']['rms']:.2e} | {100 * bind:.0f} % | "
          f"{seconds:.0f} s |", flush=True)
    return ideal


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=12, help="mesh points per side of the plates (default 12)")
    parser.add_argument("--melon-grid", type=int, nargs=2, default=(41, 41), help="design grid of the melon")
    parser.add_argument("--only", nargs="*", default=["plate-cap", "plate-saddle", "sweet-melon"])
    args = parser.parse_args(argv)
    print(f"load: {os.getloadavg()[0]:.2f}")
    print("| case | program | ideal RMS | projected RMS | bounds bind | time |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in [n for n in args.only if n != "sweet-melon"]:
            folder = Path(tmp) / name
            folder.mkdir()
            design = gs.design(mesh_case(name, args.points, folder))
            ideal = None
            for program, keys in PROGRAMS.items():
                ideal = row(f"{name} ({design.reference.n_faces} faces)", program, design, keys, ideal)
        if "sweet-melon" in args.only:
            design = gs.design(gs.load_example("sweet-melon"), grid=tuple(args.melon_grid))
            for program, keys in MELON_PROGRAM.items():
                row("sweet-melon", program, design, keys, None)


if __name__ == "__main__":
    main()
