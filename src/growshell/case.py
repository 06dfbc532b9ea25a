"""Case files: a TOML description of one shape-programming problem.

:func:`load_case` and :func:`parse_case` read the schema below (a contract with users:
the names are fixed) into frozen, hashable dataclasses, checking structure and values
only; the geometry and growth modules check regularity, curvature lines, thinness.

.. code-block:: toml

    name = "sweet-melon"                   # [A-Za-z0-9_.-]+, used in file names
    [domain]                               # the parameter region, numbers or constants
    theta1 = [0.0, "pi"]
    theta2 = [0.0, 4.0]
    [reference]                            # base surface s(theta1, theta2)
    position = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
    [target]                               # target base surface x(theta1, theta2)
    position = ["...", "...", "..."]
    [shell]
    thickness = 0.02                       # 2h, a positive number or constant
    placement = "base"                     # optional: the surfaces are the shell's base
                                           # (0 <= Z <= 2h) or "middle" (-h <= Z <= h)
    [growth_path]                          # optional: the targets x_s of a growth history,
    position = ["...", "...", "..."]       # in theta1, theta2 and s; x_0 = reference (up to a
                                           # rigid motion), x_1 = target; selects path = "designed"
    [change_of_variables]                  # optional: eta1, eta2 in theta1, theta2
    eta1 = "asinh(2*theta1)/pi + theta2"
    eta2 = "-asinh(2*theta1)/pi + theta2"
    [simulation]                           # optional, every key optional
    elements = [40, 16, 1]                 # along theta1, theta2, thickness
    order = 3                              # 1..10; max_steps = 50 a positive int
    youngs_modulus = 906512.0              # > 0; tolerance = 1e-8 in (0, 1)
    poisson_ratio = 0.4995                 # in (-1, 0.5); so is initial_poisson_ratio
    incompressible = false
    path = "compressible-start"            # or "direct", "from-target", "designed", "blend"
    path_order = 3                         # of the growth path; load = "linear" or "stretch"
    path_thickness_factor = 5.0            # compressible-start: >= 1
    shape_tolerance = 5e-4                 # verdict: largest RMS shape error / bbox diagonal

The ``[simulation]`` table is read into :class:`growshell.settings.SimulationSettings`
(defaults filled in, the keys written kept in ``given``).

Errors are :class:`~growshell.errors.CaseFileError` (or :class:`ExpressionError`), one
line starting with the source: ``case.toml: shell.thickness: expected a positive number,
found -0.1``.
"""

from __future__ import annotations

import os
import re
import tomllib
from dataclasses import dataclass, field, replace
from typing import Any, NoReturn

import sympy

from growshell.errors import CaseFileError, GrowshellError
from growshell.expressions import S, THETA, THETA1, THETA2, parse_constant, parse_formula
from growshell.geometry.placement import DEFAULT_PLACEMENT, PLACEMENTS, z_bottom
from growshell.mesh_case import DEFAULT_STRETCH_RANGE, is_mesh_case, parse_mesh_case
from growshell.loads import check_formula_supports
from growshell.settings import CASE_KEYS, DEFAULT_THICKNESS_ORDER, THICKNESS_ORDERS, SettingError, SimulationSettings
from growshell.tolerances import TOL

__all__ = ["Domain", "ChangeOfVariables", "SimulationSettings", "Case", "load_case", "parse_case"]

MAX_CASE_BYTES = 1_000_000   #: largest case file read
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,100}")


@dataclass(frozen=True)
class Domain:
    """The parameter region ``[theta1_lo, theta1_hi] x [theta2_lo, theta2_hi]``.

    Attributes
    ----------
    theta1, theta2 : tuple of float
        Numeric bounds ``(lo, hi)`` with ``lo < hi``.
    theta1_exact, theta2_exact : tuple of sympy.Expr
        The same bounds exactly, e.g. ``(0, pi)``.
    """

    theta1: tuple[float, float]
    theta2: tuple[float, float]
    theta1_exact: tuple[sympy.Expr, sympy.Expr]
    theta2_exact: tuple[sympy.Expr, sympy.Expr]


