"""Forward simulation of a growth design: :func:`simulate_growth`.

:func:`growshell.fem.pipeline.plan.plan` decides the discretisations and the phases of the path
(``settings.path``, :data:`growshell.settings.PATHS`); :func:`growshell.fem.pipeline.phases.run_phases`
runs them one unit each on a shared :class:`~growshell.fem.pipeline.run.Run`;
:func:`growshell.fem.measurement.report.postprocess` measures the final state and assembles the
:class:`~growshell.fem.problem.Simulation`.

With ``path = "compressible-start"`` (default) the growth is followed at order 3 on a mesh
with ``path_coarsening`` times the elements, with a compressible law
(``initial_poisson_ratio``) on a shell ``path_thickness_factor`` times thicker; at s = 1 the
state is carried over to the final mesh, the thickness brought back to 2h, and the fully
grown state re-solved to a tight tolerance with the requested law and order.  With
``path = "direct"`` the requested law is used on every load step at the real thickness,
nearly or exactly incompressible materials through the mixed displacement-pressure
formulation solved by an augmented Lagrangian.  With ``path = "from-target"`` there is no
growth path: Newton starts at full growth from the designed target shell ``x + Z n_t`` on
the final discretisation.  ``simulation.json`` records which path, meshes and formulations
were used.
"""

from __future__ import annotations

import logging
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import sympy

from growshell.errors import GrowshellError
from growshell.expressions import Z
from growshell.fem.pipeline.plan import Discretisation, plan
from growshell.fem.discretisations.box import choose_supports  # noqa: F401  (re-exported)
from growshell.fem.problem import GrowthProblem, Simulation
from growshell.geometry.placement import DEFAULT_PLACEMENT
from growshell.settings import DEFAULT_THICKNESS_ORDER, DEFAULTS, SimulationSettings

__all__ = ["simulate_growth", "resolve_on_mesh", "problem_from_design", "problem_of", "new_run", "choose_supports",
           "checked_cost", "check_distributable", "phases_run"]

log = logging.getLogger(__name__)


def problem_from_design(case, design, prefer_symbolic: bool = True, history=None) -> GrowthProblem:
    """A :class:`GrowthProblem` from a ``growshell.case.Case`` and a growth design
    (symbolic ``G0 + Z G1`` when the design has it, else its tables) and, for the paths
    ``"designed"`` and ``"blend"``, its checked growth history
    (:func:`growshell.growth.history.history_of`)."""
    dom = case.domain
    sym = None
    exact = _exact_growth(case, design)
    thickened = None if exact is None else exact.first_order
    if exact is not None and exact.tensor is not None and prefer_symbolic:
        sym, exact = exact.tensor, None      # compiled like any symbolic design
    elif exact is not None:
        exact = exact.G
    if prefer_symbolic and sym is None and exact is None:
        g0 = getattr(design, "G0_symbolic", None)
        g1 = getattr(design, "G1_symbolic", None)
        if g0 is not None and g1 is not None:
            sym = sympy.Matrix(g0) + Z * sympy.Matrix(g1)
    table = None
    if sym is None and exact is None:
        table = (np.asarray(design.theta1), np.asarray(design.theta2), np.asarray(design.G0), np.asarray(design.G1))
    return GrowthProblem(reference=case.reference, target=case.target,
                         domain=(tuple(dom.theta1), tuple(dom.theta2)), thickness=case.thickness,
                         growth_symbolic=sym, growth_table=table, name=getattr(case, "name", "shell"),
                         history=history, growth_exact=exact, growth_thickened=thickened,
                         thickness_order=getattr(case, "thickness_order", DEFAULT_THICKNESS_ORDER),
                         placement=getattr(case, "placement", DEFAULT_PLACEMENT))


def problem_of(design, settings: SimulationSettings):
    """What a simulation of ``design`` grows: a formula design's :class:`GrowthProblem` (with
    the checked growth history of the paths ``"designed"`` and ``"blend"``), or a mesh
    design itself (:mod:`growshell.fem.discretisations.shells`: the kind is the design's)."""
    if getattr(design, "kind", "formula") == "mesh":
        return design
    from growshell.growth.history import history_of

    return problem_from_design(design.case, design, history=history_of(design.case, settings.path))


