"""The last line of every command that judges its result, and its exit status.

``growshell design``, ``simulate`` and ``compensate`` end with one line naming the case, the
verdict (``PASSED`` or ``FAILED``, with the error and the tolerance) and what was written.
It is printed also with ``-q``; a failed verdict exits with :data:`EXIT_FAILED`.
"""

from __future__ import annotations

import sys

__all__ = ["EXIT_FAILED", "report_verdict"]

#: Exit status of a run whose result misses its own verdict (the outputs are written and say so).
EXIT_FAILED = 3


def report_verdict(name: str, passed: bool, verdict: str, written: str = "") -> int:
    """Print ``growshell: NAME: VERDICT[; WRITTEN]`` on stderr (under MPI: rank 0 only); return 0
    or :data:`EXIT_FAILED`."""
    from growshell.fem.parallel import is_root

    if is_root():
        print(f"growshell: {name}: {verdict}" + (f"; {written}" if written else ""), file=sys.stderr, flush=True)
    return 0 if passed else EXIT_FAILED