@dataclass(frozen=True)
class ChangeOfVariables:
    """The new parameters ``eta1, eta2`` as functions of ``THETA1, THETA2``."""

    eta1: sympy.Expr
    eta2: sympy.Expr


@dataclass(frozen=True)
class Case:
    """One case file.

    Attributes
    ----------
    name : str
        Name used in output file names.
    source : str
        File path as given, or ``"<string>"``; the prefix of messages.
    domain : Domain
    reference, target : tuple of 3 sympy.Expr
        Base surfaces ``s(theta1, theta2)`` and ``x(theta1, theta2)`` in THETA1, THETA2.
    thickness : float
        The thickness ``2h`` (positive).
    placement : str
        ``[shell] placement``: the surfaces are the shell's ``"base"`` (``0 <= Z <= 2h``, the
        default, the paper's) or its ``"middle"`` (``-h <= Z <= h``;
        :mod:`growshell.geometry.placement`).
    change_of_variables : ChangeOfVariables or None
    simulation : SimulationSettings or None
        With a ``[growth_path]`` and no ``path`` key, ``path = "designed"``.
    growth_path : tuple of 3 sympy.Expr or None
        The targets ``x_s(theta1, theta2)`` of a growth history in THETA1, THETA2 and
        :data:`growshell.expressions.S` (checked by :mod:`growshell.growth.history`).
    thickness_order : str
        ``[design] thickness_order``: ``"exact"`` (default: ``G^T G`` the target shell
        metric at every Z, :mod:`growshell.growth.exact_thickness`) or ``"first"`` (the
        paper's, first order in Z).
    z_samples : int
        ``[design] z_samples``: values of Z in ``growth_z.csv`` (``0 .. 2h``, at least 3).
    stretch_range : tuple of 2 float
        ``[design] stretch_range``: the plausible principal growth stretches of ``G0``
        (default :data:`growshell.mesh_case.DEFAULT_STRETCH_RANGE`, ``[0.1, 10]``); outside it
        the design fails its check ``stretch_range``.
    text : str
        The TOML source the case was parsed from (set by :func:`parse_case`; saved as
        ``case.toml`` beside a design, so that ``Design.read`` gets the case back).  Not
        part of equality or the repr.
    """

    #: The kind of case (a mesh case's is ``"mesh"``): the axis along which design and simulation differ.
    kind = "formula"

    name: str
    source: str
    domain: Domain
    reference: tuple[sympy.Expr, sympy.Expr, sympy.Expr]
    target: tuple[sympy.Expr, sympy.Expr, sympy.Expr]
    thickness: float
    change_of_variables: ChangeOfVariables | None = None
    simulation: SimulationSettings | None = None
    growth_path: tuple[sympy.Expr, sympy.Expr, sympy.Expr] | None = None
    thickness_order: str = DEFAULT_THICKNESS_ORDER
    z_samples: int = 3
    stretch_range: tuple[float, float] = DEFAULT_STRETCH_RANGE
    text: str = field(default="", compare=False, repr=False)
    placement: str = DEFAULT_PLACEMENT

    @property
    def z_bottom(self) -> float:
        """The Z of the shell's bottom face: 0 (``placement = "base"``) or ``-h`` (``"middle"``)."""
        return z_bottom(self.thickness, self.placement)


_TABLES = {"domain": ("theta1", "theta2"), "reference": ("position",),
           "target": ("position",), "shell": ("thickness", "placement"),
           "change_of_variables": ("eta1", "eta2"), "growth_path": ("position",),
           "design": ("thickness_order", "z_samples", "stretch_range"), "simulation": CASE_KEYS}
