"""The Python API: flat functions over the case file, the design and the simulation.

```python
import growshell as gs
case = gs.load_example("sweet-melon")            # or gs.load_case("cases/sweet-melon.toml")
design = gs.design(case, grid=(41, 41))          # -> gs.Design
gs.save_design(design, "runs/melon-design")      # refuses to replace what it did not write
same = gs.Design.read("runs/melon-design")       # tabulated G0, G1 + the case back
sim = gs.simulate(design, elements=(6, 3, 1), order=3)   # -> gs.Simulation
sim.save("runs/melon-fem")
print(sim.passed, sim.shape_error.rms)
```

Errors caused by the data are :class:`~growshell.errors.GrowshellError` with one-line
messages naming the file and field.  NGSolve is imported only by :func:`simulate`.
"""

from __future__ import annotations

import importlib
import os
from importlib import resources
from typing import TYPE_CHECKING

from growshell.errors import GrowshellError

if TYPE_CHECKING:  # pragma: no cover
    from growshell.case import Case

__all__ = ["bundled_examples", "example_names", "example_files", "load_case", "load_example", "design", "simulate",
           "read_design", "save_design", "fabricate"]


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


def example_names() -> list[str]:
    """The names of every bundled case: formula cases and mesh cases, sorted."""
    from growshell.mesh_examples import MESH_EXAMPLES

    return sorted([*bundled_examples(), *MESH_EXAMPLES])


def example_files(name: str) -> dict[str, str]:
    """``{file name: text}`` of a bundled case: its case file ``NAME.toml`` and, for a mesh case,
    the mesh files it names (``growshell examples NAME`` writes them side by side)."""
    from growshell.mesh_examples import MESH_EXAMPLES, mesh_example_files

    if name in MESH_EXAMPLES:
        return mesh_example_files(name)
    examples = bundled_examples()
    if name not in examples:
        raise GrowshellError(f"unknown example {name!r} (available: {', '.join(example_names())})")
    return {f"{name}.toml": examples[name]}


def load_example(name: str, directory: str | os.PathLike | None = None) -> Case:
    """One of the bundled cases (``growshell examples`` lists them), e.g. ``"sweet-melon"``.

    A mesh example's files are written into ``directory`` (default: a new temporary
    directory) and its case read from there; a different file of the same name there is an
    error, never replaced.
    """
    from growshell.case import parse_case
    from growshell.mesh_examples import MESH_EXAMPLES, mesh_example_files

    examples = bundled_examples()
    if name in MESH_EXAMPLES:
        import tempfile
        from pathlib import Path

        folder = Path(directory) if directory is not None else Path(tempfile.mkdtemp(prefix=f"growshell-{name}-"))
        from growshell.io.atomic import check_new_file, write_new_file

        folder.mkdir(parents=True, exist_ok=True)
        files = {folder / file_name: text for file_name, text in mesh_example_files(name).items()}
        for path, text in files.items():
            check_new_file(path, text, what="the bundled example")
        for path, text in files.items():
            write_new_file(path, text)
        return load_case(folder / f"{name}.toml")
    if name not in examples:
        raise GrowshellError(f"unknown example {name!r} (available: {', '.join(example_names())})")
    return parse_case(examples[name], source=f"{name}.toml")


def _as_case(case) -> Case:
    from growshell.case import Case
    from growshell.mesh_case import MeshCase

    if isinstance(case, (Case, MeshCase)):
        return case
    if isinstance(case, (str, os.PathLike)):
        return load_case(case)
    raise TypeError(f"expected a Case or the path of a case file, not {type(case).__name__}")


#: The designer and the design type of each kind of case (``case.kind``).
_DESIGNERS = {"formula": ("growshell.growth.design", "design"), "mesh": ("growshell.growth.mesh_design", "design_mesh")}
_DESIGN_TYPES = {"formula": ("growshell.growth.result", "Design"), "mesh": ("growshell.growth.mesh_design", "MeshDesign")}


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
    Design or MeshDesign
        ``G(theta, Z) = G0 + Z G1 + O(Z^2)`` (``Eq:GT1`` or ``Eq:GT2``) with its checks; for a
        mesh case (:mod:`growshell.mesh_case`) per face and vertex
        (:class:`growshell.growth.mesh_design.MeshDesign`; ``grid`` unused).
    """
    case = _as_case(case)
    module, name = _DESIGNERS[case.kind]
    designer = getattr(importlib.import_module(module), name)
    return designer(case, grid=tuple(int(n) for n in grid))


def save_design(design, directory: str | os.PathLike, *, figures: bool = True, force: bool = False,
                protect=()):
    """Write ``design`` (a formula or a mesh design) into ``directory``, all files or none; return
    its path: ``design.save(...)`` (:meth:`growshell.Design.save`, :meth:`growshell.MeshDesign.save`,
    the output-directory rules)."""
    return design.save(directory, figures=figures, force=force, protect=protect)


def read_design(directory: str | os.PathLike, case=None):
    """The design saved in ``directory`` by ``growshell design`` (a formula or a mesh design);
    ``case``: the case it is used for (its simulation settings apply)."""
    from pathlib import Path

    from growshell.growth.mesh_design import MESH_GROWTH_FILE

    saved = "mesh" if (Path(directory) / MESH_GROWTH_FILE).is_file() else "formula"
    if case is not None and case.kind != saved:
        raise GrowshellError(f"{directory}: a {saved} design, not one of the {case.kind} case {case.source}")
    module, name = _DESIGN_TYPES[saved]
    return getattr(importlib.import_module(module), name).read(directory, case=case)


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
        ``progress(s, info)`` after each load step and Newton iteration (:mod:`growshell.cli.progress`
        renders them; docs/guide/commands.md).
    **settings
        Any :class:`SimulationSettings` field, overriding the case's ``[simulation]`` table,
        e.g. ``elements=(6, 3, 1), order=3``.  Unknown names and bad values raise
        :class:`GrowshellError` naming ``simulation.<key>``.

    Returns
    -------
    Simulation
    """
    from growshell.case import Case
    from growshell.mesh_case import MeshCase

    require_fem()
    from growshell import fem

    grown = (design(case_or_design) if isinstance(case_or_design, (Case, MeshCase, str, os.PathLike))
             else case_or_design)
    chosen = fem.settings_from_case(grown.case.simulation, **settings)
    return fem.simulate_growth(fem.problem_of(grown, chosen), chosen, progress=progress)


