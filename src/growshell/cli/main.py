"""``growshell`` entry point: argument parsing, logging and the one error boundary.

Exit status: 0 success (the result passed its own verdict); 3 a result that failed its verdict
(a design's self-check, a simulation's shape error or convergence, compensate's tolerance: the
outputs are written and say so); 2 an error caused by the user's data or flags, reported as
one line ``growshell: error: <case file>: <field>: <problem>`` on stderr with no output
directory left behind; 1 a bug in growshell (one line, or the traceback with ``--debug``);
130 Ctrl-C (no output left behind).  ``--debug`` shows the traceback of any error.

Under ``mpirun -np N`` (:mod:`growshell.fem.parallel`) every rank runs the command; rank 0 alone
logs, shows the progress and prints the last line, the others are silent.  An error on any rank
is one line (rank 0's, or the failing rank's, ``growshell: error: rank K: ...``) and ends every
rank with its exit status (``MPI_Abort``: the ranks still computing cannot finish alone).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import time
import traceback
import warnings

from growshell import __version__
from growshell.errors import GrowshellError, with_source

#: subcommand -> (module, one-line help)
SUBCOMMANDS = {
    "design": ("growshell.cli.design", "compute and check the stress-free growth tensor of a case"),
    "simulate": ("growshell.cli.simulate", "verify a design by a nonlinear FE simulation of the growth (needs growshell[fem])"),
    "compensate": ("growshell.cli.compensate", "correct the growth of a held, loaded shell until it takes the target shape (needs growshell[fem])"),
    "fabricate": ("growshell.cli.fabricate", "take a design to a layered program within a material's bounds, with "
                                             "print paths, verified by simulation (needs growshell[fem])"),
    "examples": ("growshell.cli.examples", "list the bundled example cases or write them out"),
    "demo": ("growshell.cli.demo", "the main job on a bundled example in one output directory: its case file, "
                                   "its design and the simulation of its growth (needs growshell[fem])"),
}

#: exit statuses
EXIT_USER_ERROR = 2
EXIT_BUG = 1
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="growshell",
        description="Shape-programming of thin hyperelastic shells through differential growth.",
    )
    parser.add_argument("--version", action="version", version=f"growshell {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    parser.add_argument("-q", "--quiet", action="store_true", help="only warnings and errors, no progress")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="also log every load step and Newton iteration (DEBUG)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_text) in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        sp.set_defaults(_module=module)
        importlib.import_module(module).add_args(sp)
    return parser


def _numeric_failures() -> tuple[type[BaseException], ...]:
    """Exceptions that, raised while a case is processed, mean its numbers broke a computation
    (MemoryError: a grid or mesh too large for the machine)."""
    import numpy as np

    return (FloatingPointError, ZeroDivisionError, OverflowError, np.linalg.LinAlgError, MemoryError)


def one_line(message: str) -> str:
    """``message`` on one line: its non-blank lines joined by ``"; "``."""
    return "; ".join(line.strip() for line in str(message).splitlines() if line.strip())


def user_error_message(error: BaseException, case: str | None) -> str | None:
    """The one-line message of an error caused by the user's data, or None for a bug.

    A :class:`GrowshellError` is the user's; so is a numeric failure
    (:func:`_numeric_failures`) escaping from the processing of a case, the last-resort net
    for singular or overflowing input that no validator caught.  Anything else is a bug.
    """
    if isinstance(error, GrowshellError):
        message = error.command_line_message()
    elif case is not None and isinstance(error, _numeric_failures()):
        message = (f"the computation broke down on this case's data ({type(error).__name__}: {error}); "
                   "check the formulas and the domain for singular or huge values")
    else:
        return None
    return with_source(one_line(message), case)


#: The commands that run under ``mpirun -np N`` with N > 1 (the others are refused in one line).
DISTRIBUTED_COMMANDS = ("simulate",)

#: Seconds a failing rank other than 0 waits before it reports and aborts: an error every rank
#: meets (the case file, the design) is then rank 0's one line.
RANK_ERROR_DELAY = 2.0


def configure_logging(args: argparse.Namespace, root: bool = True) -> None:
    """Log lines on stderr (``-q``: warnings and errors; ``-v``: DEBUG); none on an MPI rank
    other than 0 (``root`` False)."""
    logging.basicConfig(
        level=(logging.WARNING if args.quiet else logging.INFO) if root else logging.CRITICAL + 1,
        format="growshell: %(message)s",
        stream=sys.stderr,
        force=True,
    )
    if args.verbose and not args.quiet and root:
        logging.getLogger("growshell").setLevel(logging.DEBUG)


def _log_python_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Python warnings (NumPy's ``RuntimeWarning: invalid value``, ...) are details: DEBUG log records."""
    logging.getLogger("growshell.cli").debug("%s:%s: %s: %s", filename, lineno, category.__name__, message)


def _rank() -> tuple[int, int]:
    """``(rank, ranks)`` of this process (``(0, 1)``: one process; see :mod:`growshell.fem.parallel`)."""
    from growshell.fem import parallel

    return parallel.rank(), parallel.ranks()


def _report_error(line: str, status: int, rank: int, ranks: int) -> int:
    """Print ``line`` (the error's one line) and return ``status``; distributed, rank 0 prints it
    as it is and a failing rank K > 0, after :data:`RANK_ERROR_DELAY` (rank 0 failing too aborts
    first), with ``rank K: `` in it, and every rank ends with ``status`` (MPI_Abort)."""
    if ranks > 1 and rank > 0:
        time.sleep(RANK_ERROR_DELAY)
        line = line.replace("growshell: error: ", f"growshell: error: rank {rank}: ", 1)
    print(line, file=sys.stderr, flush=True)
    if ranks > 1:
        from growshell.fem.parallel import world

        world().Abort(status)
    return status


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    args = build_parser().parse_args(argv)
    try:
        rank, ranks = _rank()
    except GrowshellError as error:   # mpirun, but no mpi4py
        configure_logging(args)
        print(f"growshell: error: {one_line(error)}", file=sys.stderr)
        return EXIT_USER_ERROR
    configure_logging(args, root=rank == 0)
    command = args._module.rsplit(".", 1)[-1]
    if ranks > 1 and command not in DISTRIBUTED_COMMANDS:   # every rank would write the same files
        return _report_error(f"growshell: error: growshell {command} under MPI ({ranks} ranks): only "
                             f"{', '.join(DISTRIBUTED_COMMANDS)} run(s) distributed; run {command} on one process "
                             f"(without mpirun)", EXIT_USER_ERROR, rank, ranks)
    case = getattr(args, "case", None)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _log_python_warning
            return int(importlib.import_module(args._module).run(args) or 0)
    except KeyboardInterrupt:
        if rank == 0:
            print("growshell: interrupted; no output written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as error:
        if args.debug and ranks > 1:   # the traceback, then every rank ends
            traceback.print_exc()
            return _report_error(f"growshell: internal error: {type(error).__name__}: {one_line(error)}", EXIT_BUG,
                                 rank, ranks)
        if args.debug:
            raise
        message = user_error_message(error, case)
        if message is not None:
            return _report_error(f"growshell: error: {message}", EXIT_USER_ERROR, rank, ranks)
        return _report_error(f"growshell: internal error: {type(error).__name__}: {one_line(error)} "
                             "(a bug in growshell; --debug shows the traceback)", EXIT_BUG, rank, ranks)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
