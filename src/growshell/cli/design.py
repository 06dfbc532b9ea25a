"""``growshell design CASE.toml --out DIR [--grid N1 N2]``."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

log = logging.getLogger("growshell.cli.design")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file (see the README, 'Case file')")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="output directory, written when the run succeeds; an existing one only if it "
                             "is an earlier 'growshell design' output (or with --force)")
    parser.add_argument("--force", action="store_true",
                        help="replace an existing output directory that growshell did not write "
                             "(never one holding the case file or the current directory)")
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="grid points in theta1 and theta2, domain edges included (default 101 101)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def run(args: argparse.Namespace) -> int:
    from growshell.case import load_case
    from growshell.growth.design import design
    from growshell.io import atomic_output_dir, check_output_dir
    from growshell.io.design_output import write_design

    start = time.perf_counter()
    check_output_dir(args.out, command="design", force=args.force, protect=[args.case])
    case = load_case(args.case)
    result = design(case, grid=tuple(args.grid))
    log.info("%s: scheme %s, metric check residual %.2e (Z^0) %.2e (Z^1)", case.name,
             result.scheme, result.checks["metric"]["order0"], result.checks["metric"]["order1"])
    with atomic_output_dir(args.out, command="design", force=args.force, protect=[args.case]) as tmp:
        write_design(result, tmp, figures=not args.no_figures)
    log.info("%s: wrote %s in %.1f s", case.name, args.out, time.perf_counter() - start)
    return 0
