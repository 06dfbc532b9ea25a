"""Tests of growshell.expressions: safe, exact, bounded formula parsing."""

from __future__ import annotations

import cmath
import math

import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from growshell.errors import CaseFileError, ExpressionError
from growshell.expressions import (FUNCTIONS, MAX_LENGTH, THETA, THETA1, THETA2,
                                   parse_constant, parse_formula)

pi = sympy.pi


def fails(text, *parts, field="target.position[2]", source="case.toml", **kw):
    """Parse ``text``, expect an ExpressionError; return its one-line message."""
    with pytest.raises(ExpressionError) as info:
        parse_formula(text, field, source=source, **kw)
    message = str(info.value)
    assert message.startswith(f"{source}: {field}: "), message
    assert "\n" not in message and "\r" not in message, message
    for part in parts:
        assert part in message, message
    return message


# --- valid formulas -------------------------------------------------------------------

def test_symbols_are_real_and_named():
    assert THETA == (THETA1, THETA2)
    assert THETA1.name == "theta1" and THETA1.is_real and THETA2.is_real


@pytest.mark.parametrize("text, expected", [
    ("9*pi/40*(theta2-2)", 9 * pi / 40 * (THETA2 - 2)),
    ("4*cos(2*theta1)*cos(9*pi/40*(theta2-2))",
     4 * sympy.cos(2 * THETA1) * sympy.cos(9 * pi / 40 * (THETA2 - 2))),
    ("-4*cos(pi/40*(9*theta2+2))", -4 * sympy.cos(pi / 40 * (9 * THETA2 + 2))),
    ("asinh(2*theta1)/pi + theta2", sympy.asinh(2 * THETA1) / pi + THETA2),
    ("0.25", sympy.Rational(1, 4)),
    ("0.1", sympy.Rational(1, 10)),
    ("1.5e3", sympy.Integer(1500)),
    ("2.5e-2", sympy.Rational(1, 40)),
    (".5 + 1.", sympy.Rational(3, 2)),
    ("1_000", sympy.Integer(1000)),
    ("theta1**2 - +theta2 ** -1", THETA1**2 - 1 / THETA2),
    ("2**3**2", sympy.Integer(512)),
    ("-2**2", sympy.Integer(-4)),
    ("(theta1 + 1)**64", (THETA1 + 1)**64),
    ("  theta1\n  + theta2", THETA1 + THETA2),
    ("sqrt(2)*sqrt(8)", sympy.Integer(4)),
    ("sin(pi) + cos(pi)", sympy.Integer(-1)),
    ("asin(1)", pi / 2),
    ("theta1 - theta1", sympy.Integer(0)),
    ("+".join(["theta1"] * 150), 150 * THETA1),
])
def test_valid_formulas_are_exact(text, expected):
    assert parse_formula(text, "f") == expected


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_every_whitelisted_function(name):
    assert parse_formula(f"{name}(theta1 + theta2)", "f") == \
        getattr(sympy, name)(THETA1 + THETA2)


def test_numbers_from_toml_are_exact():
    assert parse_formula(3, "f") == 3 and parse_formula(3, "f").is_Integer
    assert parse_formula(0.25, "f") == sympy.Rational(1, 4)
    assert parse_formula(906512.0, "f") == 906512


def test_custom_symbols():
    eta = sympy.Symbol("eta1")
    assert parse_formula("2*eta1", "f", symbols=(eta,)) == 2 * eta
    fails("theta1", "unknown symbol 'theta1' (allowed: eta1, pi)", field="f",
          symbols=(eta,))


def test_long_chains_count_as_one_level():
    text = " + ".join(f"{k}*theta1**{k % 5}" for k in range(60))   # depth 60 as a tree
    assert parse_formula(text, "f").subs(THETA1, 1) == sum(range(60))


def test_nested_functions_keep_their_value():
    expr = parse_formula("tan(tan(1)) + atanh(tanh(2)) + sin(log(theta1 + 2*theta2))", "f")
    value = expr.subs({THETA1: 1, THETA2: 1}).evalf()
    assert math.isclose(float(value), math.tan(math.tan(1)) + 2 + math.sin(math.log(3)),
                        rel_tol=1e-9)


# --- rejected formulas ------------------------------------------------------------------

def test_unknown_symbol_message():
    assert fails("theta1 + theta3") == (
        "case.toml: target.position[2]: unknown symbol 'theta3' (allowed: theta1, theta2, pi)")


def test_unknown_function_message():
    message = fails("foo(theta1)", "unknown function 'foo' (allowed: sin, cos, tan,")
    assert "sqrt" in message
    fails("ln(theta1)", "did you mean log?")
    fails("arcsin(theta1)", "did you mean asin?")
    fails("e**theta1", "unknown symbol 'e'", "exp(1)")


