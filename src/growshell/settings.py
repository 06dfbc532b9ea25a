"""The settings of a forward simulation: one frozen dataclass, validated once (no NGSolve here).

:class:`SimulationSettings` holds every knob of :func:`growshell.fem.simulate_growth`; the
``[simulation]`` table of a case file sets the subset :data:`CASE_KEYS`
(:meth:`SimulationSettings.from_table`), keyword overrides set any field
(:func:`settings_from_case`).  A bad value raises :class:`SettingError`, one line
``simulation.order: expected an integer in 1..10, found 0``; the case reader prefixes
the file name.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass, field, fields, replace
from typing import Any, Callable, Mapping, NamedTuple

from growshell.errors import GrowshellError, SettingError
from growshell.loads import Loads, Supports

__all__ = ["SimulationSettings", "SettingError", "settings_from_case", "DEFAULTS", "PATHS", "HISTORY_PATHS", "LOADS",
           "SOLVERS",
           "CASE_KEYS", "THICKNESS_ORDERS", "DEFAULT_THICKNESS_ORDER", "parse_size"]

#: ``[design] thickness_order``: the paper's first order in Z (``Eq:GT1``, ``Eq:GT2``: a thick
#: shell keeps an O(Z^2) remainder), or exact at every Z (:mod:`growshell.growth.exact_thickness`).
THICKNESS_ORDERS = ("first", "exact")
#: The default: exact, whose ``G0``, ``G1`` (value and Z-derivative at Z = 0) are the paper's.
DEFAULT_THICKNESS_ORDER = "exact"

#: Load paths: ``"compressible-start"`` grows with a compressible law (Poisson ratio
#: ``initial_poisson_ratio``) and then re-solves the fully grown state with the requested law;
#: ``"direct"`` uses the requested law on every load step; ``"from-target"`` takes no growth
#: path: it starts at full growth from the designed target shell ``x + Z n_t`` and solves for
#: the equilibrium nearby (is the target a stress-free equilibrium of the design, and how far
#: from it does the shell settle?), which says nothing about the state the growth reaches.
#: ``"designed"`` follows the case's growth history ``[growth_path]`` (each load step grows the
#: shell into the designed stress-free x_s + Z n_s, which is also the step's predictor);
#: ``"blend"`` the same for the straight blend ``(1 - s) s(theta) + s x(theta)`` where it is regular.
PATHS = ("compressible-start", "direct", "from-target", "designed", "blend")
#: The paths that follow a growth history.
HISTORY_PATHS = ("designed", "blend")

#: Load ramps of the growth: ``"linear"`` ramps ``G_s = I + s (G - I)`` (the paper's);
#: ``"stretch"`` ramps ``U_s = I + s (U - I)`` with ``U = sqrt(G^T G)``: the same end state
#: for isotropic laws, without the spurious shrinking of ``I + s (G - I)`` when ``G`` holds
#: a large rotation (the general case, ``Eq:GT2``: ``G = Q^T G1 F0``).
LOADS = ("linear", "stretch")

#: Linear solvers of the Newton steps: ``"direct"`` (sparse Cholesky of the condensed
#: Hessian), ``"iterative"`` (BDDC-preconditioned CG, an inexact Newton method: less memory),
#: ``"auto"`` (direct unless its estimated peak memory exceeds the limit and the iterative
#: one's does not: :func:`growshell.fem.pipeline.cost.choose_solver`).
SOLVERS = ("direct", "iterative", "auto")

#: The keys of the ``[simulation]`` table of a case file.
CASE_KEYS = ("elements", "order", "youngs_modulus", "poisson_ratio", "incompressible", "path",
             "initial_poisson_ratio", "max_steps", "tolerance", "path_order", "path_thickness_factor", "load",
             "shape_tolerance", "layers", "supports", "loads", "max_memory", "solver")


def _integer(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


class _Check(NamedTuple):
    """What a setting must be: in words, as a predicate, and the type it is stored as."""

    expected: str
    ok: Callable[[Any], bool]
    convert: Callable[[Any], Any] = lambda v: v


def _int_in(lo, hi=None) -> _Check:
    text = f"an integer in {lo}..{hi}" if hi is not None else f"an integer >= {lo}"
    return _Check(text, lambda v: _integer(v) and v >= lo and (hi is None or v <= hi), int)


def _number(text: str, ok: Callable[[float], bool]) -> _Check:
    return _Check(text, lambda v: _real(v) and ok(v), float)


def _one_of(*choices) -> _Check:
    return _Check(f"one of {', '.join(map(repr, choices))}", lambda v: v in choices)


_MIB = 2 ** 20
#: Memory units: K, M, G, T (and KiB ...) binary, KB, MB, GB, TB decimal, B bytes; none: MiB.
_UNITS = {"": 1.0, "B": 1.0 / _MIB, "K": 1.0 / 1024, "KIB": 1.0 / 1024, "KB": 1e3 / _MIB,
          "M": 1.0, "MIB": 1.0, "MB": 1e6 / _MIB, "G": 1024.0, "GIB": 1024.0, "GB": 1e9 / _MIB,
          "T": 1024.0 ** 2, "TIB": 1024.0 ** 2, "TB": 1e12 / _MIB}
_SIZE = re.compile(r"([0-9]+(?:\.[0-9]*)?)([A-Za-z]*)")
_SIZE_TEXT = "a positive size such as \"6G\", \"6000M\" or \"512MiB\" (a number: MiB)"


def _size_mib(value) -> float | None:
    """A memory size in MiB, or None where ``value`` is none: a positive number (MiB) or a
    text ``NUMBER[UNIT]``."""
    if _real(value):
        return float(value) if value > 0 else None
    if not isinstance(value, str):
        return None
    match = _SIZE.fullmatch(value.strip())
    unit = match.group(2).upper() if match else None
    if unit not in _UNITS or float(match.group(1)) <= 0:
        return None
    return float(match.group(1)) * _UNITS[unit]


def parse_size(text, name: str = "--max-memory") -> float:
    """A memory size in MiB from ``"6G"``, ``"6000M"``, ``"512MiB"``, ``"2GB"`` or a number (MiB);
    raises :class:`GrowshellError` naming ``name`` (one line)."""
    value = _size_mib(text)
    if value is None:
        raise GrowshellError(f"{name}: expected {_SIZE_TEXT}, found {text!r}")
    return value


_BOOL = _Check("true or false", lambda v: isinstance(v, bool))
_POSITIVE = _number("a positive number", lambda x: x > 0)
_RATIO = _number("a number in (-1, 0.5)", lambda x: -1 < x < 0.5)
_FRACTION = _number("a number in (0, 1)", lambda x: 0 < x < 1)

#: field -> its check; ``None`` is admitted for the fields whose default is None.
_CHECKS: dict[str, _Check] = {
    "order": _int_in(1, 10), "path_order": _int_in(1, 10), "youngs_modulus": _POSITIVE,
    "poisson_ratio": _RATIO, "initial_poisson_ratio": _RATIO, "incompressible": _BOOL,
    "layers": _int_in(1, 16), "path": _one_of(*PATHS), "load": _one_of(*LOADS), "max_steps": _int_in(1),
    "tolerance": _FRACTION, "step_tolerance": _FRACTION, "shape_tolerance": _POSITIVE,
    "path_thickness_factor": _number("a number >= 1", lambda x: x >= 1),
    "pressure_order": _int_in(0, 10), "penalty_factor": _POSITIVE, "threads": _int_in(1),
    "max_newton": _int_in(1), "initial_step": _FRACTION, "max_step": _number("a number in (0, 1]", lambda x: 0 < x <= 1),
    "min_step": _FRACTION, "record_states": _BOOL, "compile": _one_of("real", "plain", "none"),
    "predictor_order": _int_in(0, 2), "final_formulation": _one_of("mixed", "displacement"),
    "final_augmented": _BOOL, "path_coarsening": _number("a number in (0, 1]", lambda x: 0 < x <= 1),
    "max_memory": _Check(_SIZE_TEXT, lambda v: _size_mib(v) is not None, _size_mib),
    "solver": _one_of(*SOLVERS),
}
_ELEMENTS = "a list of 3 positive integers (along theta1, theta2, thickness)"


def _check_elements(key: str, value):
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise SettingError(key, _ELEMENTS, value)
    for i, n in enumerate(value):
        if not (_integer(n) and n >= 1):
            raise SettingError(f"{key}[{i}]", "a positive integer", n)
    return tuple(int(n) for n in value)


@dataclass(frozen=True)
class SimulationSettings:
    """Settings of a forward simulation; :data:`CASE_KEYS` are the ``[simulation]`` keys.

    Attributes
    ----------
    elements : (n1, n2, n3) or None
        Hexahedra along theta1, theta2 and through the thickness.  ``None`` chooses them
        from the target (turning of its normal and variation of its metric), see
        :func:`growshell.fem.discretisations.box.auto_elements`.
    order : int
        Polynomial order of the displacement (>= 3 advised: order 2 locks in bending).  Not
        set (``given``), a mesh case of more than 2000 faces runs at order 2
        (:func:`growshell.fem.pipeline.cost.order_by_size`).
    youngs_modulus, poisson_ratio : float
        The compressible neo-Hookean law ``W = mu/2 (I1 - 3 - 2 ln J) + lam/2 (ln J)^2``.
    incompressible : bool
        Exactly incompressible neo-Hookean, ``W = mu/2 (I1 - 3 - 2 ln J)`` with ``ln J = 0``
        enforced by a discontinuous pressure (mixed formulation); ``poisson_ratio`` unused.
    path : str
        One of :data:`PATHS`.
    initial_poisson_ratio : float
        Poisson ratio of the growth path for ``"compressible-start"``.
    max_steps : int
        Largest number of load steps (tried steps, cut-backs included).
    tolerance : float
        Final convergence: the pure Newton correction, RMS over the shell, relative to the
        target's bounding-box diagonal (``final.correction_tolerance`` in simulation.json).
    shape_tolerance : float
        The verdict: a simulation passes when its RMS shape error (relative to the
        bounding-box diagonal) is at most this and its final solve converged.
    layers : int
        Mesh cases: prism layers through the thickness (formula cases: ``elements[2]``).
    supports : growshell.loads.Supports
        ``[simulation.supports]``: the clamped edges, held at the target shell (none: three
        base vertices remove the rigid motions).
    loads : growshell.loads.Loads
        ``[simulation.loads]``: gravity and density, a follower pressure, the load ramp.
    max_memory : float or None
        The most memory (MiB) the simulation may take; its estimate is refused above the
        smaller of this and the machine's available memory (a text ``"6G"``, ``"6000M"`` is
        read as such; None: the available memory only).
    solver : str
        One of :data:`SOLVERS`: the linear solver of the Newton steps; ``"auto"`` (the
        default) takes the direct one unless its estimated peak memory exceeds the limit of
        ``max_memory`` and the iterative one's does not (the choice and its reason are in
        simulation.json's ``solver``).
    given : frozenset of str
        The keys a case file (or :func:`settings_from_case`) set explicitly; not compared.
    """

    elements: tuple[int, int, int] | None = None
    order: int = 4
    youngs_modulus: float = 906512.0
    poisson_ratio: float = 0.4995
    incompressible: bool = False
    path: str = "compressible-start"
    initial_poisson_ratio: float = 0.0
    max_steps: int = 400
    tolerance: float = 1e-10
    path_order: int | None = None       # polynomial order of the growth path (None: min(3, order))
    path_thickness_factor: float = 5.0  # compressible-start: grow a c times thicker shell first (1: off)
    load: str = "linear"                # "linear" (G_s = I + s (G - I)) or "stretch" (U_s, U = sqrt(G^T G))
    shape_tolerance: float = 5e-4       # verdict: largest RMS shape error (of the bbox diagonal)
    layers: int = 1                     # mesh cases: prism layers through the thickness
    supports: Supports = Supports()     # [simulation.supports]
    loads: Loads = Loads()              # [simulation.loads]
    max_memory: float | None = None     # MiB ("6G" in a case file); None: the available memory
    solver: str = "auto"                # "direct", "iterative" or "auto" (by the memory estimate)
    # --- not in the case file ---
    step_tolerance: float = 3e-4        # convergence of intermediate load steps (relative)
    pressure_order: int | None = None   # mixed formulation: order of the pressure (None: order - 2)
    penalty_factor: float = 10.0        # augmented Lagrangian: penalty / mu
    threads: int = 2
    max_newton: int = 25                # Newton iterations per load step (final solve: 4 x)
    initial_step: float = 0.01
    max_step: float = 0.25
    min_step: float = 1e-5
    record_states: bool = True          # keep the growth stages for the PVD/PNG outputs
    compile: str = "real"               # coefficient functions: "real" (C++), "plain" or "none"
    path_elements: tuple | None = None  # mesh of the growth path (None: from path_coarsening)
    predictor_order: int = 1            # load-step predictor: 0 none, 1 secant, 2 quadratic
    final_formulation: str | None = None  # "mixed" / "displacement" (None: mixed from nu >= 0.45)
    final_augmented: bool = True        # mixed final solve by augmented Lagrangian (else plain Newton)
    path_coarsening: float = 0.5        # compressible-start: growth path on ceil(c n) elements (1: final mesh)
    given: frozenset = field(default=frozenset(), compare=False, repr=False)

    def __post_init__(self):
        for name in ("elements", "path_elements"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _check_elements(name, value))
        for name, check in _CHECKS.items():
            value = getattr(self, name)
            if value is None and _DEFAULT_NONE.get(name):
                continue
            if not check.ok(value):
                raise SettingError(name, check.expected, value)
            object.__setattr__(self, name, check.convert(value))
        if self.incompressible and self.final_formulation == "displacement":
            raise SettingError("final_formulation", "\"mixed\" for an incompressible material",
                               self.final_formulation)
        for name, kind in (("supports", Supports), ("loads", Loads)):
            value = getattr(self, name)
            if isinstance(value, Mapping):
                object.__setattr__(self, name, kind.from_table(value))
            elif not isinstance(value, kind):
                raise SettingError(name, f"a table [simulation.{name}]", value)
        object.__setattr__(self, "given", frozenset(self.given))

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> "SimulationSettings":
        """The settings of a ``[simulation]`` table (keys :data:`CASE_KEYS`, defaults elsewhere)."""
        unknown = [key for key in table if key not in CASE_KEYS]
        if unknown:
            raise GrowshellError(f"unknown key {unknown[0]!r} in [simulation] (allowed: {', '.join(CASE_KEYS)})")
        return cls(**dict(table), given=frozenset(table))

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2 * (1 + self.poisson_ratio))

    def lame(self, nu: float | None = None) -> tuple[float, float]:
        """``(mu, lambda)`` for Poisson ratio ``nu`` (default: ``poisson_ratio``) at fixed mu."""
        mu = self.shear_modulus
        nu = self.poisson_ratio if nu is None else nu
        return mu, 2 * mu * nu / (1 - 2 * nu)

    def as_dict(self) -> dict:
        """The fields (``given`` excepted), tuples as lists: JSON-ready."""
        def plain(v):
            return list(v) if isinstance(v, tuple) else v.as_dict() if isinstance(v, (Supports, Loads)) else v

        return {f.name: plain(getattr(self, f.name)) for f in fields(self) if f.name != "given"}


_DEFAULT_NONE = {f.name: f.default is None for f in fields(SimulationSettings)}
_FIELDS = frozenset(f.name for f in fields(SimulationSettings)) - {"given"}

DEFAULTS = SimulationSettings()


def settings_from_case(case_settings=None, **overrides) -> SimulationSettings:
    """The settings of a case's ``[simulation]`` table with keyword ``overrides``.

    Parameters
    ----------
    case_settings : SimulationSettings, mapping of [simulation] keys, or None
        ``Case.simulation`` (None: the defaults :data:`DEFAULTS`).
    **overrides
        Any :class:`SimulationSettings` field; ``None`` values are ignored.

    Raises
    ------
    SettingError, GrowshellError
        A bad value (``simulation.<key>: expected ..., found ...``) or an unknown name.
    """
    if case_settings is None:
        base = DEFAULTS
    elif isinstance(case_settings, SimulationSettings):
        base = case_settings
    else:
        base = SimulationSettings.from_table({k: v for k, v in dict(case_settings).items() if v is not None})
    for key in overrides:
        if key not in _FIELDS:
            raise GrowshellError(f"simulation.{key}: unknown setting (known: {', '.join(sorted(_FIELDS))})")
    values = {k: v for k, v in overrides.items() if v is not None}
    return replace(base, **values, given=base.given | frozenset(values)) if values else base
