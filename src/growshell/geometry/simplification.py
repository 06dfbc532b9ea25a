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

The count is deterministic for a given SymPy and Python version and sequence of work in a
process (SymPy's cache makes a repeated simplification cheaper); it varies by a few tenths
of a percent with the string hash seed.  Calls the bundled examples need (``growshell
design --grid 41 41``, SymPy 1.14, Python 3.11, ``PYTHONHASHSEED`` 0, 1, 2):

========================  ===============  =========================  ==============
example                   simplifications  largest one                all of them
========================  ===============  =========================  ==============
sweet-melon (-gravity)    24 (27)          2.12 M (target surface)    8.4 M (9.0 M)
apple                     24               0.76 M (growth function)   3.5 M
cereus-forbesii-spiralis  39               0.49 M (growth function)   3.0 M
trachea (-pressure)       27               0.97 M                     3.9 M
morning-glory             24               0.26 M                     1.2 M
========================  ===============  =========================  ==============

``SIMPLIFY_CALLS`` (20 M) is 9 times the largest.  Counting runs a Python function at
every call (an empty trace function alone costs nearly as much), so a counted
simplification takes about 2.5 times as long; Python 3.11 offers no cheaper hook.  A
simplification is therefore first run untraced for :data:`UNTRACED_SECONDS` (SIGPROF, where
it can be set): one that finishes within it made fewer calls than the budget on any
machine up to 7 times faster per core than these, so taking its result changes nothing;
only a longer one (on a slow machine, or a runaway) is run again, counted, and decided by
its count alone.  The seconds are the process's CPU seconds (``ITIMER_PROF``), not wall
seconds: beside other jobs a wall-clock alarm sent simplifications of 0.5 s to the counted
run (a fuzz case of 9.5 CPU s idle took 17 CPU s beside three busy loops, 12 s with the CPU
alarm, and 86 s in CI).  ``growshell design`` of the sweet melon takes 3.7 s so (4.3 s with
the earlier timer, 8.9 s counting every simplification).  Traced SymPy makes about a
million calls a second there, so a runaway simplification is cut off after about 21 s.
"""

from __future__ import annotations

import inspect
import logging
import signal
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable

import sympy
from sympy.core.parameters import global_parameters

__all__ = ["simplify_within", "forget_simplifications", "SIMPLIFY_CALLS"]

log = logging.getLogger(__name__)

#: Python function calls one simplification may make (see the module docstring).
SIMPLIFY_CALLS = 20_000_000
#: CPU seconds a simplification may run untraced before it is counted: untraced SymPy makes
#: about 2.8 M calls a second on the 2-core machines here, so a run that finishes within this
#: made at most ~2.8 M calls here and below the 20 M budget on a machine 7 times faster.
UNTRACED_SECONDS = 1.0
#: Budgets below this are always counted: one untraced second (~2.8 M calls here) must stay
#: well inside a budget for its result to be the counted one on faster machines too.
_UNTRACED_FLOOR = 12_000_000

_NO_RAISE_FLAGS = inspect.CO_GENERATOR | inspect.CO_COROUTINE | inspect.CO_ASYNC_GENERATOR
_NO_RAISE_NAMES = frozenset({"__exit__", "__aexit__", "__del__"})
_PARAMETERS = ("evaluate", "distribute", "exp_is_pow")


class _OverBudget(BaseException):
    """Raised by a counting trace function past its budget; carries that trace function."""


def _counting_tracer(budget: int, chained: Callable | None) -> tuple[Callable, Callable[[], int]]:
    """``(tracer, spent)``: a global trace function raising past ``budget`` calls, and its count."""
    calls = 0

    def tracer(frame, event, arg):
        nonlocal calls
        calls += 1
        if calls > budget and not (frame.f_code.co_flags & _NO_RAISE_FLAGS
                                   or frame.f_code.co_name in _NO_RAISE_NAMES):
            raise _OverBudget(tracer)
        return None if chained is None else chained(frame, event, arg)

    return tracer, lambda: calls


def _restore(parameters: dict) -> None:
    """Put SymPy's global parameters back as they were (a cut-off may leave them changed)."""
    for name, value in parameters.items():
        if getattr(global_parameters, name) != value:
            setattr(global_parameters, name, value)


class _Unfinished(BaseException):
    """Raised by the alarm of :func:`_untraced_quickly`."""


def _raise_unfinished(signum, frame):
    raise _Unfinished


def _untraced_quickly(expr: sympy.Expr, simplifier: Callable, seconds: float):
    """``(True, simplifier(expr))`` when that finishes untraced within ``seconds`` of the process's
    CPU time (``ITIMER_PROF``, SIGPROF), else
    ``(False, None)`` with SymPy's parameters restored; ``(False, None)`` at once where no alarm
    can be set (another thread, a timer pending, a trace function installed)."""
    if not (hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
            and sys.gettrace() is None and signal.getitimer(signal.ITIMER_PROF) == (0.0, 0.0)):
        return False, None
    parameters = {name: getattr(global_parameters, name) for name in _PARAMETERS}
    previous = signal.signal(signal.SIGPROF, _raise_unfinished)
    start = time.process_time()
    try:
        try:
            signal.setitimer(signal.ITIMER_PROF, seconds)
            result = simplifier(expr)
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0)
        # the alarm can be swallowed (raised inside a gc callback or a __del__): then the run went
        # on past its time, and only the count may decide
        return (True, result) if time.process_time() - start <= seconds else (False, None)
    except _Unfinished:
        _restore(parameters)
        return False, None
    finally:
        signal.signal(signal.SIGPROF, previous)


