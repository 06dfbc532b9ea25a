"""simplify_within: a budget of work (function calls), not of seconds."""

from __future__ import annotations

import logging
import sys
import threading
import time

import pytest
import sympy
from sympy.core.parameters import global_parameters

from growshell.expressions import THETA1 as t1, THETA2 as t2
from growshell.geometry.simplification import SIMPLIFY_CALLS, forget_simplifications, simplify_within

sin, cos = sympy.sin, sympy.cos
PYTHAGORAS = sin(t1) ** 2 + cos(t1) ** 2
ONE = sympy.Integer(1)


@pytest.fixture(autouse=True)
def _afresh():
    """Each test simplifies afresh: what an earlier one simplified is not remembered."""
    forget_simplifications()


def test_a_repeated_simplification_is_remembered():
    calls = []

    def counted(e):
        calls.append(e)
        return sympy.simplify(e)

    assert simplify_within(PYTHAGORAS, counted) == 1 and simplify_within(PYTHAGORAS, counted) == 1
    assert len(calls) == 1
    assert simplify_within(PYTHAGORAS, counted, calls=10**8) == 1 and len(calls) == 2  # another budget
    forget_simplifications()
    assert simplify_within(PYTHAGORAS, counted) == 1 and len(calls) == 3


def _work():
    """One Python function call: the unit of the budget."""


def _runaway(expr):
    """A simplifier that never finishes (unbounded work) unless it is cut off."""
    while True:
        _work()


def test_a_slow_machine_gives_the_same_simplification():
    """The old 3 s timer kept ``expr`` here: the simplifier takes long but does little work."""
    def slow(expr):
        time.sleep(3.1)  # a busy machine: time passes, no work is done
        return sympy.simplify(expr)

    assert simplify_within(PYTHAGORAS, slow) == 1 == simplify_within(PYTHAGORAS)


def test_a_runaway_simplification_is_cut_off_by_the_work_budget():
    tracer = sys.gettrace()
    start = time.perf_counter()
    assert simplify_within(PYTHAGORAS, _runaway, calls=100_000) is PYTHAGORAS
    assert time.perf_counter() - start < 2.0
    assert sys.gettrace() is tracer  # coverage's tracer, if any, is back in place


def test_the_budget_aborts_sympy_and_leaves_it_working():
    expr = sympy.tan(sympy.atanh(sympy.atan(t2))) + sin(t1) ** 2 + cos(t1) ** 2
    names = ("evaluate", "distribute", "exp_is_pow")
    parameters = [getattr(global_parameters, name) for name in names]
    for calls in (1, 2_000, 20_000):
        assert simplify_within(expr, calls=calls) is expr
    assert [getattr(global_parameters, name) for name in names] == parameters
    assert simplify_within(PYTHAGORAS * t2, calls=SIMPLIFY_CALLS) == t2
    assert sympy.Add(t1, t1) == 2 * t1  # still evaluating


def test_a_clean_up_skipped_by_the_cut_off_is_made_good():
    def unevaluated_runaway(expr):
        global_parameters.evaluate = False  # as if a cut-off had skipped the restoring finally
        _runaway(expr)

    assert simplify_within(PYTHAGORAS, unevaluated_runaway, calls=1_000) is PYTHAGORAS
    assert global_parameters.evaluate is True
    assert sympy.Add(t1, t1) == 2 * t1


def test_the_budget_counts_the_same_work_the_same_way():
    """Just enough calls succeed, one fewer does not (the simplifier's own call counts)."""
    def fixed_work(expr):
        for _ in range(1_000):
            _work()
        return ONE

    assert simplify_within(PYTHAGORAS, fixed_work, calls=1_001) is ONE
    assert simplify_within(PYTHAGORAS, fixed_work, calls=1_000) is PYTHAGORAS