@pytest.mark.parametrize("text, column", [("1 +* 2", 4), ("   1 +* 2", 7), ("(theta1", 1),
                                          ("sin(theta1))", 12), ("theta1 theta2", 8)])
def test_syntax_error_column(text, column):
    fails(text, f"syntax error at column {column}")


def test_multi_line_formulas_are_one_line():
    assert parse_formula("theta1\n  + theta2\r\n", "f") == THETA1 + THETA2
    fails("(theta1 +\n  * 2)", "syntax error at column 13")


@pytest.mark.parametrize("text, problem", [
    ("theta1^2", "operator '^' is not allowed (use '**' for powers)"),
    ("theta1 % 2", "operator '%' is not allowed"),
    ("theta1 // 2", "operator '//' is not allowed"),
    ("not theta1", "operator 'not' is not allowed"),
    ("~theta1", "operator '~' is not allowed"),
    ("theta1.real", "attribute access"),
    ("theta1[0]", "indexing"),
    ("lambda: 1", "lambda"),
    ("[x for x in theta1]", "Python construct 'ListComp'"),
    ("{1: 2}", "Python construct 'Dict'"),
    ("theta1 if theta2 else 1", "'if'"),
    ("theta1 < 1", "a comparison"),
    ("theta1 and theta2", "'and'/'or'"),
    ("theta1, theta2", "a tuple"),
    ("'theta1'", "a string is not allowed"),
    ("True", "a boolean is not allowed"),
    ("None", "None is not allowed"),
    ("2j", "a complex number is not allowed"),
    ("0x10", "only decimal numbers"),
    ("__import__('os').system('true')", "only calls of named functions"),
    ("__import__('os')", "unknown function '__import__'"),
    ("sin(x=theta1)", "keyword arguments are not allowed"),
    ("sin(theta1, theta2)", "function 'sin' takes exactly one argument, found 2"),
    ("sin()", "function 'sin' takes exactly one argument, found 0"),
    ("sin(*theta1)", "'Starred'"),
    ("sin", "function 'sin' needs one argument"),
    ("theta1(2)", "'theta1' is not a function"),
    ("pi(2)", "'pi' is not a function"),
    ("", "empty formula"),
    ("   ", "empty formula"),
    ("theta1\x00", "syntax error"),
])
def test_forbidden_constructs(text, problem):
    fails(text, problem)


@pytest.mark.parametrize("value, problem", [
    (True, "expected a formula (string) or a number, found true"),
    ([1, 2], "found a list"), (None, "found a NoneType"),
    (float("nan"), "not a finite real number"), (float("inf"), "not a finite real number"),
    (10**31, "more than 30 digits"),
])
def test_bad_python_values(value, problem):
    fails(value, problem)


@pytest.mark.parametrize("text", ["sqrt(-1)", "log(0)", "1/0", "theta1/0", "1/(theta1 - theta1)",
                                  "log(sin(pi))", "tan(pi/2)", "acos(2)", "asin(-1.5)",
                                  "atanh(1)", "acosh(0.5)", "(-8)**(1/3)", "0**-1", "1e999",
                                  "exp(1000)", "log(theta1 - theta1)", "sqrt(theta1 - theta1 - 1)"])
def test_pure_numbers_must_be_finite_and_real(text):
    fails(text, "not a finite real number")


# --- limits: adversarial input is rejected quickly ------------------------------------

