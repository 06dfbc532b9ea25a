"""``growshell simulate CASE.toml --out DIR [--design DIR] [--grid N1 N2] [--no-progress] [--force]``.

Designs the growth tensor of the case (or reuses the output of an earlier
``growshell design`` run), simulates the growth with NGSolve and writes
``deformed_base.csv``, ``simulation.json``, ``growth.pvd`` (+ ``.vtu``) and PNG figures
into ``--out`` (completely or not at all).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from growshell.cli.options import add_output_args, check_output
from growshell.cli.progress import progress_renderer

log = logging.getLogger("growshell.cli.simulate")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file (TOML); its [simulation] table applies")
    add_output_args(parser)
    parser.add_argument("--design", type=Path, metavar="DIR", default=None,
                        help="reuse the output of 'growshell design' for this case instead of designing again")
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="design grid when designing (default 101 101)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar or progress lines (warnings and the result still shown)")


def run(args: argparse.Namespace) -> int:
    from growshell import api

    start = time.perf_counter()
    protect = [args.case] + ([args.design] if args.design is not None else [])
    out = check_output(args, command="simulate", protect=protect)
    case = api.load_case(args.case)
    api.require_fem()
    if args.design is not None:
        design = api.read_design(args.design, case=case)  # the design of this case, its settings
        log.info("%s: growth from %s", case.name, args.design)
    else:
        design = api.design(case, grid=tuple(args.grid))
    progress = progress_renderer(case.name, enabled=not (args.no_progress or args.quiet), stream=sys.stderr)
    try:
        sim = api.simulate(design, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    sim.save(out, force=args.force, protect=protect)
    log.info("%s: shape error RMS %.2e (of the bounding-box diagonal); wrote %s in %.1f s", case.name,
             sim.shape_error.rms, out, time.perf_counter() - start)
    return 0