def _exact_growth(case, design):
    """The exact-in-thickness growth of ``design`` (``[design] thickness_order = "exact"``): its
    own, or for a design read back from its files the numeric root from the case's surfaces."""
    if getattr(case, "thickness_order", DEFAULT_THICKNESS_ORDER) != "exact":
        return None
    exact = getattr(design, "exact", None)
    if exact is None:
        from growshell.geometry import ParametricSurface
        from growshell.growth.correction import corrected_growth_function, correction_of
        from growshell.growth.exact_thickness import ExactGrowth, exact_growth_of_surfaces

        reference = ParametricSurface(case.reference)
        exact = exact_growth_of_surfaces(reference, ParametricSurface(case.target))
        correction = correction_of(design)
        if correction is not None:       # a compensated design read back: its correction re-applied
            exact = ExactGrowth("compensated", corrected_growth_function(exact.G, *correction, reference),
                                first_order=corrected_growth_function(exact.first_order, *correction, reference))
    return exact


def new_run(problem, settings: SimulationSettings, the_plan, progress, restart=None):
    """The shared state of the phases for ``problem`` (a :class:`GrowthProblem`, a mesh design
    or their shell, :func:`growshell.fem.discretisations.shells.shell_of`): the shell, the scales, the penalty."""
    from growshell.fem.pipeline.run import Run
    from growshell.fem.discretisations.shells import shell_of
    from growshell.fem.solver import Scales

    shell = shell_of(problem)
    length, ref_length = shell.lengths
    mu = settings.shear_modulus
    return Run(shell=shell, settings=settings, plan=the_plan, length=length, mu=mu, rho=settings.penalty_factor * mu,
               scales=Scales(shift_unit=mu / ref_length ** 2, length=length), progress=progress, restart=restart)


def checked_cost(shell, settings: SimulationSettings, the_plan, what: str = "simulation") -> dict:
    """The estimated cost of ``the_plan`` (:func:`growshell.fem.pipeline.cost.estimate`), logged in
    one line, as recorded in ``simulation.json`` (``"cost"``: the estimate, the memory limit
    used and its source, the order choice; under MPI ``per_rank``, :func:`growshell.fem.pipeline.cost.per_rank`).

    Raises
    ------
    GrowshellError
        The estimated peak memory (under MPI: of this node's ranks together) exceeds the
        smaller of ``settings.max_memory`` and the available memory (one line; nothing is
        assembled).
    """
    from growshell.fem.parallel import node_ranks, ranks
    from growshell.fem.pipeline.cost import check_memory, choose_solver, entities_of, estimate, per_rank

    solver = choose_solver(shell, the_plan, settings)
    cost = estimate(shell, the_plan, settings, solver["kind"])
    log.info("%s %s: %s; %s solver (%s)", what, shell.name, cost.describe(), solver["kind"], solver["reason"])
    cells = entities_of(shell, the_plan.final.elements).cells
    limit, source = check_memory(cost, settings, what, ranks(), node_ranks(), cells)
    record = {"estimate": cost.as_dict(), "limit_MiB": None if limit == float("inf") else round(float(limit), 1),
              "limit_source": source, "order": dict(cost.order_choice), "solver": solver}
    if ranks() > 1:
        record["per_rank"] = per_rank(cost, ranks(), node_ranks(), cells)
    return record


def check_distributable(shell, the_plan, what: str = "simulation") -> None:
    """Refuse, in one line, what a run distributed over MPI ranks (:mod:`growshell.fem.parallel`)
    does not do: a closed theta1 (netgen's distributed meshes with periodic identification
    crash, netgen issue 254), the phases that carry a state between two meshes or thicknesses
    (a coarser growth-path mesh, a thickened path shell), the clamps and the designed path (not
    verified distributed), and the compensation and fabrication fits (their residuals and
    sensitivities are gathered on one process).

    Raises
    ------
    GrowshellError
        One of these under ``mpirun -np N`` with N > 1 (nothing is assembled).
    """
    from growshell.fem.parallel import ranks

    if ranks() <= 1:
        return
    where = f"{what} under MPI ({ranks()} ranks)"
    if what != "simulation":
        raise GrowshellError(f"{where}: only growshell simulate runs distributed so far; run the {what} "
                             f"on one process (without mpirun)")
    if the_plan.periodic:
        raise GrowshellError(f"{where}: the reference closes in theta1 (a periodic mesh), which netgen cannot "
                             f"distribute (netgen issue 254); run it on one process, or simulate an open part of it")
    carried = [p for p in the_plan.phases if p in ("transfer", "thickness", "designed", "mount", "restart")]
    if carried or the_plan.clamped:
        what = ", ".join(carried) or "clamped supports"
        raise GrowshellError(f"{where}: the phase(s) {what} of simulation.path = {the_plan.path!r} are not available "
                             f"distributed; set simulation.path = \"direct\" or \"from-target\" (and no clamps), "
                             f"or run on one process")


