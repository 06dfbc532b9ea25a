"""``growshell design CASE.toml --out DIR [--grid N1 N2] [--no-figures] [--force]``."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from growshell.cli.options import add_output_args, check_output

log = logging.getLogger("growshell.cli.design")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file (see the README, 'Case file')")
    add_output_args(parser)
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="grid points in theta1 and theta2, domain edges included (default 101 101)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def save_design(result, out: Path, *, figures: bool, force: bool, protect: list) -> Path:
    """``result.save(out, figures=..., force=...)`` (contract 3; ``protect`` checked before the work)."""
    if hasattr(result, "save"):
        return result.save(out, figures=figures, force=force)
    # TODO(merge): Design.save comes with the growth helper's branch; then only the line above stays
    from growshell.io import atomic_output_dir
    from growshell.io.design_output import write_design

    with atomic_output_dir(out, command="design", force=force, protect=protect) as tmp:
        write_design(result, tmp, figures=figures)
    return out


def run(args: argparse.Namespace) -> int:
    from growshell import api

    start = time.perf_counter()
    protect = [args.case]
    out = check_output(args, command="design", protect=protect)
    case = api.load_case(args.case)
    result = api.design(case, grid=tuple(args.grid))
    log.info("%s: scheme %s, metric check residual %.2e (Z^0) %.2e (Z^1)", case.name,
             result.scheme, result.checks["metric"]["order0"], result.checks["metric"]["order1"])
    save_design(result, out, figures=not args.no_figures, force=args.force, protect=protect)
    log.info("%s: wrote %s in %.1f s", case.name, out, time.perf_counter() - start)
    return 0