def compensate(case_or_design, *, degree: int = 3, tolerance: float | None = None, max_iterations: int = 8,
               progress=None, **settings):
    """Correct the growth of a design so that the shell, held and loaded as its case's
    ``[simulation.supports]`` and ``[simulation.loads]`` say, takes the target at equilibrium.

    Parameters
    ----------
    case_or_design : Case, MeshCase, path, Design or MeshDesign
        A case (designed first) or its design.
    degree : int
        Largest degree per direction of the correction fields (:mod:`growshell.growth.correction`).
    tolerance : float, optional
        Stop at this RMS shape error (of the bbox diagonal); default the case's
        ``[simulation] shape_tolerance`` (5e-4: the verdict of a simulation).
    max_iterations : int
        Gauss-Newton iterations at most.
    **settings
        :class:`SimulationSettings` overrides, as for :func:`simulate`.

    Returns
    -------
    growshell.fem.compensation.compensate.Compensation
    """
    from growshell.case import Case
    from growshell.mesh_case import MeshCase

    require_fem()
    from growshell import fem
    from growshell.fem.compensation.compensate import compensate_growth

    if isinstance(case_or_design, (str, os.PathLike)):
        case_or_design = load_case(case_or_design)
    case = case_or_design if isinstance(case_or_design, (Case, MeshCase)) else case_or_design.case
    grown = design(case) if case_or_design is case else case_or_design
    chosen = fem.settings_from_case(case.simulation, **settings)
    if "compensation" in grown.checks:
        raise GrowshellError(f"{case.source}: compensate: the design is already compensated; start from the "
                             f"stress-free design (growshell design)")
    if not chosen.supports.clamped:
        raise GrowshellError(f"{case.source}: simulation.supports.clamped: compensate needs a held shell (a free "
                             f"shell grows into the target by its stress-free design; use simulate)")
    if chosen.path in ("designed", "blend"):   # a held shell grows along the ramp
        chosen = fem.settings_from_case(chosen, path="compressible-start")
    return compensate_growth(fem.problem_of(grown, chosen), chosen, grown, degree=degree, tolerance=tolerance,
                             max_iterations=max_iterations, progress=progress)


def fabricate(case_or_design, *, verify: bool = True, ideal: bool = True, progress=None, simulation=None,
              **fabrication):
    """A layered program of a design within a material's bounds, its print paths and its verification.

    Parameters
    ----------
    case_or_design : Case, MeshCase, path, Design or MeshDesign
        A case (designed first on the default grid) or its design.
    verify : bool
        Simulate the program (NGSolve); ``ideal``: also the ideal design, for the comparison.
    progress : callable, optional
        ``progress(s, info)`` of the simulations.
    simulation : dict, optional
        :class:`SimulationSettings` overrides for the simulations, as for :func:`simulate`.
    **fabrication
        ``[fabrication]`` keys overriding the case's table (``layers=4``, ``growth="isotropic"``,
        ``stretch=(1.0, 1.2)``, ...); bad values raise :class:`GrowshellError` naming
        ``fabrication.<key>`` (docs/guide/fabrication.md).

    Returns
    -------
    growshell.fabrication.fabricate.Fabrication
        ``.program`` (:class:`growshell.fabrication.program.LayerProgram`), ``.paths``,
        ``.verification``, ``.passed``, ``.verdict``, ``.save(directory, force=False)``.
    """
    from growshell.case import Case
    from growshell.fabrication.fabricate import fabricate_design
    from growshell.fabrication.settings import settings_of_case
    from growshell.mesh_case import MeshCase

    if isinstance(case_or_design, (str, os.PathLike)):
        case_or_design = load_case(case_or_design)
    case = case_or_design if isinstance(case_or_design, (Case, MeshCase)) else case_or_design.case
    settings = settings_of_case(case, **fabrication)   # bad input refused before any work
    grown = design(case) if case_or_design is case else case_or_design
    chosen = None
    if verify:
        require_fem()
        from growshell.settings import settings_from_case

        chosen = settings_from_case(case.simulation, **(simulation or {}))
    return fabricate_design(grown, settings, simulation=chosen, verify=verify, ideal=ideal, progress=progress)
