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
from growshell.fem.pipeline.simulate import new_run, problem_of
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


def test_a_model_holds_no_mass_matrix_and_integrates_the_mass_norm(tmp_path):
    import ngsolve as ngs

    run, built = _run(_design(tmp_path, n=5), solver="direct", poisson_ratio=0.3)
    model, x = run.model, run.x   # compressible: the path model is the final one
    assert built[0]() is model and model.formulation == "displacement"
    with pytest.raises(Exception, match="assemble"):
        model.mass_full.mat          # the displacement mass is an energy, never a matrix
    # order 2 prisms have no local dofs: the condensed mass (the shift's matrix) is the whole one
    mass = model.condensed_mass_form()
    Mx = x.CreateVector()
    Mx.data = mass.mat * x
    assert model.mass_energy(x) == pytest.approx(ngs.InnerProduct(x, Mx), rel=1e-12)
    assert model.mass_norm(x) == pytest.approx((ngs.InnerProduct(x, Mx) / model.volume) ** 0.5, rel=1e-12)
    # the direct solver holds D as float32 values in the Hessian's pattern, not as a matrix
    solver = model.linear_solver
    assert solver.shift_matrix.values.dtype == np.float32
    assert solver.shift_matrix.values.shape == (mass.mat.nze,)
    assert solver.shift_energy(x, x) == pytest.approx(ngs.InnerProduct(x, Mx), rel=1e-6)


def test_the_shift_matrix_adds_in_place_and_refuses_another_pattern(tmp_path):
    import ngsolve as ngs

    from growshell.fem.model import shift_matrix
    from growshell.fem.model.shift_matrix import ShiftMatrix

    run, _ = _run(_design(tmp_path, n=5), solver="direct", poisson_ratio=0.3)
    model, x = run.model, run.x
    model.assemble_hessian(x)
    hessian = model.a.mat
    mass = model.condensed_mass_form().mat
    before = hessian.AsVector().FV().NumPy().copy()
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(shift_matrix, "CHUNK", 1000)   # many chunks on a small matrix
        D = ShiftMatrix(mass, hessian)
        D.add_to(hessian, 2.5)
        expected = before + 2.5 * mass.AsVector().FV().NumPy().astype(np.float32)
        assert np.array_equal(hessian.AsVector().FV().NumPy(), expected)
        d = np.random.default_rng(1).standard_normal(hessian.height)
        v = ngs.BaseVector(d)   # the quadratic form against NGSolve's own product
        Mv = v.CreateVector()
        Mv.data = mass * v
        assert D.energy(hessian, d) == pytest.approx(float(d @ Mv.FV().NumPy()), rel=1e-6)
    other = ngs.BilinearForm(ngs.H1(model.mesh, order=1), symmetric=True)
    u, v = other.space.TnT()
    other += u * v * ngs.dx
    other.Assemble()
    with pytest.raises(RuntimeError, match="sparsity patterns"):
        ShiftMatrix(other.mat, hessian)


@pytest.mark.parametrize("case", ["mesh", "formula"])
def test_the_componentwise_projection_equals_the_vector_projection(tmp_path, case):
    """The displacement projected from the integration points by one scalar mass matrix, the
    three components in turn, is the projection by the vector mass (periodic in theta1 too)."""
    import ngsolve as ngs

    if case == "mesh":
        design = _design(tmp_path, n=5)
    else:
        design = gs.design(gs.parse_case(gs.bundled_examples()["trachea"]), grid=(21, 21))
    settings = settings_from_case(design.case.simulation, order=2, layers=1, compile="plain", threads=1,
                                  solver="direct", **({"elements": (6, 3, 1)} if case == "formula" else {}))
    shell = shell_of(problem_of(design, settings))
    run = new_run(shell, settings, plan(shell, settings), None)
    model = phases.build_model(run, run.plan.growth)
    assert model.region.periodic == (case == "formula")
    u_ip = np.stack([np.sin(model.ip[:, 0]) + model.ip[:, 2], np.cos(model.ip[:, 1]), model.ip[:, 0] ** 2], axis=1)
    model._set_displacement_at_ips(u_ip)
    componentwise = model.u.vec.FV().NumPy().copy()
    # the reference: the vector mass matrix and its factor
    V = model.V
    u, v = V.TnT()
    dx = ngs.dx(intrules=model.intrules)
    m = ngs.BilinearForm(V, symmetric=True)
    m += ngs.InnerProduct(u, v) * dx
    m.Assemble()
    gir = ngs.GridFunction(ngs.VectorValued(model.irspace, 3))
    gir.vec.FV().NumPy()[:] = u_ip.T.reshape(-1)
    f = ngs.LinearForm(V)
    f += ngs.InnerProduct(gir, v) * dx
    f.Assemble()
    reference = ngs.GridFunction(V)
    reference.vec.data = m.mat.Inverse(V.FreeDofs(), inverse="sparsecholesky") * f.vec
    ref = reference.vec.FV().NumPy()
    assert np.abs(ref).max() > 0.1
    assert np.allclose(componentwise, ref, rtol=0, atol=1e-11 * np.abs(ref).max())


@pytest.mark.parametrize("solver", ["direct", "iterative"])
def test_a_released_model_rebuilds_its_forms_with_the_same_numbers(runs, solver):
    run, _ = runs[solver]
    model, x = run.model, run.x
    energy, gradient = model.elastic_energy(x), model.gradient(x).FV().NumPy().copy()
    norm = model.mass_norm(x)
    model.release()
    assert model.released and not {"a", "_condensed_mass", "mass_full", "mass_p", "_proj"} & set(vars(model))
    if solver == "direct":
        assert model.linear_solver.factor is None and model.linear_solver._matrix_shift == 0.0
        assert model.linear_solver.shift_matrix is None
    else:
        assert model.linear_solver._form is None and model.linear_solver._pre is None
    assert model.elastic_energy(x) == energy and not model.released
    assert np.array_equal(model.gradient(x).FV().NumPy(), gradient)
    assert model.mass_norm(x) == norm
    model.assemble_hessian(x)   # a Newton step after the rebuild
    d, _ = model.solve(model.gradient(x), 0.0)
    assert d is not None and np.all(np.isfinite(d.FV().NumPy()))