def simplify_within(expr: sympy.Expr, simplifier: Callable = sympy.simplify,
                    calls: int = SIMPLIFY_CALLS) -> sympy.Expr:
    """``simplifier(expr)``, or ``expr`` unchanged when that needs more than ``calls`` function calls.

    A simplification that finishes untraced within :data:`UNTRACED_SECONDS` is taken as it is
    (on any machine it made far fewer than ``calls`` calls); only a longer one is counted.
    The outcome is remembered for the process (the last :data:`REMEMBERED` of them): designing
    the same surfaces again, as a compensation, a fabrication or a test does, simplifies
    nothing twice (the sweet melon's second design: 5.3 s before, most of it simplification).
    """
    key = (expr, simplifier, calls)
    if key in _remembered:
        _remembered.move_to_end(key)
        return _remembered[key]
    result = _simplify_within(expr, simplifier, calls)
    _remembered[key] = result
    if len(_remembered) > REMEMBERED:
        _remembered.popitem(last=False)
    return result


#: simplifications :func:`simplify_within` remembers (least recently used dropped first)
REMEMBERED = 2048
_remembered: OrderedDict = OrderedDict()


def forget_simplifications() -> None:
    """Forget what :func:`simplify_within` remembers (the next call simplifies afresh)."""
    _remembered.clear()


def _simplify_within(expr: sympy.Expr, simplifier: Callable, calls: int) -> sympy.Expr:
    """:func:`simplify_within` without its memory."""
    done, result = _untraced_quickly(expr, simplifier, UNTRACED_SECONDS) if calls >= _UNTRACED_FLOOR else (False, None)
    if done:
        return result
    previous = sys.gettrace()
    parameters = {name: getattr(global_parameters, name) for name in _PARAMETERS}
    tracer, spent = _counting_tracer(calls, previous)
    try:
        sys.settrace(tracer)
        try:
            result = simplifier(expr)
        finally:
            sys.settrace(previous)
    except _OverBudget as exc:
        if exc.args[0] is not tracer:  # an enclosing simplify_within's budget
            raise
    if spent() <= calls:
        return result
    # Over budget, also where the exception was swallowed on the way or never raised.
    _restore(parameters)
    log.debug("simplifying an expression of %d operations took more than %d calls; kept as it is",
              sympy.count_ops(expr), calls)
    return expr
