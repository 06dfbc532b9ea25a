"""Safe parsing of the formulas of a case file into sympy expressions (never ``eval``).

The text is parsed with :func:`ast.parse` and the tree is walked against a whitelist:
numbers, the given symbols (default ``theta1``, ``theta2``), ``pi``, ``+ - * / **``,
unary ``+ -``, parentheses and one-argument calls of :data:`FUNCTIONS`.  Sizes are
bounded before any symbolic work (``MAX_*`` below); every pure-number subexpression
must be finite and real (checked in floating point, and exactly where sympy simplifies
it, e.g. ``log(sin(pi))``).  Decimals stay exact: ``"0.25"`` is ``Rational(1, 4)``.

sympy evaluates where that is cheap: numbers, symbols, + - * / **, functions of args
known to be real.  Other calls (``tan(tan(1))``, or beyond ``_BUDGET`` of them) and all
above them are built unevaluated, as sympy's assumption queries on such nests can take
seconds: same value, not in canonical form.
"""

from __future__ import annotations

import ast
import math
from decimal import Decimal
from typing import Callable, NamedTuple, NoReturn, Sequence

import sympy

from growshell.errors import ExpressionError

THETA1 = sympy.Symbol("theta1", real=True)
THETA2 = sympy.Symbol("theta2", real=True)
THETA = (THETA1, THETA2)
#: The thickness coordinate of the shell, ``X = s + Z n``, ``0 <= Z <= 2h`` (``Eq:2``).
Z = sympy.Symbol("Z", real=True)
#: The parameter of a growth history ``x_s(theta1, theta2)``, ``0 <= s <= 1`` (``[growth_path]``).
S = sympy.Symbol("s", real=True)

MAX_LENGTH = 2000       #: characters of one formula
MAX_NODES = 400         #: expression nodes of one formula
MAX_DEPTH = 40          #: nesting levels (a chain ``a + b - c`` counts as one level)
MAX_EXPONENT = 64       #: largest ``|e|`` of a numeric exponent in ``b ** e``
MAX_INT_DIGITS = 30     #: digits of one integer literal
MAX_RATIONAL_BITS = 2000  #: bits of numerator plus denominator of an exact number

#: Whitelisted functions: name -> (sympy function, float function).
FUNCTIONS: dict[str, tuple[Callable, Callable[[float], float]]] = {
    name: (getattr(sympy, name), getattr(math, name)) for name in (
        "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh",
        "asinh", "acosh", "atanh", "exp", "log", "sqrt")}
_HINTS = {"ln": "log", "e": "exp(1)", "E": "exp(1)", "Pi": "pi", "PI": "pi",
          **{"arc" + f[1:]: f for f in ("asin", "acos", "atan", "asinh", "acosh", "atanh")}}
_BAD_OPERATORS = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.LShift: "<<",
                  ast.RShift: ">>", ast.BitOr: "|", ast.BitAnd: "&", ast.BitXor: "^",
                  ast.Not: "not", ast.Invert: "~"}
_BAD_NODES = {ast.Attribute: "attribute access ('.')", ast.Subscript: "indexing ('[...]')",
              ast.Compare: "a comparison", ast.BoolOp: "'and'/'or'", ast.IfExp: "'if'",
              ast.Tuple: "a tuple (stray ',')", ast.List: "a list", ast.Lambda: "lambda"}
_NONFINITE = (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)
_TOTAL = {"sin", "cos", "atan", "sinh", "cosh", "tanh", "asinh", "exp"}  # real on all of R
_SMALL = 8     # AST nodes: functions of small arguments are evaluated in any case
_BUDGET = 20   # function calls evaluated by sympy per formula (each costs ~1 ms)
_OPAQUE, _TAME, _REAL = 0, 1, 2   # node built unevaluated / evaluated / and known real


class _Node(NamedTuple):
    expr: sympy.Expr
    value: float | None   # float value when the node is a pure number
    level: int            # _OPAQUE, _TAME or _REAL
    size: int = 1         # AST nodes below


def _family(op: ast.AST) -> str | None:
    return {ast.Add: "add", ast.Sub: "add", ast.Mult: "mul", ast.Div: "mul"}.get(type(op))


def _bits(r: sympy.Expr) -> int:
    return abs(r.p).bit_length() + r.q.bit_length() if r.is_Rational else 0


def _neg(n: _Node) -> _Node:
    expr = -n.expr if n.level else sympy.Mul(sympy.S.NegativeOne, n.expr, evaluate=False)
    return _Node(expr, None if n.value is None else -n.value, n.level, n.size + 1)