_OPTIONAL = ("change_of_variables", "growth_path", "design", "simulation")
_PARTIAL = ("simulation", "design", "shell")   # tables whose keys are all optional
#: tables kept as read, checked by the module that uses them (``[fabrication]``: growshell.fabrication.settings)
_LATER = ("fabrication",)


def _show(value: Any) -> str:
    """A TOML value as a user wrote it, short and on one line."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (str, int, float, list)):
        text = repr(value)
        return text if len(text) <= 60 else text[:57] + "..."
    return f"a {type(value).__name__}"   # TOML dates and times


class _Reader:
    """Validates the parsed TOML document of one case file."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, message: str) -> NoReturn:
        raise CaseFileError(" ".join(f"{self.source}: {message}".splitlines()))

    def table(self, doc: dict, name: str) -> dict | None:
        """The table ``[name]`` (None if optional and absent), keys checked."""
        if name not in doc:
            if name in _OPTIONAL:
                return None
            self.fail(f"missing table [{name}]")
        table, allowed = doc[name], _TABLES[name]
        if not isinstance(table, dict):
            self.fail(f"{name}: expected a table [{name}], found {_show(table)}")
        for key in table:
            if key not in allowed:
                self.fail(f"unknown key {key!r} in [{name}] (allowed: {', '.join(allowed)})")
        if name not in _PARTIAL:
            for key in allowed:
                if key not in table:
                    self.fail(f"missing key {key!r} in [{name}]")
        return table

    def name(self, doc: dict) -> str:
        if "name" not in doc:
            self.fail("missing key 'name' (a name for the outputs, e.g. name = \"melon\")")
        name = doc["name"]
        if not isinstance(name, str) or not _NAME.fullmatch(name) or set(name) == {"."}:
            self.fail("name: expected 1 to 100 letters, digits, '_', '.' or '-' (it is used "
                      f"in file names), found {_show(name)}")
        return name

    def interval(self, value: Any, field: str) -> tuple[tuple[float, float], tuple]:
        if not isinstance(value, list) or len(value) != 2:
            self.fail(f"{field}: expected a list of two numbers [lo, hi], found {_show(value)}")
        (lo, lo_exact), (hi, hi_exact) = (
            parse_constant(v, f"{field}[{i}]", self.source) for i, v in enumerate(value))
        if not lo < hi:
            self.fail(f"{field}: reversed or empty interval [{lo!r}, {hi!r}]")
        if max(abs(lo), abs(hi)) > TOL.max_parameter:
            self.fail(f"{field}: expected bounds of magnitude at most {TOL.max_parameter:g}, found [{lo:g}, {hi:g}]")
        return (lo, hi), (lo_exact, hi_exact)

    def position(self, value: Any, field: str, symbols=THETA) -> tuple[sympy.Expr, sympy.Expr, sympy.Expr]:
        if not isinstance(value, list) or len(value) != 3:
            self.fail(f"{field}: expected a list of 3 formulas [x, y, z], found {_show(value)}")
        return tuple(parse_formula(v, f"{field}[{i}]", symbols, self.source)
                     for i, v in enumerate(value))

    def growth_path(self, table: dict | None, sim: SimulationSettings | None):
        """The ``[growth_path]`` positions, and the settings with the path it selects."""
        path = None if sim is None or "path" not in sim.given else sim.path
        if table is None:
            if path == "designed":
                self.fail("simulation.path: \"designed\" needs a [growth_path] table with position = "
                          "[x, y, z] in theta1, theta2 and s")
            return None, sim
        position = self.position(table["position"], "growth_path.position", (THETA1, THETA2, S))
        if path is None:
            sim = replace(sim or SimulationSettings(), path="designed")
        return position, sim

    def positive(self, value: Any, field: str) -> float:
        number = None
        if isinstance(value, (str, int, float)) and not isinstance(value, bool):
            number = parse_constant(value, field, self.source)[0]
        if number is None or not number > 0:
            shown = _show(value) + (f" (= {number!r})" if isinstance(value, str) else "")
            self.fail(f"{field}: expected a positive number, found {shown}")
        return number

    def simulation(self, table: dict) -> SimulationSettings:
        """The ``[simulation]`` table: :meth:`SimulationSettings.from_table` validates it."""
        try:
            return SimulationSettings.from_table(table)
        except SettingError as exc:
            self.fail(f"simulation.{exc.key}: expected {exc.expected}, found {_show(exc.value)}")
        except GrowshellError as exc:
            self.fail(str(exc))

    def case(self, doc: dict, base: str = "."):
        if is_mesh_case(doc):
            return parse_mesh_case(doc, self, base)
        for key in doc:
            if key != "name" and key not in _TABLES and key not in _LATER:
                what = f"table [{key}]" if isinstance(doc[key], dict) else f"key {key!r}"
                later = " ([material] is reserved for a later version)" * (key == "material")
                self.fail(f"unknown top-level {what} (allowed: name, "
                          f"{', '.join(f'[{t}]' for t in _TABLES)}){later}")
        name = self.name(doc)
        domain = self.table(doc, "domain")
        (t1, t1x), (t2, t2x) = (self.interval(domain[k], f"domain.{k}")
                                for k in ("theta1", "theta2"))
        reference = self.position(self.table(doc, "reference")["position"], "reference.position")
        target = self.position(self.table(doc, "target")["position"], "target.position")
        shell = self.table(doc, "shell")
        if "thickness" not in shell:
            self.fail("missing key 'thickness' in [shell]")
        thickness, placement = self.positive(shell["thickness"], "shell.thickness"), self.placement(shell)
        cov, sim = self.table(doc, "change_of_variables"), self.table(doc, "simulation")
        if cov is not None:
            cov = ChangeOfVariables(*(parse_formula(
                cov[k], f"change_of_variables.{k}", THETA, self.source) for k in ("eta1", "eta2")))
        sim = None if sim is None else self.simulation(sim)
        if sim is not None and "layers" in sim.given:
            self.fail("simulation.layers: only for mesh cases (a formula case has elements = [n1, n2, layers])")
        if sim is not None and (sim.supports.held or sim.loads.any):
            self.held_and_loaded(sim, reference, (t1, t2))
        history, sim = self.growth_path(self.table(doc, "growth_path"), sim)
        order, z_samples = self.design_options(self.table(doc, "design"))
        self.later_table(doc, "fabrication")
        return Case(name, self.source, Domain(t1, t2, t1x, t2x), reference, target, thickness,
                    change_of_variables=cov, simulation=sim, growth_path=history, thickness_order=order,
                    z_samples=z_samples, stretch_range=self.stretch_range(self.table(doc, "design")),
                    placement=placement)

    def later_table(self, doc: dict, name: str) -> dict | None:
        """A table of :data:`_LATER` as read (None when absent); its keys are checked where it is used
        (from the case's ``text``)."""
        table = doc.get(name)
        if table is not None and not isinstance(table, dict):
            self.fail(f"{name}: expected a table [{name}], found {_show(table)}")
        return table

    def placement(self, shell: dict) -> str:
        """``[shell] placement``: ``"base"`` (the default) or ``"middle"`` (both kinds)."""
        value = shell.get("placement", DEFAULT_PLACEMENT)
        if value not in PLACEMENTS:
            self.fail(f"shell.placement: expected one of {', '.join(map(repr, PLACEMENTS))} (the surfaces are the "
                      f"shell's base, 0 <= Z <= 2h, or its mid-surface, -h <= Z <= h), found {_show(value)}")
        return value

    def held_and_loaded(self, sim: SimulationSettings, reference, domain) -> None:
        """``[simulation.supports]`` and ``[simulation.loads]`` against the domain and the
        reference (:func:`growshell.loads.check_formula_supports`)."""
        from growshell.geometry.surface import is_closed_in_theta1

        try:
            check_formula_supports(sim.supports, sim.loads, domain, is_closed_in_theta1(reference, domain))
        except SettingError as exc:
            self.fail(f"simulation.{exc.key}: expected {exc.expected}, found {_show(exc.value)}")
        except GrowshellError as exc:
            self.fail(str(exc))

    def design_options(self, table: dict | None) -> tuple[str, int]:
        """``[design] thickness_order`` (``"exact"``, the default, or ``"first"``) and ``z_samples`` (an int >= 3)."""
        table = table or {}
        order = table.get("thickness_order", DEFAULT_THICKNESS_ORDER)
        if order not in THICKNESS_ORDERS:
            self.fail(f"design.thickness_order: expected one of {', '.join(map(repr, THICKNESS_ORDERS))}, "
                      f"found {_show(order)}")
        z = table.get("z_samples", 3)
        if isinstance(z, bool) or not isinstance(z, int) or not 3 <= z <= 1001:
            self.fail(f"design.z_samples: expected an integer in 3..1001, found {_show(z)}")
        return order, z

    def stretch_range(self, table: dict | None) -> tuple[float, float]:
        """``[design] stretch_range = [lo, hi]``: two positive numbers, ``lo < hi`` (both kinds)."""
        value = (table or {}).get("stretch_range", list(DEFAULT_STRETCH_RANGE))
        numbers = (value if isinstance(value, list) and len(value) == 2
                   and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value) else None)
        if numbers is None or not (0 < numbers[0] < numbers[1] < float("inf")):
            self.fail(f"design.stretch_range: expected two positive numbers [lo, hi] with lo < hi (the plausible "
                      f"principal growth stretches, default [{DEFAULT_STRETCH_RANGE[0]:g}, "
                      f"{DEFAULT_STRETCH_RANGE[1]:g}]), found {_show(value)}")
        return float(numbers[0]), float(numbers[1])