@pytest.mark.parametrize("text, problem", [
    ("x" * 10**6, "formula too long (1000000 characters"),
    ("1+" * (MAX_LENGTH // 2) + "1", "formula too long"),
    ("+".join(["1"] * 300), "formula too large (more than 400 terms)"),
    ("sin(" * 41 + "theta1" + ")" * 41, "nested too deeply"),
    ("-" * 1999 + "1", "nested too deeply"),
    ("(" * 250 + "1" + ")" * 250, "syntax error"),
    ("2**" * 600 + "2", "nested too deeply"),
    ("2**" * 30 + "2", "too large"),
    ("10**10**10", "exponent '10**10' is too large"),
    ("9**9**9**9", "exponent '9**9' is too large"),
    ("theta1**10**10**10", "is too large"),
    ("theta2**(theta1 - theta1 + 10**10)", "is too large"),
    ("2**65", "at most 64"),
    ("theta1**-65", "at most 64"),
    ("(((1/3)**64)**64)**64", "too large to handle exactly"),
    ("((2**64)**64)**64", "too large"),
    ("exp(exp(exp(100)))", "not a finite real number"),
    ("1" * 31, "integer literal with more than 30 digits"),
    ("1e-99999", "out of range"),
    ("+".join(f"1/{10**29 + 2 * k + 1}" for k in range(60)), "too large to handle exactly"),
])
def test_limits(text, problem):
    fails(text, problem)


def test_limits_allow_reasonable_formulas():
    assert parse_formula("2**64", "f") == 2**64
    assert parse_formula("theta1**-64", "f") == THETA1**-64
    assert parse_formula("sin(" * 39 + "theta1" + ")" * 39, "f").has(sympy.sin)
    assert parse_formula("1" * 30, "f") == int("1" * 30)


# --- parse_constant ---------------------------------------------------------------------

@pytest.mark.parametrize("value, number, exact", [
    ("pi", math.pi, pi), (0.0, 0.0, 0), (4, 4.0, 4), ("1/50", 0.02, sympy.Rational(1, 50)),
    ("2*pi", 2 * math.pi, 2 * pi), ("asin(1)", math.pi / 2, pi / 2), ("-0.5", -0.5, -sympy.S.Half),
])
def test_parse_constant(value, number, exact):
    got, got_exact = parse_constant(value, "domain.theta1[1]", "case.toml")
    assert isinstance(got, float) and got == pytest.approx(number, rel=1e-15)
    assert got_exact == exact


def test_parse_constant_rejects_symbols_and_bad_values():
    with pytest.raises(ExpressionError, match=r"^case.toml: domain.theta1\[1\]: symbol 'theta1' "
                                              r"is not allowed here \(constants only"):
        parse_constant("theta1", "domain.theta1[1]", "case.toml")
    for bad in (True, "sqrt(-2)", float("inf"), "x"):
        with pytest.raises(ExpressionError):
            parse_constant(bad, "f")


def test_expression_error_is_a_case_file_error():
    with pytest.raises(CaseFileError):
        parse_formula("theta3", "f")


# --- property-based ---------------------------------------------------------------------

_LEAVES = st.sampled_from([("theta1", THETA1), ("theta2", THETA2), ("pi", pi),
                           ("2", sympy.Integer(2)), ("3", sympy.Integer(3)),
                           ("0.5", sympy.Rational(1, 2)), ("1.25", sympy.Rational(5, 4))])


def _extend(children):
    unary = st.tuples(st.sampled_from(sorted(FUNCTIONS)), children).map(
        lambda f: (f"{f[0]}({f[1][0]})", getattr(sympy, f[0])(f[1][1])))
    neg = children.map(lambda c: (f"-({c[0]})", -c[1]))
    ops = {"+": sympy.Add, "-": lambda a, b: a - b, "*": sympy.Mul, "/": lambda a, b: a / b}
    binary = st.tuples(children, st.sampled_from(sorted(ops)), children).map(
        lambda t: (f"({t[0][0]}) {t[1]} ({t[2][0]})", ops[t[1]](t[0][1], t[2][1])))
    power = st.tuples(children, st.sampled_from(["2", "3", "0.5", "-1"])).map(
        lambda t: (f"({t[0][0]})**{t[1]}", t[0][1] ** sympy.Rational(t[1])))
    return unary | neg | binary | power


_FORMULAS = st.recursive(_LEAVES, _extend, max_leaves=12)
_POINT = {THETA1: sympy.Rational(3, 10), THETA2: sympy.Rational(7, 10)}


def _value(expr):
    try:
        return complex(expr.evalf(30, subs=_POINT))
    except (TypeError, ValueError, ZeroDivisionError, OverflowError):
        return None


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_FORMULAS)
def test_formulas_round_trip_numerically(formula):
    text, reference = formula
    try:
        parsed = parse_formula(text, "f")
    except ExpressionError as error:   # admissible reasons only
        assert any(r in str(error) for r in ("not a finite real number", "too large")), error
        return
    expected, got = _value(reference), _value(parsed)
    if expected is None or not cmath.isfinite(expected):
        return
    assert got is not None and cmath.isclose(got, expected, rel_tol=1e-9, abs_tol=1e-9), (
        text, parsed, got, expected)


_CHARS = "theta12pisncoqrxlgh()+-*/^.,0123456789 e_[]'\"=:;\\\n\t{}@%<>!~&|#"


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(alphabet=_CHARS, max_size=60), st.text(max_size=40)))
def test_garbage_raises_only_expression_errors(text):
    try:
        result = parse_formula(text, "f")
    except ExpressionError as error:
        assert "\n" not in str(error) and str(error).startswith("<string>: f: ")
    else:
        assert isinstance(result, sympy.Expr)
        assert result.free_symbols <= {THETA1, THETA2}