class _Builder:
    """Walks the AST of one formula and builds its sympy expression."""

    def __init__(self, field: str, symbols: Sequence[sympy.Symbol], source: str):
        self.field, self.source, self.line, self.budget = field, source, b"", _BUDGET
        self.symbols = {s.name: s for s in symbols}

    def fail(self, problem: str) -> NoReturn:
        raise ExpressionError(" ".join(f"{self.source}: {self.field}: {problem}".splitlines()))

    def segment(self, node: ast.AST) -> str:
        """Source text of ``node`` (AST columns are UTF-8 byte offsets)."""
        return self.line[node.col_offset:node.end_col_offset].decode("utf-8", "replace")

    def snippet(self, node: ast.AST) -> str:
        seg = " ".join(self.segment(node).split())
        return repr(seg if len(seg) <= 60 else seg[:57] + "...")

    def check_size(self, tree: ast.Expression) -> None:
        count, stack = 0, [(tree.body, 1)]
        while stack:
            node, depth = stack.pop()
            count += 1
            if count > MAX_NODES:
                self.fail(f"formula too large (more than {MAX_NODES} terms)")
            if depth > MAX_DEPTH:
                self.fail(f"formula nested too deeply (more than {MAX_DEPTH} levels)")
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.expr):   # a + b - c: one level, built at once
                    family = _family(getattr(child, "op", None))
                    chained = family and isinstance(node, ast.BinOp) and child is node.left \
                        and family == _family(node.op)
                    stack.append((child, depth if chained else depth + 1))

    def check(self, node: ast.AST, expr: sympy.Expr, level: int, size: int,
              compute: Callable[[], float] | None) -> _Node:
        """Check a result: finite; if a pure number (``compute``) also real and bounded."""
        bad = f"{self.snippet(node)} is not a finite real number"
        if expr.has(*_NONFINITE) or (compute and expr.has(sympy.I)):
            self.fail(bad)
        terms = expr.args if expr.is_Add else (expr,)
        if any(_bits(t.as_coeff_Mul()[0]) > MAX_RATIONAL_BITS for t in terms):
            self.fail(f"{self.snippet(node)} gives a number too large to handle exactly")
        if compute is None:
            if expr.free_symbols:
                return _Node(expr, None, level, size)
            compute = lambda: expr.evalf(30)  # noqa: E731  symbols cancelled: theta1-theta1
        try:
            value = compute()
        except OverflowError:
            value = math.inf
        except (ValueError, ZeroDivisionError):   # maybe rounding only: decide exactly
            value = expr.evalf(30)
        if isinstance(value, sympy.Basic):
            value = float(value) if value.is_Float or value.is_Rational else math.nan
        if not math.isfinite(value):
            self.fail(bad + ("" if math.isnan(value) else " (too large)"))
        return _Node(expr, value, level, size)

    def build(self, node: ast.AST) -> _Node:
        if isinstance(node, ast.BinOp):
            if _family(node.op):
                return self.chain(node)
            if isinstance(node.op, ast.Pow):
                return self.power(node)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            operand = self.build(node.operand)
            return operand if isinstance(node.op, ast.UAdd) else _neg(operand)
        if isinstance(node, (ast.BinOp, ast.UnaryOp)):
            op = _BAD_OPERATORS.get(type(node.op), type(node.op).__name__)
            hint = "use '**' for powers" if op == "^" else "allowed: + - * / **"
            self.fail(f"operator '{op}' is not allowed ({hint})")
        method = {ast.Constant: self.literal, ast.Name: self.name, ast.Call: self.call}
        if type(node) in method:
            return method[type(node)](node)
        what = _BAD_NODES.get(type(node), f"Python construct '{type(node).__name__}'")
        self.fail(f"{what} is not allowed in a formula")

    def chain(self, node: ast.BinOp) -> _Node:
        """A left-associative run of ``+ -`` or of ``* /``, built in one step."""
        family, parts, cur = _family(node.op), [], node
        while isinstance(cur, ast.BinOp) and _family(cur.op) == family:
            parts.append((cur.op, cur.right))
            cur = cur.left
        items = []
        for op, operand in [(None, cur)] + parts[::-1]:
            item = self.build(operand)
            if isinstance(op, ast.Sub):
                item = _neg(item)
            elif isinstance(op, ast.Div):
                if item.expr == 0:
                    self.fail(f"{self.snippet(node)} is not a finite real number (divides by 0)")
                value = None if item.value is None else (
                    1.0 / item.value if item.value else math.inf)
                level = item.level if value else min(item.level, _TAME)
                item = _Node(sympy.Pow(item.expr, -1, evaluate=item.level > _OPAQUE),
                             value, level, item.size)
            items.append(item)
        level, size = min(i.level for i in items), sum(i.size for i in items) + len(parts)
        op = sympy.Add if family == "add" else sympy.Mul
        result = op(*(i.expr for i in items), evaluate=level > _OPAQUE)
        values = [i.value for i in items]
        total = (lambda: math.fsum(values)) if family == "add" else (lambda: math.prod(values))
        return self.check(node, result, level, size, None if None in values else total)

    def power(self, node: ast.BinOp) -> _Node:
        base, expo = self.build(node.left), self.build(node.right)
        if expo.value is not None and abs(expo.value) > MAX_EXPONENT:
            self.fail(f"exponent {self.snippet(node.right)} is too large "
                      f"(at most {MAX_EXPONENT} in absolute value)")
        b, e = base.expr, expo.expr
        if e.is_Rational and _bits(b) * math.ceil(abs(expo.value)) > 4 * MAX_RATIONAL_BITS:
            self.fail(f"{self.snippet(node)} gives a number too large to handle exactly")
        if b == 0 and expo.value is not None and expo.value < 0:
            self.fail(f"{self.snippet(node)} is not a finite real number (divides by 0)")
        level, size = min(base.level, expo.level), base.size + expo.size + 1
        if not (e.is_Integer and e >= 0 or (base.value or 0) > 0 and b != 0):
            level = min(level, _TAME)   # b**e is known real for e natural or b > 0
        pure = base.value is not None and expo.value is not None
        return self.check(node, sympy.Pow(b, e, evaluate=level > _OPAQUE), level, size,
                          (lambda: math.pow(base.value, expo.value)) if pure else None)

    def literal(self, node: ast.Constant) -> _Node:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = {bool: "a boolean", str: "a string", complex: "a complex number"}
            self.fail(f"{kind.get(type(value), repr(value))} is not allowed in a formula")
        text = self.segment(node)
        if text[:2].lower() in ("0x", "0o", "0b"):
            self.fail(f"only decimal numbers are allowed, found {text!r}")
        return _exact_number(value, text, self.fail)

    def name(self, node: ast.Name) -> _Node:
        if node.id in self.symbols:
            return _Node(self.symbols[node.id], None, _REAL)
        if node.id == "pi":
            return _Node(sympy.pi, math.pi, _REAL)
        if node.id in FUNCTIONS:
            self.fail(f"function '{node.id}' needs one argument, e.g. {node.id}(theta1)")
        if node.id in ("theta1", "theta2") and not self.symbols:
            self.fail(f"symbol '{node.id}' is not allowed here (constants only; allowed: pi)")
        allowed = ", ".join(list(self.symbols) + ["pi"])
        hint = f"; did you mean {_HINTS[node.id]}?" if node.id in _HINTS else ""
        self.fail(f"unknown symbol '{node.id}' (allowed: {allowed}{hint})")

    def call(self, node: ast.Call) -> _Node:
        if not isinstance(node.func, ast.Name):
            self.fail(f"only calls of named functions are allowed, found {self.snippet(node)}")
        fname = node.func.id
        if fname not in FUNCTIONS:
            if fname in self.symbols or fname == "pi":
                self.fail(f"'{fname}' is not a function")
            hint = f"; did you mean {_HINTS[fname]}?" if fname in _HINTS else ""
            self.fail(f"unknown function '{fname}' (allowed: {', '.join(FUNCTIONS)}{hint})")
        if node.keywords:
            self.fail(f"keyword arguments are not allowed in {fname}(...)")
        if len(node.args) != 1:
            self.fail(f"function '{fname}' takes exactly one argument, found {len(node.args)}")
        sym_fn, float_fn = FUNCTIONS[fname]
        arg = self.build(node.args[0])
        nested = arg.value is not None and arg.expr.atoms(sympy.Function)  # e.g. acos(cos(2))
        if arg.level == _REAL and not nested:
            positive = arg.expr.is_Rational and arg.expr > 0 and fname in ("sqrt", "log")
            level = _REAL if fname in _TOTAL or positive else _TAME
        else:
            level = _TAME if arg.level and arg.size <= _SMALL and not nested else _OPAQUE
        level = level if self.budget > 0 else _OPAQUE
        self.budget -= level > _OPAQUE
        return self.check(node, sym_fn(arg.expr, evaluate=level > _OPAQUE), level, arg.size + 1,
                          None if arg.value is None else lambda: float_fn(arg.value))


