"""Options shared by the subcommands that write an output directory (the rules of :mod:`growshell.io.atomic`).

``--out DIR`` must name a directory of its own; an existing non-empty one is replaced only
when it is an earlier output of growshell holding nothing its marker does not list: of the
same command, or of another command with ``--force``. A directory holding a file growshell
did not write, the case file, the current directory or a parent of either is never removed,
with or without ``--force`` (:func:`growshell.io.atomic_output_dir`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

OUT_RULES = ("an existing one is replaced only when it is an earlier output of this command "
             "(of another command with --force) holding nothing growshell did not write; "
             "written completely or not at all")


def add_output_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help=f"output directory ({OUT_RULES})")
    parser.add_argument("--force", action="store_true",
                        help="also replace an earlier output of another growshell command (never "
                             "a directory holding a file growshell did not write, the case file or "
                             "the current directory)")


def check_output(args: argparse.Namespace, *, command: str, protect: list) -> Path:
    """``args.out``, refused at once (before the work) where :mod:`growshell.io.atomic` forbids writing it.

    Raises :class:`~growshell.io.OutputExistsError` naming ``--out``.
    """
    from growshell.io import OutputExistsError, check_output_dir

    try:
        check_output_dir(args.out, command=command, force=args.force, protect=protect)
    except OutputExistsError as error:
        raise OutputExistsError(f"--out {error.message}", forceable=error.forceable) from None
    return Path(args.out)


def add_design_args(parser: argparse.ArgumentParser,
                    design_help: str = "start from the output of 'growshell design' for this case") -> None:
    """``--design DIR`` (an earlier design of the case) and ``--grid N1 N2`` (the design grid
    when designing): the commands that simulate a design."""
    parser.add_argument("--design", type=Path, metavar="DIR", default=None, help=design_help)
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="design grid when designing (default 101 101)")


def add_memory_arg(parser: argparse.ArgumentParser) -> None:
    """``--max-memory SIZE``: the most memory the simulation may take (its estimate is refused above it)."""
    parser.add_argument("--max-memory", default=None, metavar="SIZE",
                        help="refuse the simulation when its estimated peak memory exceeds SIZE (6G, 6000M, "
                             "512MiB; default: the available memory, MemAvailable) or the available memory")


def max_memory(args: argparse.Namespace) -> dict:
    """The simulation setting of ``--max-memory`` (``{"max_memory": MiB}``, or nothing when not
    given); raises :class:`~growshell.errors.GrowshellError` naming ``--max-memory`` (one line)."""
    from growshell.settings import parse_size

    text = getattr(args, "max_memory", None)
    return {} if text is None else {"max_memory": parse_size(text, "--max-memory")}


def add_threads_arg(parser: argparse.ArgumentParser) -> None:
    """``--threads N``: the threads of the finite-element solver (one per MPI rank under mpirun)."""
    parser.add_argument("--threads", type=int, default=None, metavar="N",
                        help="threads of the finite-element solver (default 2; 1 per rank under mpirun). "
                             "On a machine shared with other jobs fewer threads than free cores avoid "
                             "NGSolve's busy-waiting threads slowing each other down")


def threads(args: argparse.Namespace) -> dict:
    """The simulation setting of ``--threads`` (``{"threads": N}``, or nothing when not given);
    raises :class:`~growshell.errors.GrowshellError` naming ``--threads`` (one line)."""
    from growshell.errors import GrowshellError

    value = getattr(args, "threads", None)
    if value is None:
        return {}
    if value < 1:
        raise GrowshellError(f"--threads: expected a positive integer, found {value}")
    return {"threads": int(value)}