def parse_case(text: str, source: str = "<string>", base: str | None = None):
    """Parse the text of a case file.

    Parameters
    ----------
    text : str
        TOML text following the schema of this module.
    source : str, optional
        Where the text comes from, the prefix of every message.
    base : str, optional
        The directory the mesh files of a mesh case are relative to (default: the
        directory of ``source``, the current one for ``"<string>"``).

    Returns
    -------
    Case or growshell.mesh_case.MeshCase
        A :class:`~growshell.mesh_case.MeshCase` when ``[target]`` has a ``mesh``.

    Raises
    ------
    CaseFileError
        For TOML syntax errors (with line and column), missing or unknown tables and
        keys and bad values; :class:`~growshell.errors.ExpressionError` for formulas.
    """
    if not isinstance(text, str):
        raise TypeError(f"parse_case expects a str, not {type(text).__name__}")
    reader = _Reader(source)
    if len(text) > MAX_CASE_BYTES:
        reader.fail(f"case file too large (more than {MAX_CASE_BYTES} characters)")
    try:
        doc = tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        reader.fail(f"TOML syntax error: {exc}")
    if base is None:
        base = os.path.dirname(source) if source != "<string>" else "."
    return replace(reader.case(doc, base or "."), text=text)


def load_case(path: str | os.PathLike) -> Case:
    """Read and parse a case file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file (UTF-8).  Messages name it as given.

    Returns
    -------
    Case

    Raises
    ------
    CaseFileError
        If the file cannot be read, is not UTF-8 text, or is not a valid case file
        (see :func:`parse_case`).
    """
    reader = _Reader(os.fsdecode(path))
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_CASE_BYTES + 1)
    except OSError as exc:
        reader.fail(f"cannot read case file: {exc.strerror or exc}")
    if len(data) > MAX_CASE_BYTES:
        reader.fail(f"case file too large (more than {MAX_CASE_BYTES} bytes)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        reader.fail(f"not a UTF-8 text file (invalid byte at offset {exc.start})")
    return parse_case(text, reader.source)