def _exact_number(value: int | float, text: str, fail: Callable[[str], NoReturn]) -> _Node:
    """Exact sympy number of an int or float literal (``text`` its decimal spelling)."""
    if isinstance(value, int):
        if len(str(abs(value))) > MAX_INT_DIGITS:
            fail(f"integer literal with more than {MAX_INT_DIGITS} digits")
        return _Node(sympy.Integer(value), float(value), _REAL)
    if not math.isfinite(value):
        fail(f"numeric literal {text} is not a finite real number")
    exact = Decimal(text.replace("_", ""))   # the exact decimal written, not the float
    if value == 0 and exact != 0:
        fail(f"numeric literal {text} is out of range")
    return _Node(sympy.Rational(*exact.as_integer_ratio()), value, _REAL)


def _parse(text: object, field: str, symbols: Sequence[sympy.Symbol], source: str) -> _Node:
    builder = _Builder(field, symbols, source)
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        shown = str(text).lower() if isinstance(text, bool) else f"a {type(text).__name__}"
        builder.fail(f"expected a formula (string) or a number, found {shown}")
    if not isinstance(text, str):
        return _exact_number(text, repr(text), builder.fail)
    if len(text) > MAX_LENGTH:
        builder.fail(f"formula too long ({len(text)} characters, at most {MAX_LENGTH})")
    flat = text.replace("\r", " ").replace("\n", " ")   # a formula is one logical line
    stripped = flat.lstrip()   # leading blanks would be an IndentationError
    if not stripped:
        builder.fail("empty formula")
    builder.line = stripped.encode()
    try:
        tree = ast.parse(stripped, mode="eval")
    except SyntaxError as exc:
        column = (exc.offset or 1) + len(flat) - len(stripped)
        builder.fail(f"syntax error at column {column} ({exc.msg})")
    except (ValueError, RecursionError, MemoryError) as exc:
        builder.fail(f"syntax error ({exc})")
    builder.check_size(tree)
    return builder.build(tree.body)


