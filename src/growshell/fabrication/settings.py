"""The ``[fabrication]`` table of a case file: :class:`FabricationSettings`.

```toml
[fabrication]
layers = 2                      # equal layers through 2h
growth = "orthotropic"          # or "isotropic": one stretch per point and layer
stretch_along = [0.58, 1.0]     # bounds along the layer's direction
stretch_across = [1.0, 1.08]    # bounds across it ("isotropic": stretch = [a, b])
spacing = 0.4                   # print-path spacing, in the case's length unit
projection = "moments"          # or "average": the layers' plain averages of G(Z)
optimise = true                 # improve the projected program by the FE equilibrium (verified runs)
max_iterations = 8              # Levenberg-Marquardt iterations of the improvement (0: none)
degree = 2                      # degree of the smooth correction fields per layer
```

The case readers accept the table (a table, its keys unread); it is read from the case's
TOML text (:func:`case_table`) and checked here, once, by :func:`fabrication_settings`.  Every error is one line naming the key,
``fabrication.KEY``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from typing import Any

from growshell.errors import CaseFileError

__all__ = ["FabricationSettings", "FABRICATION_KEYS", "GROWTH_KINDS", "PROJECTIONS", "fabrication_settings",
           "case_table", "settings_of_case"]

#: The kinds of in-plane growth a layer can be programmed with.
GROWTH_KINDS = ("orthotropic", "isotropic")
#: How a layer's growth is taken from the design's G(Z) (:mod:`growshell.fabrication.program`).
PROJECTIONS = ("moments", "average")
#: The keys of ``[fabrication]``.
FABRICATION_KEYS = ("layers", "growth", "stretch", "stretch_along", "stretch_across", "spacing", "projection",
                    "optimise", "max_iterations", "degree")
#: The most layers a program may have (the FE mesh has a prism layer or element per layer).
MAX_LAYERS = 16
#: The most Levenberg-Marquardt iterations and the largest degree of the correction fields.
MAX_ITERATIONS, MAX_DEGREE = 100, 8


@dataclass(frozen=True)
class FabricationSettings:
    """A layered program's limits.

    Attributes
    ----------
    layers : int
        Equal layers through the thickness ``2h`` (1 .. 16).
    growth : str
        ``"orthotropic"`` (two stretches per point and layer, along and across the layer's
        direction) or ``"isotropic"`` (one stretch).
    stretch_along, stretch_across : (lo, hi)
        The bounds of each stretch, ``0 < lo <= hi`` (``"isotropic"``: both the ``stretch``
        bounds).
    spacing : float or None
        The distance between print paths; None: 1/20 of the reference's bounding-box diagonal.
    projection : str
        ``"moments"`` (the layer averages of ``G(Z)`` corrected to its exact first moment in Z)
        or ``"average"`` (the plain averages).
    optimise : bool
        Improve the projected program by the FE equilibrium of the layered shell
        (:mod:`growshell.fabrication.optimise`) when it is verified.
    max_iterations : int
        The most Levenberg-Marquardt iterations of the improvement (0 .. 100; 0: none).
    degree : int
        The largest degree per direction of the smooth correction fields (0 .. 8).
    """

    layers: int = 2
    growth: str = "isotropic"
    stretch_along: tuple[float, float] = (0.5, 2.0)
    stretch_across: tuple[float, float] = (0.5, 2.0)
    spacing: float | None = None
    projection: str = "moments"
    optimise: bool = True
    max_iterations: int = 8
    degree: int = 2

    @property
    def isotropic(self) -> bool:
        return self.growth == "isotropic"

    def spacing_for(self, diagonal: float) -> float:
        """The path spacing for a reference of bounding-box diagonal ``diagonal``."""
        return float(self.spacing) if self.spacing is not None else float(diagonal) / 20.0

    def as_dict(self) -> dict:
        """JSON-ready, as in ``fabrication.json``."""
        out: dict[str, Any] = {"layers": self.layers, "growth": self.growth}
        if self.isotropic:
            out["stretch"] = list(self.stretch_along)
        else:
            out["stretch_along"], out["stretch_across"] = list(self.stretch_along), list(self.stretch_across)
        out["spacing"], out["projection"] = self.spacing, self.projection
        out["optimise"], out["max_iterations"], out["degree"] = self.optimise, self.max_iterations, self.degree
        return out


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _fail(source: str, key: str, message: str):
    prefix = f"{source}: " if source else ""
    raise CaseFileError(" ".join(f"{prefix}fabrication.{key}: {message}".splitlines()))


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _bounds(value: Any, key: str, source: str) -> tuple[float, float]:
    numbers = [_number(v) for v in value] if isinstance(value, (list, tuple)) and len(value) == 2 else None
    if numbers is None or None in numbers:
        _fail(source, key, f"expected two numbers [lo, hi], found {_show(value)}")
    lo, hi = numbers
    if not (0 < lo <= hi):
        _fail(source, key, f"expected bounds with 0 < lo <= hi, found [{lo:g}, {hi:g}]")
    return lo, hi


def fabrication_settings(table: dict | None, source: str = "", **overrides) -> FabricationSettings:
    """The checked settings of a ``[fabrication]`` table (None: the defaults of
    :class:`FabricationSettings`), keys of ``overrides`` replacing the table's.

    Raises
    ------
    CaseFileError
        One line ``SOURCE: fabrication.KEY: expected ..., found ...``.
    """
    if table is not None and not isinstance(table, dict):
        _fail(source, "table", f"expected a table [fabrication], found {_show(table)}")
    merged = {**(table or {}), **{k: v for k, v in overrides.items() if v is not None}}
    for key in merged:
        if key not in FABRICATION_KEYS:
            _fail(source, key, f"unknown key (allowed: {', '.join(FABRICATION_KEYS)})")
    settings = FabricationSettings()
    layers = merged.get("layers", settings.layers)
    if isinstance(layers, bool) or not isinstance(layers, int) or not 1 <= layers <= MAX_LAYERS:
        _fail(source, "layers", f"expected an integer in 1..{MAX_LAYERS}, found {_show(layers)}")
    growth = merged.get("growth", settings.growth)
    if growth not in GROWTH_KINDS:
        _fail(source, "growth", f"expected one of {', '.join(map(repr, GROWTH_KINDS))}, found {_show(growth)}")
    if growth == "isotropic":
        for key in ("stretch_along", "stretch_across"):
            if key in merged:
                _fail(source, key, 'only with growth = "orthotropic" (an isotropic layer has stretch = [lo, hi])')
        along = across = _bounds(merged.get("stretch", list(settings.stretch_along)), "stretch", source)
    else:
        if "stretch" in merged:
            _fail(source, "stretch", 'only with growth = "isotropic" (an orthotropic layer has stretch_along '
                                     'and stretch_across)')
        along = _bounds(merged.get("stretch_along", list(settings.stretch_along)), "stretch_along", source)
        across = _bounds(merged.get("stretch_across", list(settings.stretch_across)), "stretch_across", source)
    spacing = merged.get("spacing")
    if spacing is not None:
        number = _number(spacing)
        if number is None or not number > 0:
            _fail(source, "spacing", f"expected a positive number, found {_show(spacing)}")
        spacing = number
    projection = merged.get("projection", settings.projection)
    if projection not in PROJECTIONS:
        _fail(source, "projection", f"expected one of {', '.join(map(repr, PROJECTIONS))}, found {_show(projection)}")
    optimise = merged.get("optimise", settings.optimise)
    if not isinstance(optimise, bool):
        _fail(source, "optimise", f"expected true or false, found {_show(optimise)}")
    counts = {key: _integer(merged.get(key, getattr(settings, key)), key, limit, source)
              for key, limit in (("max_iterations", MAX_ITERATIONS), ("degree", MAX_DEGREE))}
    return replace(settings, layers=layers, growth=growth, stretch_along=along, stretch_across=across,
                   spacing=spacing, projection=projection, optimise=optimise, **counts)


def _integer(value: Any, key: str, limit: int, source: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= limit:
        _fail(source, key, f"expected an integer in 0..{limit}, found {_show(value)}")
    return int(value)


def case_table(case) -> dict | None:
    """The ``[fabrication]`` table of a case (from its TOML ``text``; None when absent)."""
    text = getattr(case, "text", "") or ""
    return tomllib.loads(text).get("fabrication") if text else None


def settings_of_case(case, **overrides) -> FabricationSettings:
    """The checked ``[fabrication]`` settings of ``case`` with keyword ``overrides``."""
    return fabrication_settings(case_table(case), getattr(case, "source", ""), **overrides)
