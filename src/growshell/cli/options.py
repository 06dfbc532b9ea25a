"""Options shared by the subcommands that write an output directory (contract 1).

``--out DIR`` must name a directory of its own; an existing non-empty one is refused
unless it is an earlier output of the same command or ``--force`` is given, and even with
``--force`` a directory holding the case file, the current directory or a parent of
either is never removed (:func:`growshell.io.atomic_output_dir`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from growshell.errors import GrowshellError

OUT_RULES = ("refused if it exists and is not empty, unless it is an earlier output of this "
             "command or --force is given; written completely or not at all")


def add_output_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help=f"output directory ({OUT_RULES})")
    parser.add_argument("--force", action="store_true",
                        help="replace an existing output directory (never one holding the case file "
                             "or the current directory)")


def output_directory(value: Path) -> Path:
    """The ``--out`` value, checked to name a directory of its own (not ``.``, ``..``, ``/``)."""
    if Path(value).name in ("", ".", ".."):
        raise GrowshellError(f"--out {value}: names no directory of its own; "
                             "give a new directory, e.g. --out runs/NAME")
    return Path(value)
