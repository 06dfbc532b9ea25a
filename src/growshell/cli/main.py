"""``growshell`` entry point: argument parsing, logging and the one-line error contract.

Every :class:`~growshell.errors.GrowshellError` (bad case file, singular surface, shell
too thick, solver failure, ...) ends as one line on stderr and exit status 2; a traceback
only with ``--debug``.  Ctrl-C exits with status 130 and leaves no partial output.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from growshell import __version__
from growshell.errors import GrowshellError

#: subcommand -> (module, one-line help)
SUBCOMMANDS = {
    "design": ("growshell.cli.design", "compute and check the stress-free growth tensor of a case"),
    "simulate": ("growshell.cli.simulate", "verify a design by a nonlinear FE simulation of the growth (needs growshell[fem])"),
    "examples": ("growshell.cli.examples", "list the bundled example cases or write them out"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="growshell",
        description="Shape-programming of thin hyperelastic shells through differential growth.",
    )
    parser.add_argument("--version", action="version", version=f"growshell {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    parser.add_argument("-q", "--quiet", action="store_true", help="only warnings and errors")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="also log every load step and Newton solve (DEBUG)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_text) in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        sp.set_defaults(_module=module)
        try:
            importlib.import_module(module).add_args(sp)
        except ModuleNotFoundError as error:  # an optional subcommand not installed
            sp.set_defaults(_missing=str(error))
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING if args.quiet else logging.INFO,
        format="growshell: %(message)s",
        stream=sys.stderr,
        force=True,
    )
    if args.verbose and not args.quiet:
        logging.getLogger("growshell").setLevel(logging.DEBUG)
    try:
        if getattr(args, "_missing", None):
            raise GrowshellError(f"{args.command}: unavailable ({args._missing})")
        return int(importlib.import_module(args._module).run(args) or 0)
    except GrowshellError as error:
        if args.debug:
            raise
        print(f"growshell: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("growshell: interrupted; no output written", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
