"""``growshell fabricate CASE.toml --out DIR [--design DIR] [--grid N1 N2] [--no-ideal] [--no-optimise]
[--max-memory SIZE] [--no-progress] [--force]``.

Designs the stress-free growth of the case (or reuses an earlier ``growshell design``), projects
it on the layered program of the case's ``[fabrication]`` table, traces each layer's print
paths, simulates the program and improves it within the bounds (``optimise``, unless
``--no-optimise``; :func:`growshell.api.fabricate`).  ``--out`` receives
``layers.csv``, ``layer_K.path`` (+ ``.svg`` for a flat reference), ``fabrication.json``,
``fabrication.png``, ``verification/`` (the program's simulation, as ``simulate`` writes it) and
``ideal/`` (the design's); ``verification/`` and ``layers.csv`` are the optimised program's.  Exit status 0 when the program's shape error is within the case's
``shape_tolerance``, 3 when not (the files are written and say so), 2 for bad input.
"""

from __future__ import annotations

import argparse
import time

from growshell.cli.options import add_design_args, add_memory_arg, add_output_args, check_output, max_memory
from growshell.cli.progress import shown_progress
from growshell.cli.verdict import report_verdict


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file with a [fabrication] table")
    add_output_args(parser)
    add_memory_arg(parser)
    add_design_args(parser)
    parser.add_argument("--no-ideal", action="store_true",
                        help="do not simulate the ideal design (its shape error is then not compared)")
    parser.add_argument("--no-optimise", action="store_true",
                        help="verify the projected program as it is (the table's optimise = false)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")


def run(args: argparse.Namespace) -> int:
    from growshell import api
    from growshell.fabrication.settings import settings_of_case

    start = time.perf_counter()
    memory = max_memory(args)
    protect = [args.case] + ([args.design] if args.design is not None else [])
    out = check_output(args, command="fabricate", protect=protect)
    case = api.load_case(args.case)
    settings_of_case(case)       # a bad [fabrication] is refused before any work
    api.require_fem()
    design = (api.read_design(args.design, case=case) if args.design is not None
              else api.design(case, grid=tuple(args.grid)))
    if not design.passed:
        return report_verdict(case.name, False, f"design {design.verdict}", "not fabricated; nothing written")
    with shown_progress(case.name, args) as progress:
        result = api.fabricate(design, ideal=not args.no_ideal, progress=progress, simulation=memory,
                               optimise=False if args.no_optimise else None)
    result.save(out, force=args.force, protect=protect)
    return report_verdict(case.name, result.passed, result.verdict,
                          f"wrote {out} in {time.perf_counter() - start:.1f} s")
