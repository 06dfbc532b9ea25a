"""``growshell examples [NAME ...] [--all] [--out DIR] [--force]``: the bundled example cases."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from growshell.api import bundled_examples, example_files
from growshell.errors import GrowshellError
from growshell.io.atomic import check_new_file, write_new_file
from growshell.mesh_examples import MESH_EXAMPLES

__all__ = ["add_args", "run", "bundled_examples"]


def _title(text: str) -> str:
    first = text.splitlines()[0] if text else ""
    return first.lstrip("# ").split(" (")[0]


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("names", nargs="*", metavar="NAME", help="examples to write out")
    parser.add_argument("--all", action="store_true", help="write out every example")
    parser.add_argument("--out", type=Path, default=Path("."), metavar="DIR",
                        help="directory for the written case files (default: current)")
    parser.add_argument("--force", action="store_true",
                        help="replace an earlier version of an example that growshell wrote there "
                             "(never a file growshell did not write or one edited since)")


def _titles() -> dict[str, str]:
    titles = {name: _title(text) for name, text in bundled_examples().items()}
    titles.update({name: title for name, (title, _) in MESH_EXAMPLES.items()})
    return dict(sorted(titles.items()))


def run(args: argparse.Namespace) -> int:
    titles = _titles()
    names = list(titles) if args.all else args.names
    if not names:
        width = max(len(n) for n in titles)
        for name, title in titles.items():
            print(f"{name:<{width}}  {title}")
        return 0
    unknown = [n for n in names if n not in titles]
    if unknown:
        raise GrowshellError(f"examples: unknown example {unknown[0]!r} (available: {', '.join(titles)})")
    targets = {args.out / file_name: text for name in names for file_name, text in example_files(name).items()}
    for path, text in targets.items():  # refuse before writing anything
        check_new_file(path, text, force=args.force, what="the bundled example")
    for path, text in targets.items():
        write_new_file(path, text, force=args.force)
        print(path, file=sys.stdout)  # the case file, then its meshes
    return 0