def parse_formula(text: str | int | float, field: str,
                  symbols: Sequence[sympy.Symbol] = THETA,
                  source: str = "<string>") -> sympy.Expr:
    """Parse a formula of a case file into an exact sympy expression.

    Parameters
    ----------
    text : str, int or float
        The formula, e.g. ``"4*cos(2*theta1)"``, or a number read from TOML.
    field : str
        Name of the field for messages, e.g. ``"target.position[2]"``.
    symbols : sequence of sympy.Symbol, optional
        The symbols the formula may use, by name (default :data:`THETA`).
    source : str, optional
        File the formula comes from, the prefix of messages.

    Returns
    -------
    sympy.Expr
        The expression; integers and decimals are exact (``"0.25"`` -> ``1/4``).

    Raises
    ------
    ExpressionError
        One line ``"{source}: {field}: {problem}"``: syntax, unknown symbol or function,
        forbidden construct, too large, or a pure number not finite and real.
    """
    return _parse(text, field, tuple(symbols), source).expr


def parse_constant(value: str | int | float, field: str,
                   source: str = "<string>") -> tuple[float, sympy.Expr]:
    """Parse a number or a formula of constants only (no symbols).

    Parameters
    ----------
    value : str, int or float
        A number, or a formula such as ``"pi/2"`` or ``"1/50"``.
    field, source : str
        As for :func:`parse_formula` (``source`` is optional).

    Returns
    -------
    (float, sympy.Expr)
        The float value and the exact value, e.g. ``(3.14159..., pi)``.

    Raises
    ------
    ExpressionError
        If the value is not admissible or not a finite real number.
    """
    node = _parse(value, field, (), source)
    approx = node.expr.evalf(20)   # more accurate than the float arithmetic of node.value
    return (float(approx) if approx.is_Float else node.value), node.expr


#: Integers beyond this size are evaluated as floats (NumPy has no ufuncs for Python ints).
_LARGEST_EXACT_INT = 2 ** 53


def _dirac_delta(x, *order):
    """The numeric DiracDelta: zero where its argument is not zero, NaN where it is (a crease)."""
    import numpy as np

    x = np.asarray(x, dtype=float)
    return np.where(x == 0, np.nan, 0.0)


def numeric_function(symbols: Sequence[sympy.Symbol], exprs, cse: bool = False) -> Callable:
    """``sympy.lambdify(symbols, exprs, "numpy")`` for growshell's formulas, the one numeric boundary.

    Two things that a whitelisted formula can hold and NumPy cannot evaluate are prepared
    first: integers beyond 2**53 inside functions that SymPy leaves unevaluated
    (``asinh(2**64)``) become floats, and ``DiracDelta`` (the derivatives of ``Abs``, e.g. of
    ``sqrt(theta2**2)``) is zero away from its root and NaN on it, where the surface has a crease.
    """
    def prepare(expr):
        expr = sympy.sympify(expr)
        big = {n: sympy.Float(n) for n in expr.atoms(sympy.Integer) if abs(int(n)) > _LARGEST_EXACT_INT}
        return expr.xreplace(big) if big else expr

    prepared = [prepare(e) for e in exprs] if isinstance(exprs, (list, tuple)) else prepare(exprs)
    return sympy.lambdify(symbols, prepared, modules=[{"DiracDelta": _dirac_delta}, "numpy"], cse=cse)
