"""``growshell compensate CASE.toml --out DIR [--design DIR] [--grid N1 N2] [--degree N]
[--tolerance X] [--iterations N] [--max-memory SIZE] [--no-progress] [--force]``.

Designs the stress-free growth of the case (or reuses an earlier ``growshell design``),
simulates the shell held and loaded as its ``[simulation.supports]`` and
``[simulation.loads]`` say, and corrects the growth until the loaded shell takes the target
shape (:func:`growshell.api.compensate`).  ``--out`` receives the corrected design's files
(as ``design`` writes them), the simulation's (as ``simulate``: ``deformed_base.csv``,
``simulation.json``, ...), ``compensation.json`` and ``compensation.png``.  Exit status 0
when the tolerance was reached, 3 when the best correction found misses it (the files are
written and say so).
"""

from __future__ import annotations

import argparse
import logging
import time

from growshell.cli.options import add_design_args, add_memory_arg, add_output_args, check_output, max_memory
from growshell.cli.progress import shown_progress
from growshell.cli.verdict import EXIT_FAILED, report_verdict

log = logging.getLogger("growshell.cli.compensate")

#: Exit status when the correction does not reach its tolerance.
EXIT_NOT_REACHED = EXIT_FAILED


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text}")
    return value


def _count(lo: int, hi: int):
    def parse(text: str) -> int:
        value = int(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer in {lo}..{hi}, found {text}")
        return value
    return parse


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file with [simulation.supports] and [simulation.loads]")
    add_output_args(parser)
    add_memory_arg(parser)
    add_design_args(parser)
    parser.add_argument("--degree", type=_count(0, 8), default=3,
                        help="largest degree per direction of the correction fields (default 3)")
    parser.add_argument("--tolerance", type=_positive_float, default=None,
                        help="stop at this RMS shape error, of the bbox diagonal (default: the case's "
                             "simulation.shape_tolerance, 5e-4)")
    parser.add_argument("--iterations", type=_count(1, 100), default=8,
                        help="largest number of Gauss-Newton iterations (default 8)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")


def run(args: argparse.Namespace) -> int:
    from growshell import api

    start = time.perf_counter()
    memory = max_memory(args)  # a bad --max-memory is refused before any work
    protect = [args.case] + ([args.design] if args.design is not None else [])
    out = check_output(args, command="compensate", protect=protect)
    case = api.load_case(args.case)
    api.require_fem()
    design = (api.read_design(args.design, case=case) if args.design is not None
              else api.design(case, grid=tuple(args.grid)))
    if not design.passed:  # nothing to correct: the design itself is wrong
        return report_verdict(case.name, False, f"design {design.verdict}", "not simulated; nothing written")
    with shown_progress(case.name, args) as progress:
        result = api.compensate(design, degree=args.degree, tolerance=args.tolerance,
                                max_iterations=args.iterations, progress=progress, **memory)
    result.save(out, force=args.force, protect=protect)
    err, tol = result.summary["shape_error"], result.summary["tolerance"]
    rms = err["corrected"]["rms"]
    verdict = (f"{'PASSED' if result.reached else 'FAILED'}: corrected shape error RMS {rms:.2e} "
               f"{'<=' if rms <= tol else '>'} tolerance {tol:.0e} (uncorrected {err['uncorrected']['rms']:.2e}; "
               f"{result.summary['reason']})")
    return report_verdict(case.name, result.reached, verdict, f"wrote {out} in {time.perf_counter() - start:.1f} s")
