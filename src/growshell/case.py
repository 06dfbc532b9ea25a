"""The case file: TOML -> validated, frozen dataclasses.

Schema (a contract with users' scripts; see the README, "Case file")::

    name = "sweet-melon"                 # used in outputs
    [domain]                             # the parameter region Omega_r
    theta1 = [0.0, "pi"]                 # numbers or formulas of constants
    theta2 = [0.0, 4.0]
    [reference]                          # base surface S_r: s(theta1, theta2)
    position = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
    [target]                             # target base surface S: x(theta1, theta2)
    position = ["...", "...", "..."]
    [shell]
    thickness = 0.02                     # 2h
    [change_of_variables]                # optional: eta1, eta2 formulas in theta1, theta2
    [simulation]                         # optional: see SimulationSettings

Formulas are parsed by :mod:`growshell.expressions` (a whitelist, never ``eval``).
Unknown tables or keys are errors.  Every error is a :class:`CaseFileError` (or its
subclass :class:`ExpressionError`) with a one-line message ``"{file}: {field}: {problem}"``.
Geometric validity (singular surfaces, curvature-line nets, thickness against curvature)
is checked by the design, not here.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sympy

from growshell.errors import CaseFileError
from growshell.expressions import parse_constant, parse_formula

__all__ = ["Domain", "ChangeOfVariables", "SimulationSettings", "Case", "load_case", "parse_case"]

_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,100}$")


@dataclass(frozen=True)
class Domain:
    """The parameter region Omega_r = [theta1] x [theta2], numeric and exact bounds."""

    theta1: tuple[float, float]
    theta2: tuple[float, float]
    theta1_exact: tuple[sympy.Expr, sympy.Expr]
    theta2_exact: tuple[sympy.Expr, sympy.Expr]


@dataclass(frozen=True)
class ChangeOfVariables:
    """An analytic change of variables theta -> eta (``Eq:Transformation1``)."""

    eta1: sympy.Expr
    eta2: sympy.Expr


@dataclass(frozen=True)
class SimulationSettings:
    """The ``[simulation]`` table as written; ``None`` where the file is silent.

    Attributes
    ----------
    elements : (int, int, int) or None
        Elements along theta1, theta2 and the thickness.
    order : int or None
        Polynomial order of the finite elements.
    youngs_modulus, poisson_ratio : float or None
    incompressible : bool or None
        Exactly incompressible mixed displacement-pressure formulation.
    path : str or None
        ``"compressible-start"`` or ``"direct"``.
    initial_poisson_ratio : float or None
    max_steps : int or None
    tolerance : float or None
    """

    elements: tuple[int, int, int] | None = None
    order: int | None = None
    youngs_modulus: float | None = None
    poisson_ratio: float | None = None
    incompressible: bool | None = None
    path: str | None = None
    initial_poisson_ratio: float | None = None
    max_steps: int | None = None
    tolerance: float | None = None


@dataclass(frozen=True)
class Case:
    """A validated case file."""

    name: str
    source: str
    domain: Domain
    reference: tuple[sympy.Expr, sympy.Expr, sympy.Expr]
    target: tuple[sympy.Expr, sympy.Expr, sympy.Expr]
    thickness: float
    change_of_variables: ChangeOfVariables | None = None
    simulation: SimulationSettings | None = None


_TABLES = {
    "domain": {"theta1", "theta2"},
    "reference": {"position"},
    "target": {"position"},
    "shell": {"thickness"},
    "change_of_variables": {"eta1", "eta2"},
    "simulation": {f for f in SimulationSettings.__dataclass_fields__},
}
_REQUIRED = ("domain", "reference", "target", "shell")
_PATHS = ("compressible-start", "direct")


class _Reader:
    """Validation helpers bound to one source, for messages ``{source}: {field}: ...``."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, field: str, problem: str) -> None:
        raise CaseFileError(f"{self.source}: {field}: {problem}")

    def table(self, data: dict, name: str, required: bool) -> dict | None:
        if name not in data:
            if required:
                self.fail(f"[{name}]", "missing table")
            return None
        table = data[name]
        if not isinstance(table, dict):
            self.fail(name, f"expected a table [{name}], found {_kind(table)}")
        allowed = _TABLES[name]
        for key in table:
            if key not in allowed:
                self.fail(f"{name}.{key}", f"unknown key '{key}' in [{name}] (allowed: {', '.join(sorted(allowed))})")
        return table

    def key(self, table: dict, tname: str, key: str):
        if key not in table:
            self.fail(f"{tname}.{key}", f"missing key '{key}' in [{tname}]")
        return table[key]

    def interval(self, value, field: str) -> tuple[tuple[float, float], tuple[sympy.Expr, sympy.Expr]]:
        if not isinstance(value, list) or len(value) != 2:
            self.fail(field, f"expected a list of two bounds [lo, hi], found {_show(value)}")
        (lo, lo_exact), (hi, hi_exact) = (
            parse_constant(v, f"{field}[{i}]", source=self.source) for i, v in enumerate(value)
        )
        if not (math.isfinite(lo) and math.isfinite(hi)):
            self.fail(field, f"bounds must be finite, found [{lo:g}, {hi:g}]")
        if not lo < hi:
            self.fail(field, f"reversed or empty interval [{lo:g}, {hi:g}] (expected lo < hi)")
        return (lo, hi), (lo_exact, hi_exact)

    def position(self, table: dict, tname: str) -> tuple[sympy.Expr, sympy.Expr, sympy.Expr]:
        value = self.key(table, tname, "position")
        field = f"{tname}.position"
        if not isinstance(value, list) or len(value) != 3:
            found = f"{len(value)} components" if isinstance(value, list) else _show(value)
            self.fail(field, f"expected 3 components [x, y, z], found {found}")
        return tuple(parse_formula(v, f"{field}[{i}]", source=self.source) for i, v in enumerate(value))

    def positive(self, value, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            self.fail(field, f"expected a positive number, found {_show(value)}")
        number, _ = parse_constant(value, field, source=self.source)
        if not (math.isfinite(number) and number > 0):
            self.fail(field, f"expected a positive number, found {number:g}")
        return number

    def integer(self, value, field: str, minimum: int = 1) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(field, f"expected an integer >= {minimum}, found {_show(value)}")
        if value > 10**6:
            self.fail(field, f"expected an integer <= 1000000, found {value}")
        return value

    def ratio(self, value, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, f"expected a number in (-1, 0.5), found {_show(value)}")
        if not -1.0 < value < 0.5:
            self.fail(field, f"expected a Poisson ratio in (-1, 0.5), found {value:g}")
        return float(value)

    def simulation(self, table: dict) -> SimulationSettings:
        out: dict[str, Any] = {}
        f = "simulation"
        if "elements" in table:
            value = table["elements"]
            if not isinstance(value, list) or len(value) != 3:
                self.fail(f"{f}.elements", f"expected [n_theta1, n_theta2, n_thickness], found {_show(value)}")
            out["elements"] = tuple(self.integer(v, f"{f}.elements[{i}]") for i, v in enumerate(value))
        if "order" in table:
            out["order"] = self.integer(table["order"], f"{f}.order")
        if "max_steps" in table:
            out["max_steps"] = self.integer(table["max_steps"], f"{f}.max_steps")
        for key in ("youngs_modulus", "tolerance"):
            if key in table:
                if isinstance(table[key], str):
                    self.fail(f"{f}.{key}", f"expected a positive number, found {_show(table[key])}")
                out[key] = self.positive(table[key], f"{f}.{key}")
        for key in ("poisson_ratio", "initial_poisson_ratio"):
            if key in table:
                out[key] = self.ratio(table[key], f"{f}.{key}")
        if "incompressible" in table:
            if not isinstance(table["incompressible"], bool):
                self.fail(f"{f}.incompressible", f"expected true or false, found {_show(table['incompressible'])}")
            out["incompressible"] = table["incompressible"]
        if "path" in table:
            if table["path"] not in _PATHS:
                self.fail(f"{f}.path", f"expected one of {', '.join(_PATHS)}, found {_show(table['path'])}")
            out["path"] = table["path"]
        return SimulationSettings(**out)


def _kind(value) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a table"}.get(type(value), type(value).__name__)


def _show(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "a table"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def parse_case(text: str, source: str = "<string>") -> Case:
    """Parse and validate the TOML text of a case file."""
    reader = _Reader(source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise CaseFileError(f"{source}: TOML syntax error: {' '.join(str(error).split())}") from None
    for key in data:
        if key != "name" and key not in _TABLES:
            where = f"[{key}]" if isinstance(data[key], dict) else key
            reader.fail(where, f"unknown {'table' if isinstance(data[key], dict) else 'key'} '{key}' "
                        f"(allowed: name, {', '.join(f'[{t}]' for t in _TABLES)})")
    if "name" not in data:
        reader.fail("name", "missing key 'name'")
    name = data["name"]
    if not isinstance(name, str) or not _NAME.match(name):
        reader.fail("name", f"expected a name of letters, digits, '-', '_' or '.', found {_show(name)}")
    tables = {t: reader.table(data, t, t in _REQUIRED) for t in _TABLES}
    domain_table = tables["domain"]
    (t1, t1_exact), (t2, t2_exact) = (
        reader.interval(reader.key(domain_table, "domain", k), f"domain.{k}") for k in ("theta1", "theta2")
    )
    thickness = reader.positive(reader.key(tables["shell"], "shell", "thickness"), "shell.thickness")
    change = None
    if tables["change_of_variables"] is not None:
        cv = tables["change_of_variables"]
        change = ChangeOfVariables(*(
            parse_formula(reader.key(cv, "change_of_variables", k), f"change_of_variables.{k}", source=source)
            for k in ("eta1", "eta2")
        ))
    simulation = None if tables["simulation"] is None else reader.simulation(tables["simulation"])
    return Case(
        name=name,
        source=source,
        domain=Domain(t1, t2, t1_exact, t2_exact),
        reference=reader.position(tables["reference"], "reference"),
        target=reader.position(tables["target"], "target"),
        thickness=thickness,
        change_of_variables=change,
        simulation=simulation,
    )


def load_case(path: str | Path) -> Case:
    """Read and validate a case file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CaseFileError(f"{path}: no such case file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CaseFileError(f"{path}: cannot read the case file ({error.__class__.__name__})") from None
    return parse_case(text, source=str(path))
