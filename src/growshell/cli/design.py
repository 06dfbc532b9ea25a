"""``growshell design CASE.toml --out DIR [--grid N1 N2] [--no-figures] [--force]``.

Exit status 0 when every self-check passed, 3 when one failed (the design is written and
``summary.json`` says which).
"""

from __future__ import annotations

import argparse
import logging
import time

from growshell.cli.options import add_output_args, check_output
from growshell.cli.verdict import report_verdict

log = logging.getLogger("growshell.cli.design")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file (see the README, 'Case file')")
    add_output_args(parser)
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="grid points in theta1 and theta2, domain edges included (default 101 101)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def run(args: argparse.Namespace) -> int:
    from growshell import api

    start = time.perf_counter()
    protect = [args.case]
    out = check_output(args, command="design", protect=protect)
    case = api.load_case(args.case)
    result = api.design(case, grid=tuple(args.grid))
    log.info("%s: scheme %s, metric check residual %.2e (Z^0) %.2e (Z^1)", case.name,
             result.scheme, result.checks["metric"]["order0"], result.checks["metric"]["order1"])
    api.save_design(result, out, figures=not args.no_figures, force=args.force, protect=protect)
    return report_verdict(case.name, result.passed, result.verdict,
                          f"wrote {out} in {time.perf_counter() - start:.1f} s")
