"""What a simulation will do, decided before any finite element exists (no NGSolve here).

:func:`plan` turns a :class:`~growshell.fem.problem.GrowthProblem` and its
:class:`~growshell.settings.SimulationSettings` into a frozen :class:`SimulationPlan`: the
final discretisation (elements, order, formulation, material), the discretisation of the
growth path, the step control, and the sequence of phases (:data:`PHASE_SEQUENCES`) that
:func:`growshell.fem.pipeline.phases.run_phases` executes one unit each.  A new load path is one
entry in that table and one phase function.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from growshell.errors import GrowshellError
from growshell.fem.pipeline.cost import order_by_size
from growshell.geometry.surface import is_closed_in_theta1  # noqa: F401  (its earlier home)
from growshell.loads import Loads
from growshell.settings import HISTORY_PATHS, SimulationSettings

__all__ = ["StepControl", "Discretisation", "SimulationPlan", "PHASE_SEQUENCES", "NEARLY_INCOMPRESSIBLE",
           "plan", "is_closed_in_theta1"]

#: Poisson ratios from which the final state is solved in the mixed formulation: the pure
#: displacement form locks mildly at nu = 0.4995 with one element through the thickness.
NEARLY_INCOMPRESSIBLE = 0.45

#: First load step of a designed history: its steps start next to the solution.
DESIGNED_INITIAL_STEP = 0.1
#: Newton tolerance of the intermediate steps of a designed history (its last step, s = 1, is
#: solved to ``min(step_tolerance, 1e-6)``, the end tolerance of the growth path).  The
#: convergence test applies the correction it measures, so a step hands on an error of the
#: size of the next correction, not of the tolerance: at the quadratic rate near a designed
#: shell, about 1e-7 after a correction of 1e-5 (the sweet melon: 1.7e-5 -> 5.3e-9).  Solving
#: the intermediate steps to 1e-6 took a third Newton iteration per step whose result the
#: next step's predictor did not need (docs/benchmarks.md, "Intermediate steps of a designed
#: history").
DESIGNED_STEP_TOLERANCE = 1e-4

#: Phases of each path, in order.  The start phase makes the first equilibrium state
#: (``"growth"``: the reference shell grown from s = 0 to 1; ``"target"``: the target shell at
#: s = 1; ``"restart"``: an earlier grown state); ``"transfer"`` carries the grown state to the
#: final mesh, ``"thickness"`` brings a thicker path shell back to 2h, ``"final"`` solves the
#: fully grown state to the final tolerance; ``"designed"`` grows along a growth history (paths
#: ``"designed"`` and ``"blend"``) on the final discretisation.  ``"resolve"`` is internal (mesh studies).
#: ``"mount"`` (appended by :func:`plan`) puts a freely grown shell on its clamps at s = 1
#: (:func:`mounted_later`); ``"load"`` (appended too) ramps the loads on the grown shell when they do not
#: follow the growth (``load_after_growth``; always after a target start and after the
#: compressible-start path, whose growth runs on a thicker, compressible stand-in).
PHASE_SEQUENCES = {
    "compressible-start": ("growth", "transfer", "thickness", "final"),
    "direct": ("growth", "final"),
    "from-target": ("target", "final"),
    "designed": ("designed", "final"),
    "resolve": ("restart", "final"),
}


@dataclass(frozen=True)
class StepControl:
    """Tolerances and step sizes of a continuation (growth path, thickness) and its Newton solves.

    ``step_tolerance`` applies to intermediate steps, ``final_tolerance`` to the last one
    (both: RMS Newton correction over the bounding-box diagonal); ``max_steps`` counts tried
    steps; the step ``ds`` of the load parameter starts at ``initial_step`` and stays within
    ``[min_step, max_step]``; ``predictor_order`` 0 (none), 1 (secant) or 2 (quadratic).
    """

    step_tolerance: float
    final_tolerance: float
    max_steps: int
    max_newton: int
    initial_step: float
    max_step: float
    min_step: float
    predictor_order: int = 1

    @classmethod
    def from_settings(cls, settings: SimulationSettings, final_tolerance: float) -> "StepControl":
        return cls(settings.step_tolerance, final_tolerance, settings.max_steps, settings.max_newton,
                   settings.initial_step, settings.max_step, settings.min_step, settings.predictor_order)


@dataclass(frozen=True)
class Discretisation:
    """One finite element model: mesh, displacement order, formulation and Poisson ratio
    (``None``: exactly incompressible).  ``elements``: the parameter box's ``(n1, n2, n3)``
    hexahedra (formula case) or the triangle mesh's ``(faces, layers)`` (mesh case)."""

    elements: tuple[int, ...]
    order: int
    formulation: str
    poisson_ratio: float | None

    def describe(self) -> str:
        return "incompressible" if self.poisson_ratio is None else f"compressible, nu = {self.poisson_ratio}"


