"""Symbolic simplification within a time budget.

``sympy.simplify`` has no bound on its running time: a formula such as
``tan(atanh(atan(theta2)))`` inside a target makes it run for minutes on a growth
function of 120 operations.  Simplification only tidies expressions that are correct
either way, so :func:`simplify_within` gives up after ``SIMPLIFY_SECONDS`` and keeps the
expression as it was.  The budget is enforced with ``SIGALRM`` where that is possible (the
main thread of a POSIX process with no timer of its own pending); elsewhere the
simplification runs unbounded, as before.
"""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable

import sympy

__all__ = ["simplify_within", "SIMPLIFY_SECONDS"]

log = logging.getLogger(__name__)

#: Seconds one simplification may take (the paper's examples need below 1 s each).
SIMPLIFY_SECONDS = 3.0


class _OutOfTime(BaseException):
    """Raised by the alarm; a BaseException, so that no ``except Exception`` in SymPy swallows it."""


def _expire(signum, frame):
    raise _OutOfTime


def _can_interrupt() -> bool:
    return (hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
            and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0))


def simplify_within(expr: sympy.Expr, simplifier: Callable = sympy.simplify,
                    seconds: float = SIMPLIFY_SECONDS) -> sympy.Expr:
    """``simplifier(expr)``, or ``expr`` unchanged when that takes longer than ``seconds``."""
    if not _can_interrupt():
        return simplifier(expr)
    previous = signal.signal(signal.SIGALRM, _expire)
    try:
        try:
            signal.setitimer(signal.ITIMER_REAL, seconds)
            return simplifier(expr)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
    except _OutOfTime:
        log.info("simplifying an expression of %d operations took longer than %g s; kept as it is",
                 sympy.count_ops(expr), seconds)
        return expr
    finally:
        signal.signal(signal.SIGALRM, previous)