def test_a_swallowed_cut_off_still_keeps_the_expression():
    def stubborn(expr):
        try:
            for _ in range(2_000):
                _work()
        except BaseException:
            pass
        return ONE

    assert simplify_within(PYTHAGORAS, stubborn, calls=1_000) is PYTHAGORAS


def test_nested_budgets_each_cut_off_their_own_simplification():
    inner_results = []

    def outer(expr):
        inner_results.append(simplify_within(expr, _runaway, calls=1_000))  # its own budget
        inner_results.append(simplify_within(expr, lambda e: ONE, calls=10**9))
        _runaway(expr)  # the outer budget still counts

    assert simplify_within(PYTHAGORAS, outer, calls=50_000) is PYTHAGORAS
    assert inner_results == [PYTHAGORAS, 1]


def test_an_installed_trace_function_keeps_being_called():
    seen = []

    def tracer(frame, event, arg):
        seen.append(frame.f_code.co_name)

    previous = sys.gettrace()
    sys.settrace(tracer)
    try:
        simplify_within(PYTHAGORAS, lambda e: _work() or ONE)
    finally:
        sys.settrace(previous)
    assert "_work" in seen


def test_the_budget_holds_in_any_thread():
    results = []
    def simplify_in_thread():
        results.append(simplify_within(PYTHAGORAS, _runaway, calls=50_000))

    thread = threading.Thread(target=simplify_in_thread)
    thread.start()
    thread.join(timeout=10)
    assert results == [PYTHAGORAS]


def test_a_cut_off_is_logged_at_debug_level_only(caplog):
    with caplog.at_level(logging.DEBUG, logger="growshell"):
        simplify_within(PYTHAGORAS, _runaway, calls=1_000)
    records = [r for r in caplog.records if r.name == "growshell.geometry.simplification"]
    assert [r.levelno for r in records] == [logging.DEBUG]
    assert "kept as it is" in records[0].getMessage()


def _burn(seconds: float) -> None:
    """Spend ``seconds`` of this process's CPU time (a sleep spends none)."""
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_a_quick_simplification_runs_untraced_and_a_long_one_is_counted(monkeypatch):
    """Counting doubles SymPy's time, so a simplification that finishes within UNTRACED_SECONDS
    is taken untraced; a longer one is run again under the count, which alone decides."""
    import growshell.geometry.simplification as simplification

    seen = []

    def quick(e):
        seen.append(sys.gettrace())
        return sympy.simplify(e)

    assert simplify_within(sympy.sin(t1) ** 2 + sympy.cos(t1) ** 2, quick) == 1
    assert seen == [None]  # one run, untraced
    monkeypatch.setattr(simplification, "UNTRACED_SECONDS", 0.05)
    seen.clear()

    def slow(e):
        seen.append(sys.gettrace())
        _burn(0.2)  # CPU seconds: the alarm counts the process's CPU time
        return sympy.simplify(e)

    assert simplify_within(sympy.sin(t2) ** 2 + sympy.cos(t2) ** 2, slow) == 1
    assert seen[0] is None and seen[1] is not None and len(seen) == 2  # cut short, then counted


def test_a_swallowed_alarm_leaves_the_decision_to_the_count(monkeypatch):
    """The alarm raised inside a gc callback is ignored and the untraced run goes on: a run past
    UNTRACED_SECONDS is counted all the same."""
    import growshell.geometry.simplification as simplification

    monkeypatch.setattr(simplification, "UNTRACED_SECONDS", 0.05)
    monkeypatch.setattr(simplification, "_raise_unfinished", lambda signum, frame: None)  # swallowed
    seen = []

    def slow(e):
        seen.append(sys.gettrace())
        _burn(0.2)  # CPU seconds: the alarm counts the process's CPU time
        return sympy.simplify(e)

    assert simplify_within(sympy.sin(t2) ** 2 + sympy.cos(t2) ** 2, slow) == 1
    assert len(seen) == 2 and seen[0] is None and seen[1] is not None
