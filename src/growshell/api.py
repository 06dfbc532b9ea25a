"""The Python API: flat functions over the case file, the design and the simulation.

```python
import growshell as gs
case = gs.load_example("sweet-melon")            # or gs.load_case("cases/sweet-melon.toml")
design = gs.design(case, grid=(41, 41))          # -> gs.Design
design.save("runs/melon-design")                 # refuses to replace what it did not write
same = gs.Design.read("runs/melon-design")       # tabulated G0, G1 + the case back
sim = gs.simulate(design, elements=(6, 3, 1), order=3)   # -> gs.Simulation
sim.save("runs/melon-fem")
print(sim.passed, sim.shape_error.rms)
```

Errors caused by the data are :class:`~growshell.errors.GrowshellError` with one-line
messages naming the file and field.  NGSolve is imported only by :func:`simulate`.
"""

from __future__ import annotations

import os
from importlib import resources
from typing import TYPE_CHECKING

from growshell.errors import GrowshellError

if TYPE_CHECKING:  # pragma: no cover
    from growshell.case import Case

__all__ = ["bundled_examples", "load_case", "load_example", "design", "simulate"]


def bundled_examples() -> dict[str, str]:
    """The bundled case files: name -> TOML text, sorted by name."""
    folder = resources.files("growshell") / "examples"
    found = {p.name[: -len(".toml")]: p.read_text(encoding="utf-8")
             for p in folder.iterdir() if p.name.endswith(".toml")}
    return dict(sorted(found.items()))


def load_case(path: str | os.PathLike) -> Case:
    """Read and validate a case file (TOML); see the README, "Case file"."""
    from growshell.case import load_case as _load_case

    return _load_case(path)


def load_example(name: str) -> Case:
    """One of the bundled cases (``growshell examples`` lists them), e.g. ``"sweet-melon"``."""
    from growshell.case import parse_case

    examples = bundled_examples()
    if name not in examples:
        raise GrowshellError(f"unknown example {name!r} (available: {', '.join(examples)})")
    return parse_case(examples[name], source=f"{name}.toml")


def _as_case(case) -> Case:
    from growshell.case import Case

    if isinstance(case, Case):
        return case
    if isinstance(case, (str, os.PathLike)):
        return load_case(case)
    raise TypeError(f"expected a Case or the path of a case file, not {type(case).__name__}")


def design(case, grid: tuple[int, int] = (101, 101)):
    """The checked stress-free growth tensor of ``case`` on an ``n1 x n2`` grid over Omega_r.

    Parameters
    ----------
    case : Case or path
        A case (:func:`load_case`, :func:`load_example`) or the path of a case file.
    grid : (int, int)
        Grid points in theta1 and theta2, domain edges included.

    Returns
    -------
    Design
        ``G(theta, Z) = G0 + Z G1 + O(Z^2)`` (``Eq:GT1`` or ``Eq:GT2``) with its checks.
    """
    from growshell.growth.design import design as _design

    return _design(_as_case(case), grid=tuple(int(n) for n in grid))


def require_fem() -> None:
    """Raise :class:`GrowshellError` when NGSolve (the ``fem`` extra) is not installed."""
    try:
        import ngsolve  # noqa: F401
    except ImportError as error:
        raise GrowshellError(f"simulate needs NGSolve (pip install 'growshell[fem]'): {error}") from None


def simulate(case_or_design, *, progress=None, **settings):
    """Simulate the growth of a design (a case is designed first) with NGSolve.

    Parameters
    ----------
    case_or_design : Case, path or Design
        A design simulates its own case and tables; a case (or the path of a case file) is
        designed first on the default grid.
    progress : callable, optional
        ``progress(s, info)`` after each load step and Newton iteration (README, "Progress").
    **settings
        Any :class:`SimulationSettings` field, overriding the case's ``[simulation]`` table,
        e.g. ``elements=(6, 3, 1), order=3``.  Unknown names and bad values raise
        :class:`GrowshellError` naming ``simulation.<key>``.

    Returns
    -------
    Simulation
    """
    from growshell.case import Case

    require_fem()
    from growshell import fem

    grown = design(case_or_design) if isinstance(case_or_design, (Case, str, os.PathLike)) else case_or_design
    case = grown.case
    from growshell.growth.history import history_of

    chosen = fem.settings_from_case(case.simulation, **settings)
    history = history_of(case, chosen.path)
    problem = fem.problem_from_design(case, grown, history=history)
    return fem.simulate_growth(problem, chosen, progress=progress)