@contextmanager
def phases_run(shell, settings: SimulationSettings, the_plan, progress, what: str = "simulation", restart=None):
    """The phases of ``the_plan`` run on ``shell``: the start every run shares (simulation,
    compensation, fabrication), as a context manager yielding the :class:`~growshell.fem.pipeline.run.Run`
    after :func:`~growshell.fem.pipeline.phases.run_phases`, inside NGSolve's task manager (the
    caller measures and corrects in the ``with`` body).  Before anything is assembled: the run
    refused under MPI where it is not distributable (:func:`check_distributable`) and where its
    estimated memory is too large (:func:`checked_cost`, recorded as ``run.cost``); the threads
    are ``settings.threads``, one per rank under MPI.  ``run.timings["total"]`` on leaving."""
    check_distributable(shell, the_plan, what)
    cost = checked_cost(shell, settings, the_plan, what)
    import ngsolve as ngs

    from growshell.fem.parallel import active
    from growshell.fem.pipeline.phases import run_phases

    t_start = time.perf_counter()
    ngs.SetNumThreads(1 if active() else int(settings.threads))
    with ngs.TaskManager():
        run = new_run(shell, settings, the_plan, progress, restart)
        run.cost = cost
        log.info("%s %s: %s order %d (path %s order %d, %s), %s", "simulate" if what == "simulation" else what, run.name,
                 run.shell.describe_elements(the_plan.final.elements), the_plan.final.order,
                 run.shell.describe_elements(the_plan.growth.elements), the_plan.growth.order, the_plan.path,
                 run.shell.describe_closure(the_plan.periodic))
        run_phases(run)
        yield run
    run.timings["total"] = time.perf_counter() - t_start


def _execute(shell, settings, the_plan, progress, restart=None) -> Simulation:
    from growshell.fem.measurement.report import postprocess

    with phases_run(shell, settings, the_plan, progress, restart=restart) as run:
        result = postprocess(run)
    return result


def simulate_growth(problem: GrowthProblem, settings: SimulationSettings | None = None, progress=None,
                    out_dir: str | Path | None = None) -> Simulation:
    """Simulate the growth of ``problem`` to full growth and measure the shape error.

    Parameters
    ----------
    problem : GrowthProblem or MeshDesign
        A formula case's problem (:func:`problem_from_design`) or a mesh case's design: the
        same plan, phases and report, on the parameter box or on prisms.
    settings : SimulationSettings, optional
        Defaults: :data:`growshell.settings.DEFAULTS`.
    progress : callable, optional
        ``progress(s, info)`` (the progress events): after each accepted step ``info["phase"]`` is
        ``"growth"`` (load parameter ``s``, ``info["value"]``), ``"transfer"`` (to the final
        mesh, at its start), ``"thickness"`` (continuation at ``s = 1``, its factor in
        ``info["value"]``), then ``"final"`` before (``info["done"]`` False) and after the
        final solve; during the transfer and final Newton solves after each iteration
        ``{"phase", "newton_iteration", "correction", "energy_change"}``.
    out_dir : path, optional
        If given, all outputs are written there (:meth:`Simulation.save`).

    Raises
    ------
    ConvergenceError
        A load step or the final solve does not converge (message: s reached, residual).
    GrowshellError
        The problem is invalid for a simulation (singular reference map, det G <= 0, ...).
    """
    from growshell.fem.discretisations.shells import shell_of

    settings = settings or DEFAULTS
    shell = shell_of(problem)
    result = _execute(shell, settings, plan(shell, settings), progress)
    if out_dir is not None:
        result.save(out_dir)
    return result


def resolve_on_mesh(problem: GrowthProblem, start: Simulation, settings: SimulationSettings | None = None,
                    progress=None) -> Simulation:
    """Re-solve the fully grown state of ``start`` on the final discretisation of ``settings``.

    The end state of ``start`` is interpolated onto the new mesh and the equilibrium at
    s = 1 is solved to ``settings.tolerance`` (no growth path, phases ``restart, final``).
    Used for mesh refinement studies; the summary has ``path_used = "resolve"``.
    """
    from growshell.fem.discretisations.shells import shell_of

    settings = settings or DEFAULTS
    if start.state is None or start.plan is None:
        raise GrowshellError("the earlier result carries no solver state")
    earlier: Discretisation = start.plan.final
    shell = shell_of(problem)
    return _execute(shell, settings, plan(shell, settings, restart=earlier), progress, restart=start.state)
