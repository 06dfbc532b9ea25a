"""``growshell demo [EXAMPLE] --out DIR [--grid N1 N2] [--max-memory SIZE] [--no-progress] [--force]``: the main job in one command.

Writes a bundled example's case file (default ``sweet-melon``; a mesh case's meshes beside it),
designs its growth tensor and verifies the design by simulating the growth, all into one new
output directory:

- ``DIR/EXAMPLE.toml`` (and a mesh case's mesh files): the case file, as ``growshell examples`` writes it;
- ``DIR/design/``: what ``growshell design`` writes;
- ``DIR/fem/``: what ``growshell simulate --design DIR/design`` writes (missing when the design
  failed its own checks: nothing is simulated then).

``DIR`` follows the rules of every output directory (:mod:`growshell.cli.options`): written
completely or not at all, replacing only an earlier ``demo`` output. Progress is reported as by
``simulate``; the last line is the simulation's verdict. Exit status 0 when the simulation passed
its verdict, 3 when it or the design failed (the outputs are written and say so).
"""

from __future__ import annotations

import argparse
import logging
import time

from growshell.cli.options import add_memory_arg, add_output_args, check_output, max_memory
from growshell.cli.progress import shown_progress
from growshell.cli.verdict import report_verdict

log = logging.getLogger("growshell.cli.demo")

#: The example ``growshell demo`` runs when none is named.
DEFAULT_EXAMPLE = "sweet-melon"


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("example", nargs="?", default=DEFAULT_EXAMPLE, metavar="EXAMPLE",
                        help=f"a bundled example, as 'growshell examples' lists them (default {DEFAULT_EXAMPLE})")
    add_output_args(parser)
    add_memory_arg(parser)
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="design grid (default 101 101)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar or progress lines (warnings and the result still shown)")


def run(args: argparse.Namespace) -> int:
    from growshell import api
    from growshell.case import parse_case
    from growshell.errors import GrowshellError
    from growshell.io import atomic_output_dir

    start = time.perf_counter()
    memory = max_memory(args)  # a bad --max-memory is refused before any work
    out = check_output(args, command="demo", protect=[])
    try:
        files = api.example_files(args.example)
    except GrowshellError as error:
        raise GrowshellError(f"demo: {error}") from None
    api.require_fem()  # refused before any work: the demo ends in a simulation
    case_file = f"{args.example}.toml"
    with atomic_output_dir(out, command="demo", force=args.force) as tmp:
        for file_name, text in files.items():
            (tmp / file_name).write_text(text, encoding="utf-8")
        # messages name the case file where it will be; a mesh case reads its meshes from tmp
        case = parse_case(files[case_file], source=str(out / case_file), base=str(tmp))
        design = api.design(case, grid=tuple(args.grid))
        api.save_design(design, tmp / "design")
        log.info("%s: design %s", case.name, design.verdict)
        if not design.passed:  # nothing to verify: the design itself is wrong
            passed, verdict, written = False, f"design {design.verdict}", "case file and design/; not simulated"
        else:
            # the design as written, read back: fem/ is what 'simulate --design DIR/design' makes of it
            design = api.read_design(tmp / "design", case=case)
            with shown_progress(case.name, args) as progress:
                sim = api.simulate(design, progress=progress, **memory)
            sim.save(tmp / "fem")
            passed, verdict, written = sim.passed, sim.verdict, "case file, design/, fem/"
    return report_verdict(case.name, passed, verdict,
                          f"wrote {out} ({written}) in {time.perf_counter() - start:.1f} s")