@dataclass(frozen=True)
class SimulationPlan:
    """Everything :func:`plan` decided.

    Attributes
    ----------
    path : str
        A key of :data:`PHASE_SEQUENCES`.
    phases : tuple of str
        The phases to run, in order (the path's sequence less the ones not needed).
    periodic : bool
        The reference closes in theta1 (periodic mesh).
    growth, final : Discretisation
        Of the start phase (growth path, target start, earlier state) and of the final solve.
    same_discretisation : bool
        The final solve continues on the start phase's model.
    thickness_factor : float
        The growth path runs on a shell this many times thicker (1: off).
    control : StepControl
        Of the growth path and the continuations (``final_tolerance``: their last step).
    final_tolerance : float
        Tolerance of the final solve.
    final_augmented : bool
        The mixed final solve iterates the augmented Lagrangian.
    load : str
        The growth ramp.
    clamped : tuple of str
        The held box faces (none: three supports remove the rigid motions).
    loads : growshell.loads.Loads
    loads_follow_growth : bool
        The load factor is the growth parameter s; else the phase ``"load"`` ramps it at s = 1.
    mount : bool
        The shell grows free and the phase ``"mount"`` puts it on its clamps at s = 1 (see
        :func:`mounted_later`); else the clamps hold it from the start.
    order_choice : dict
        ``{"order", "reason"}``: the displacement order and why (the user's, the default, or
        order 2 for a large mesh: :func:`growshell.fem.pipeline.cost.order_by_size`).
    """

    path: str
    phases: tuple[str, ...]
    periodic: bool
    growth: Discretisation
    final: Discretisation
    same_discretisation: bool
    thickness_factor: float
    control: StepControl
    final_tolerance: float
    final_augmented: bool
    load: str
    clamped: tuple = ()
    loads: Loads = Loads()
    loads_follow_growth: bool = True
    mount: bool = False
    order_choice: dict = field(default_factory=dict)


def mounted_later(path: str, load_after_growth: bool) -> bool:
    """Whether a clamped shell grows free and is mounted on its supports at s = 1: on the
    compressible-start path (its growth runs on a thicker, compressible stand-in, and supports
    dragged along the growth ramp can force the shell far from any stress-free state), and
    with ``load_after_growth`` (a target start is mounted from the start)."""
    return path == "compressible-start" or (load_after_growth and path not in ("from-target", "resolve"))


def plan(problem, settings: SimulationSettings, restart: Discretisation | None = None) -> SimulationPlan:
    """The plan of a simulation of ``problem`` (a :class:`~growshell.fem.problem.GrowthProblem`,
    a mesh design, or their :mod:`~growshell.fem.discretisations.shells` shell) with ``settings``.

    ``restart``: the discretisation of an earlier grown state to re-solve on the final
    discretisation of ``settings`` (path ``"resolve"``).
    """
    from growshell.fem.discretisations.shells import shell_of

    shell = shell_of(problem)
    periodic = shell.periodic
    order_choice = order_by_size(shell, settings)
    order = order_choice["order"]
    elements = shell.final_elements(settings)
    nearly = settings.incompressible or settings.poisson_ratio >= NEARLY_INCOMPRESSIBLE
    nu = None if settings.incompressible else settings.poisson_ratio
    natural = "mixed" if nearly else "displacement"
    final_form = natural if settings.path != "compressible-start" else (settings.final_formulation or natural)
    final = Discretisation(tuple(elements), order, final_form, nu)
    path_order = min(settings.path_order or 3, order)
    if restart is not None:
        path, growth = "resolve", restart
    elif settings.path == "from-target":  # no growth path: the final discretisation from the start
        path, growth = "from-target", final
    elif settings.path in HISTORY_PATHS:
        # each step starts next to its designed stress-free shell, reached by any isotropic law: the
        # compressible law keeps the Newton model of the soft thin shell accurate (no volumetric stiffness)
        path = "designed"
        growth = Discretisation(tuple(elements), settings.path_order or order, "displacement",
                                settings.initial_poisson_ratio)
    elif settings.path == "direct":
        path, growth = "direct", Discretisation(shell.path_elements(settings, elements), path_order, final_form, nu)
    else:
        path = "compressible-start"
        growth = Discretisation(shell.path_elements(settings, elements), path_order, "displacement",
                                settings.initial_poisson_ratio)
    same = restart is None and (growth.elements, growth.order, growth.formulation) == (
        final.elements, final.order, final.formulation)
    thickness = settings.path_thickness_factor if path == "compressible-start" else 1.0
    skip = {"transfer"} if growth.elements == final.elements else set()
    if thickness <= 1.0:
        skip.add("thickness")
    end_tolerance = settings.tolerance if same else min(settings.step_tolerance, 1e-6)
    control = StepControl.from_settings(settings, end_tolerance)
    clamped = shell.clamped(settings, path)
    if clamped and path == "designed":
        raise GrowshellError(f"simulation.supports: a held shell grows along the ramp of the growth (its supports "
                             f"move straight from the reference to the target): path = {settings.path!r} is not "
                             f"available with clamped edges; set simulation.path = \"compressible-start\" or "
                             f"\"direct\"")
    # the compressible-start path grows a thicker, compressible stand-in of the shell: the loads act on
    # the real shell only, ramped at s = 1 with the requested law (as after a target start)
    after = settings.loads.any and (settings.loads.load_after_growth or path in ("from-target", "compressible-start"))
    mount = bool(clamped) and mounted_later(path, settings.loads.load_after_growth)
    phases = (tuple(p for p in PHASE_SEQUENCES[path] if p not in skip) + (("mount",) if mount else ())
              + (("load",) if after else ()))
    if path == "designed":
        control = replace(
            control, initial_step=settings.initial_step if "initial_step" in settings.given else DESIGNED_INITIAL_STEP,
            step_tolerance=settings.step_tolerance if "step_tolerance" in settings.given else DESIGNED_STEP_TOLERANCE)
    return SimulationPlan(
        path=path, phases=phases, periodic=periodic,
        growth=growth, final=final, same_discretisation=same, thickness_factor=float(thickness),
        control=control, final_tolerance=settings.tolerance,
        final_augmented=final_form == "mixed" and (settings.incompressible or settings.final_augmented),
        load=settings.load, clamped=clamped, loads=settings.loads, loads_follow_growth=not after, mount=mount,
        order_choice=order_choice)

