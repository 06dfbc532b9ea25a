"""The shared state of a simulation's phases (:class:`Run`), its recorded stages and the model
of a discretisation (:func:`build_model`): what every phase unit (:mod:`growshell.fem.pipeline.phases`,
:mod:`growshell.fem.pipeline.designed_path`) takes, for formula and mesh cases alike."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from growshell.fem.pipeline.plan import Discretisation, SimulationPlan
from growshell.fem.solver import GrowthLog, Scales

__all__ = ["Run", "Stage", "build_model", "shape_error_of"]


@dataclass
class Stage:
    """A recorded state: load parameter, model, a copy of its vector and the phase; once
    :meth:`settle` d, the outputs' sample of it (growth.pvd) and neither model nor vector."""

    s: float
    model: Any
    vec: Any
    phase: str
    thickness_factor: float = 1.0
    lam: float | None = None
    sample: Any = None

    @classmethod
    def copy_of(cls, s, model, x, phase) -> "Stage":
        return cls(float(s), model, x.CreateVector(copy=True), phase, model.thickness_factor,
                   getattr(model, "lam_value", None))

    def settle(self, shell):
        """The stage sampled by ``shell.stage_sample`` (plain arrays), its model and vector dropped."""
        if self.model is not None:
            self.sample = shell.stage_sample(self)
            self.model = self.vec = None
        return self.sample


@dataclass
class Run:
    """The state the phases share: fixed inputs (shell ... scales) and what they produce.

    ``shell``: the kind of case (:class:`growshell.fem.discretisations.shells.FormulaShell` or
    :class:`~growshell.fem.discretisations.shells.MeshShell`), asked for what differs between them.
    """

    shell: Any
    settings: Any
    plan: SimulationPlan
    length: float                    # bounding-box diagonal of the target
    mu: float
    rho: float                       # augmented-Lagrangian penalty
    scales: Scales
    progress: Callable | None = None
    restart: tuple | None = None     # (model, vector) of an earlier grown state
    model: Any = None                # the current model and its state vector
    x: Any = None
    start_model: Any = None          # the model of the start phase (growth path) while it is alive
    start_record: dict | None = None  # what the report keeps of it once retired: dofs, solver record
    continuation_elements: tuple | None = None
    thickness_factor: float = 1.0
    path_end: dict | None = None     # shape error at the end of the growth path
    final: Any = None                # NewtonResult of the final solve
    final_motion: tuple | None = None  # the best rigid motion (R, t) of the final state (report)
    cost: dict | None = None         # the estimate made before the run (simulate.checked_cost)
    stages: list = field(default_factory=list)
    history_steps: list = field(default_factory=list)  # designed path: s, newton, distortion, shape error to x_s
    logs: dict = field(default_factory=lambda: {k: GrowthLog() for k in ("growth", "transfer", "thickness", "load")})
    timings: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.shell.name

    def lam(self, disc: Discretisation) -> float | None:
        """Lame's lambda of a discretisation's law (None: incompressible)."""
        return None if disc.poisson_ratio is None else self.settings.lame(disc.poisson_ratio)[1]

    def record(self, s, phase) -> None:
        if self.settings.record_states:
            self.stages.append(Stage.copy_of(s, self.model, self.x, phase))

    def owns(self, model) -> bool:
        """Whether this run built ``model`` (an earlier result's model, a restart, is not its to free)."""
        return model is not None and (self.restart is None or model is not self.restart[0])

    def release_model(self, model) -> None:
        """Free the assembled matrices, factors and preconditioners of a model this run is done
        solving on (:meth:`growshell.fem.model.shell_model.ShellModel.release`); its state stays
        to be carried over."""
        if self.owns(model):
            model.release()

    def retire_model(self, model) -> None:
        """After its state was carried over: sample the stages recorded on ``model`` and keep of
        the start model only what the report needs, so that nothing holds ``model`` any more."""
        for stage in self.stages:
            if stage.model is model:
                stage.settle(self.shell)
        if model is self.start_model:
            self.start_record = self.start_summary()
            self.start_model = None

    def start_summary(self) -> dict:
        """``{"dofs", "solver"}`` of the start model (alive or retired)."""
        model = self.start_model
        if model is None:
            return dict(self.start_record or {})
        return {"dofs": int(model.fes.ndofglobal),
                "solver": model.linear_solver.record() if hasattr(model, "linear_solver") else None}

    def report(self, s, info) -> None:
        if self.progress is not None:
            self.progress(s, info)

    def newton_progress(self, phase):
        """The per-iteration progress callback of a long Newton solve (see :func:`growshell.fem.simulate_growth`)."""
        if self.progress is None:
            return None
        return lambda k, c, dE: self.progress(1.0, {"phase": phase, "newton_iteration": k, "correction": c,
                                                    "energy_change": dE})


def build_model(run: Run, disc: Discretisation, formulation: str | None = None):
    """A :class:`ShellModel` of ``disc`` on the shell's region, held and loaded as the plan
    says (nothing held: its three supports only remove the rigid motions)."""
    from growshell.fem.model.boundary import Boundary
    from growshell.fem.model.shell_model import ShellModel
    from growshell.fem.pipeline.cost import solver_of

    plan = run.plan
    region = run.shell.region(disc.elements)
    boundary = Boundary(held=plan.clamped, loads=plan.loads, loads_follow_growth=plan.loads_follow_growth,
                        mount_later=plan.mount)
    model = ShellModel(region, disc.order, run.mu, formulation=formulation or disc.formulation,
                       pressure_order=run.settings.pressure_order, supports=run.shell.supports(region),
                       compile=run.settings.compile, length_scale=run.length, load=plan.load, boundary=boundary,
                       linear_solver=solver_of(run.cost, run.settings))
    # the C++ compilation of the models' energies (part of their set-up; cached across runs:
    # growshell.fem.model.compilation)
    run.timings["compile"] = run.timings.get("compile", 0.0) + model.compile_time
    return model


def shape_error_of(run: Run, model, x, members=None) -> dict:
    """RMS / max shape error of the state ``x`` (relative to the target's bounding-box
    diagonal, after the best rigid motion unless the shell is held) against the target or
    the members ``x_s`` of a history."""
    from growshell.fem.measurement.shape_error import shape_error

    base = run.shell.base(model, x, members)
    err = shape_error(base["simulated"], base["target"], align=model.held is None)
    return {"rms": float(err["rms"]), "max": float(err["max"])}
