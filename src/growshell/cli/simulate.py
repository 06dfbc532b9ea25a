"""``growshell simulate CASE.toml --out DIR [--design DIR] [--grid N1 N2] [--max-memory SIZE] [--threads N] [--no-progress] [--force]``.

Designs the growth tensor of the case (or reuses the output of an earlier
``growshell design`` run), simulates the growth with NGSolve and writes
``deformed_base.csv``, ``simulation.json``, ``growth.pvd`` (+ ``.vtu``) and PNG figures
into ``--out`` (completely or not at all).  Exit status 0 when the simulation passed its
verdict (converged, shape error within the tolerance), 3 when it did not (the outputs are
written and say so) or when the design failed a self-check (nothing simulated or written).
"""

from __future__ import annotations

import argparse
import logging
import time

from growshell.cli.options import (add_design_args, add_memory_arg, add_output_args, add_threads_arg, check_output,
                                   max_memory, threads)
from growshell.cli.progress import shown_progress
from growshell.cli.verdict import report_verdict

log = logging.getLogger("growshell.cli.simulate")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file (TOML); its [simulation] table applies")
    add_output_args(parser)
    add_memory_arg(parser)
    add_threads_arg(parser)
    add_design_args(parser, "reuse the output of 'growshell design' for this case instead of designing again")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar or progress lines (warnings and the result still shown)")


def run(args: argparse.Namespace) -> int:
    from growshell import api

    start = time.perf_counter()
    overrides = {**max_memory(args), **threads(args)}  # a bad --max-memory or --threads is refused before any work
    protect = [args.case] + ([args.design] if args.design is not None else [])
    out = check_output(args, command="simulate", protect=protect)
    case = api.load_case(args.case)
    api.require_fem()
    if args.design is not None:
        design = api.read_design(args.design, case=case)  # the design of this case, its settings
        log.info("%s: growth from %s", case.name, args.design)
    else:
        design = api.design(case, grid=tuple(args.grid))
    if not design.passed:  # nothing to verify: the design itself is wrong
        return report_verdict(case.name, False, f"design {design.verdict}", "not simulated; nothing written")
    with shown_progress(case.name, args) as progress:
        sim = api.simulate(design, progress=progress, **overrides)
    sim.save(out, force=args.force, protect=protect)
    return report_verdict(case.name, sim.passed, sim.verdict, f"wrote {out} in {time.perf_counter() - start:.1f} s")
