"""``growshell examples [NAME ...] [--all] [--out DIR] [--force]``: the bundled example cases."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from growshell.api import bundled_examples
from growshell.errors import GrowshellError

__all__ = ["add_args", "run", "bundled_examples"]


def _title(text: str) -> str:
    first = text.splitlines()[0] if text else ""
    return first.lstrip("# ").split(" (")[0]


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("names", nargs="*", metavar="NAME", help="examples to write out")
    parser.add_argument("--all", action="store_true", help="write out every example")
    parser.add_argument("--out", type=Path, default=Path("."), metavar="DIR",
                        help="directory for the written case files (default: current)")
    parser.add_argument("--force", action="store_true", help="overwrite existing case files of these names")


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
    not_files = [str(p) for p in targets.values() if p.exists() and not p.is_file()]
    if not_files:
        raise GrowshellError(f"examples: {not_files[0]} exists and is not a file; not replacing it")
    existing = [str(p) for p in targets.values() if p.exists()]
    if existing and not args.force:
        raise GrowshellError(f"examples: {existing[0]} exists (use --force to overwrite)")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise GrowshellError(f"examples: --out {args.out}: cannot create the directory ({error.strerror})") from None
    for name, path in targets.items():
        path.write_text(examples[name], encoding="utf-8")
        print(path, file=sys.stdout)
    return 0
