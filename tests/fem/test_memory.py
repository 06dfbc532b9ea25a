"""What a simulation keeps: the growth path's model is released and dropped once its state is
carried to the final model (no recorded stage, no run field holds it), and a released model
rebuilds its forms on demand with the same numbers."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest

import growshell as gs
from growshell.fem.discretisations.shells import shell_of
from growshell.fem.pipeline import cost, phases
from growshell.fem.pipeline.plan import plan
from growshell.fem.pipeline.simulate import new_run
from growshell.mesh_examples import MESH_EXAMPLES
from growshell.settings import settings_from_case

pytestmark = pytest.mark.needs_ngsolve


def _design(directory, n=7):
    for name, text in MESH_EXAMPLES["plate-saddle"][1](n).items():
        (directory / name).write_text(text)
    return gs.design(gs.load_case(directory / "plate-saddle.toml"))


def _run(design, **overrides):
    """The phases of a simulation of ``design``, with weak references to every model they built."""
    import ngsolve as ngs

    built = []
    build = phases.build_model

    def recording(*args, **kwargs):
        model = build(*args, **kwargs)
        built.append(weakref.ref(model))
        return model

    settings = settings_from_case(design.case.simulation, order=2, layers=1, compile="plain", threads=1, **overrides)
    shell = shell_of(design)
    the_plan = plan(shell, settings)
    run = new_run(shell, settings, the_plan, None)
    with pytest.MonkeyPatch.context() as patch, ngs.TaskManager():
        patch.setattr(phases, "build_model", recording)
        phases.run_phases(run)
    return run, built


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The default path (compressible start, mixed final solve) with each linear solver."""
    design = _design(tmp_path_factory.mktemp("saddle"))
    return {solver: _run(design, solver=solver) for solver in ("direct", "iterative")}


@pytest.mark.parametrize("solver", ["direct", "iterative"])
def test_the_path_model_is_released_and_dropped_after_the_path(runs, solver):
    run, built = runs[solver]
    assert run.plan.phases == ("growth", "thickness", "final")
    assert len(built) == 2 and built[1]() is run.model
    # the start phase's model: only its dofs and solver record are kept
    assert run.start_model is None
    growth = run.plan.growth
    assert run.start_record["dofs"] == cost.dofs_of(cost.entities_of(run.shell, growth.elements), growth)
    assert run.start_record["solver"]["kind"] == solver and run.start_record["solver"]["newton_steps"] > 0
    # the stages of the path are plain samples: no stage holds a model or a vector
    path_stages = [st for st in run.stages if st.phase == "path"]
    assert path_stages and all(st.model is None and st.vec is None for st in path_stages)
    assert all(isinstance(st.sample[1], np.ndarray) for st in path_stages)
    # nothing holds the path model any more: its matrices, factor and fields are freed
    gc.collect()
    assert built[0]() is None
    # the final model keeps its forms (its state is the result)
    assert not run.model.released


def test_a_model_holds_one_mass_matrix_and_integrates_the_mass_norm(tmp_path):
    import ngsolve as ngs

    run, built = _run(_design(tmp_path, n=5), solver="direct", poisson_ratio=0.3)
    model, x = run.model, run.x   # compressible: the path model is the final one
    assert built[0]() is model and model.formulation == "displacement"
    with pytest.raises(Exception, match="assemble"):
        model.mass_full.mat          # the displacement mass is an energy, never a matrix
    # order 2 prisms have no local dofs: the condensed mass (the shift's matrix) is the whole one
    Mx = x.CreateVector()
    Mx.data = model.mass_c.mat * x
    assert model.mass_energy(x) == pytest.approx(ngs.InnerProduct(x, Mx), rel=1e-12)
    assert model.mass_norm(x) == pytest.approx((ngs.InnerProduct(x, Mx) / model.volume) ** 0.5, rel=1e-12)


@pytest.mark.parametrize("solver", ["direct", "iterative"])
def test_a_released_model_rebuilds_its_forms_with_the_same_numbers(runs, solver):
    run, _ = runs[solver]
    model, x = run.model, run.x
    energy, gradient = model.elastic_energy(x), model.gradient(x).FV().NumPy().copy()
    norm = model.mass_norm(x)
    model.release()
    assert model.released and not {"a", "mass_c", "mass_full", "mass_p", "_proj"} & set(vars(model))
    if solver == "direct":
        assert model.linear_solver.factor is None and model.linear_solver._matrix_shift == 0.0
    else:
        assert model.linear_solver._form is None and model.linear_solver._pre is None
    assert model.elastic_energy(x) == energy and not model.released
    assert np.array_equal(model.gradient(x).FV().NumPy(), gradient)
    assert model.mass_norm(x) == norm
    model.assemble_hessian(x)   # a Newton step after the rebuild
    d, _ = model.solve(model.gradient(x), 0.0)
    assert d is not None and np.all(np.isfinite(d.FV().NumPy()))
