"""Run N random case files through ``growshell design`` (the property of tests/test_fuzz.py).

    python benchmarks/fuzz_cases.py [N] [--seed S] [--show K]

Prints how many runs ended in a complete output ("ok"), in one error line ("error", by
the error's kind), or FAILED (a traceback, an exit status other than 0 or 2, several
lines, output left behind), then the K slowest cases and every failing case file.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import re
import sys
import tempfile
import traceback
from pathlib import Path

from hypothesis import HealthCheck, given, seed, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_fuzz import case_files, outcome  # noqa: E402

from growshell.cli.main import main as cli_main  # noqa: E402


def error_kind(err: str) -> str:
    """``growshell: error: CASE: field: ...`` -> ``field`` (the first word after the case file)."""
    match = re.search(r"fuzz\.toml: ([^:]+)", err)
    return match.group(1)[:50] if match else "?"


def crash_site(text: str) -> str:
    """Where in growshell the exception behind a "computation broke down" or internal error arose."""
    with tempfile.TemporaryDirectory() as root:
        case = Path(root) / "fuzz.toml"
        case.write_text(text, encoding="utf-8")
        try:
            with contextlib.redirect_stderr(io.StringIO()):
                cli_main(["-q", "--debug", "design", str(case), "--out", str(Path(root) / "out"),
                          "--grid", "9", "9", "--no-figures"])
        except Exception as error:  # noqa: BLE001 - reporting what escaped
            frames = [f for f in traceback.extract_tb(error.__traceback__) if "/growshell/" in f.filename]
            where = frames[-1] if frames else None
            site = f"{Path(where.filename).parent.name}/{Path(where.filename).name}:{where.name}" if where else "?"
            return f"{type(error).__name__} in {site}"
    return "no exception with --debug"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--show", type=int, default=5, help="slowest cases to print")
    args = parser.parse_args()
    runs = []

    @seed(args.seed)
    @settings(max_examples=args.n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case_files())
    def collect(text):
        runs.append((text, *outcome(text)))

    collect()
    counts = collections.Counter(result if result != "error" else f"error: {error_kind(err)}"
                                 for _, result, _, err in runs)
    print(f"{len(runs)} runs")
    for name, count in counts.most_common():
        print(f"{count:6d}  {name}")
    print(f"\nslowest {args.show}:")
    for text, result, seconds, err in sorted(runs, key=lambda r: -r[2])[: args.show]:
        print(f"--- {seconds:.2f} s, {result}: {err.strip()[:200]}\n{text}")
    caught = [r for r in runs if "broke down" in r[3] or "internal error" in r[3]]
    sites = collections.Counter(crash_site(text) for text, *_ in caught)
    print(f"\ncrashes in growshell code ({len(caught)} runs; numeric ones ended as one error line):")
    for site, count in sites.most_common():
        print(f"{count:6d}  {site}")
    failed = [r for r in runs if r[1].startswith("FAILED")]
    for text, result, seconds, err in failed:
        print(f"=== {result} ({seconds:.2f} s)\n{text}--- stderr\n{err}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
