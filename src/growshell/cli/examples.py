"""``growshell examples [NAME ...] [--all] [--out DIR] [--force]``: the bundled example cases."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from growshell.api import bundled_examples
from growshell.errors import GrowshellError
from growshell.io.atomic import check_new_file, write_new_file

__all__ = ["add_args", "run", "bundled_examples"]


def _title(text: str) -> str:
    first = text.splitlines()[0] if text else ""
    return first.lstrip("# ").split(" (")[0]


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("names", nargs="*", metavar="NAME", help="examples to write out")
    parser.add_argument("--all", action="store_true", help="write out every example")
    parser.add_argument("--out", type=Path, default=Path("."), metavar="DIR",
                        help="directory for the written case files (default: current)")
    parser.add_argument("--force", action="store_true", help="overwrite existing case files of the same names")


def run(args: argparse.Namespace) -> int:
    examples = bundled_examples()
    names = list(examples) if args.all else args.names
    if not names:
        width = max(len(n) for n in examples)
        for name, text in examples.items():
            print(f"{name:<{width}}  {_title(text)}")
        return 0
    unknown = [n for n in names if n not in examples]
    if unknown:
        raise GrowshellError(f"examples: unknown example {unknown[0]!r} (available: {', '.join(examples)})")
    targets = {name: args.out / f"{name}.toml" for name in names}
    for name, path in targets.items():  # refuse before writing anything
        check_new_file(path, examples[name], force=args.force, what="the bundled example")
    for name, path in targets.items():
        write_new_file(path, examples[name], force=args.force)
        print(path, file=sys.stdout)
    return 0
