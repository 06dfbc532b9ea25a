"""Symbolic simplification within a budget of work.

``sympy.simplify`` has no bound on its work: a formula such as ``tan(atanh(atan(theta2)))``
inside a target makes it run for minutes on a growth function of 120 operations.
Simplification only tidies expressions that are correct either way, so
:func:`simplify_within` gives up after ``SIMPLIFY_CALLS`` Python function calls and keeps
the expression as it was.

The budget counts work, not seconds, so that the printed growth functions of a case are
the same on an idle and on a busy machine.  A global trace function (``sys.settrace``, in
the calling thread only) counts the frames the simplifier enters and returns no local
tracer, so no line is traced; a trace function installed before (coverage, a debugger) is
called on as well.  Past the budget the trace function raises :class:`_OverBudget` (a
``BaseException``, which no ``except Exception`` in SymPy swallows) at the entry of the
next ordinary function, which unwinds the simplifier.  It never raises on entering a
generator, an ``__exit__`` or a ``__del__``, where the exception could be swallowed or
skip a clean-up; SymPy's global parameters (``evaluate``, ...) are restored all the same.
SymPy's cache stays consistent: ``lru_cache`` stores only results that were returned.

The count is deterministic for a given SymPy version and sequence of work in a process
(the SymPy cache makes a repeated simplification cheaper); it varies a little with the
string hash seed.  Calls needed by the bundled examples (SymPy 1.14, Python 3.11, largest
single simplification, over ``PYTHONHASHSEED`` 0..4):

=========================  =======================  ===============
example                    largest simplification   simplifications
=========================  =======================  ===============
sweet-melon                 ~225,000                 14
apple                       ~190,000                 15
cereus-forbesii-spiralis    ~115,000                 32
=========================  =======================  ===============

``SIMPLIFY_CALLS`` (5,000,000) leaves a margin of more than 20 times.  At the measured
rate of about 1.3 million calls per second a runaway simplification is cut off after a
few seconds; counting adds about 10 % to the time spent in the simplifier.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable

import sympy
from sympy.core.parameters import global_parameters

__all__ = ["simplify_within", "SIMPLIFY_CALLS"]

log = logging.getLogger(__name__)

#: Python function calls one simplification may make (see the module docstring).
SIMPLIFY_CALLS = 5_000_000

_NO_RAISE_FLAGS = 0x20 | 0x80 | 0x200  # CO_GENERATOR | CO_COROUTINE | CO_ASYNC_GENERATOR
_NO_RAISE_NAMES = frozenset({"__exit__", "__aexit__", "__del__"})
_PARAMETERS = ("evaluate", "distribute", "exp_is_pow")


class _OverBudget(BaseException):
    """Raised by :class:`_CallCounter` past its budget; carries the counter that raised."""


class _CallCounter:
    """A global trace function counting ``'call'`` events, raising past ``budget``."""

    def __init__(self, budget: int, chained: Callable | None):
        self.budget = budget
        self.chained = chained
        self.calls = 0
        self.over = False

    def __call__(self, frame, event, arg):
        self.calls += 1
        if self.calls > self.budget and not (frame.f_code.co_flags & _NO_RAISE_FLAGS
                                             or frame.f_code.co_name in _NO_RAISE_NAMES):
            self.over = True
            raise _OverBudget(self)
        return None if self.chained is None else self.chained(frame, event, arg)


def simplify_within(expr: sympy.Expr, simplifier: Callable = sympy.simplify,
                    calls: int = SIMPLIFY_CALLS) -> sympy.Expr:
    """``simplifier(expr)``, or ``expr`` unchanged when that needs more than ``calls`` function calls."""
    previous = sys.gettrace()
    parameters = {name: getattr(global_parameters, name) for name in _PARAMETERS}
    counter = _CallCounter(calls, previous)
    try:
        sys.settrace(counter)
        try:
            result = simplifier(expr)
        finally:
            sys.settrace(previous)
    except _OverBudget as exc:
        if exc.args[0] is not counter:  # an enclosing simplify_within's budget
            raise
        result = expr
    if counter.over:  # also where the exception was swallowed on the way
        for name, value in parameters.items():
            if getattr(global_parameters, name) != value:
                setattr(global_parameters, name, value)
        log.debug("simplifying an expression of %d operations took more than %d calls; kept as it is",
                  sympy.count_ops(expr), calls)
        return expr
    return result
