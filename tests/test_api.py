"""The Python API facade (growshell.api, README 'Python API'): names, loading, design, simulate's wiring."""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
import inspect
import subprocess
import sys

import numpy as np
import pytest

import growshell as gs
from growshell import api
from growshell.errors import GrowshellError

def test_dir_lists_the_public_names():
    assert {"load_case", "load_example", "design", "simulate", "Design", "Simulation", "SimulationSettings",
            "GrowshellError"} <= set(dir(gs))
    assert not [name for name in dir(gs) if name.startswith("_") and name != "__version__"]


#: The public names by kind: the case, design and simulation types, the functions over them and
#: the one error family (README "Python API").
PUBLIC_CLASSES = {"Case", "Compensation", "Design", "GrowthDesign", "GrowthHistory", "Loads", "MeshCase", "MeshDesign", "Fabrication",
                  "MeshSimulation", "ParametricSurface", "Simulation", "SimulationSettings", "Supports", "TriangleMesh"}
#: The protocols (typing.Protocol): what every design of either kind is.
PUBLIC_PROTOCOLS = {"DesignProtocol"}
PUBLIC_FUNCTIONS = {"bundled_examples", "compensate", "design", "example_names", "fabricate", "history_of", "load_case",
                    "load_example", "parse_case", "read_design", "save_design", "simulate"}


def test_the_public_names_are_the_classes_the_functions_and_the_error():
    assert set(gs.__all__) == PUBLIC_CLASSES | PUBLIC_PROTOCOLS | PUBLIC_FUNCTIONS | {"GrowshellError", "__version__"}
    assert gs.MeshSimulation is gs.Simulation  # one simulation type for both kinds of case
    assert {"kind", "case", "checks", "passed", "save", "read"} <= set(dir(gs.DesignProtocol)) | set(gs.DesignProtocol.__annotations__)
    assert gs.__version__ == importlib.metadata.version("growshell")
    assert issubclass(gs.GrowshellError, ValueError) and gs.GrowshellError.__module__ == "growshell.errors"
    assert gs.GrowthDesign is gs.Design  # the formula design under both names


@pytest.mark.parametrize("name", sorted(PUBLIC_CLASSES))
def test_every_public_class_is_a_documented_dataclass(name):
    cls = getattr(gs, name)
    assert inspect.isclass(cls) and dataclasses.is_dataclass(cls) and inspect.getdoc(cls)
    assert cls.__module__.startswith("growshell.")


@pytest.mark.parametrize("name", sorted(PUBLIC_FUNCTIONS))
def test_every_public_function_is_a_documented_growshell_function(name):
    function = getattr(gs, name)
    assert inspect.isfunction(function) and inspect.getdoc(function)
    assert function.__module__.startswith("growshell.") and function.__name__ == name


def test_resolving_every_public_name_loads_neither_ngsolve_nor_matplotlib():
    code = ("import growshell, sys; [getattr(growshell, name) for name in growshell.__all__]; "
            "print(sorted(m for m in ('matplotlib', 'ngsolve') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_import_growshell_is_light():
    code = "import growshell, sys; print(sorted(m for m in ('sympy', 'numpy', 'matplotlib', 'ngsolve') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_load_example_is_the_bundled_case_file(tmp_path):
    text = gs.bundled_examples()["sweet-melon"]
    (tmp_path / "sweet-melon.toml").write_text(text)
    from_file = gs.load_case(tmp_path / "sweet-melon.toml")
    example = gs.load_example("sweet-melon")
    assert example.name == from_file.name == "sweet-melon"
    assert (example.domain, example.reference, example.target, example.thickness) == (
        from_file.domain, from_file.reference, from_file.target, from_file.thickness)
    assert example.source == "sweet-melon.toml"


def test_unknown_example_names_the_choices():
    with pytest.raises(GrowshellError, match=r"unknown example 'banana' \(available: apple, bumpy-plate, cereus"):
        gs.load_example("banana")


def test_mesh_example_is_written_and_loaded(tmp_path):
    case = gs.load_example("plate-saddle", tmp_path)
    assert isinstance(case, gs.MeshCase) and case.reference_kind == "mesh"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        ".growshell-files.json", "plate-saddle-reference.obj", "plate-saddle-target.obj", "plate-saddle.toml"]
    reference, target = case.meshes()
    assert reference.n_faces == target.n_faces == 2 * 63 ** 2


def test_design_takes_a_case_or_its_path(tmp_path):
    path = tmp_path / "melon.toml"
    path.write_text(gs.bundled_examples()["sweet-melon"])
    from_path = gs.design(path, grid=(9, 5))
    from_case = gs.design(gs.load_case(path), grid=(9, 5))
    assert from_path.G0.shape == (9, 5, 3, 3)
    assert np.array_equal(from_path.G0, from_case.G0)
    # Eq:ExampleSphere: lambda1_0 = 8 cos(9 pi/40 (theta2 - 2)) along theta2 in [0, 4]
    assert np.allclose(from_path.fields["lambda1_0"][0], 8 * np.cos(9 * np.pi / 40 * (np.linspace(0, 4, 5) - 2)),
                       rtol=1e-14)
    with pytest.raises(TypeError, match="expected a Case or the path of a case file, not int"):
        gs.design(3)


def test_design_errors_name_the_case_file(tmp_path):
    path = tmp_path / "thick.toml"
    path.write_text(gs.bundled_examples()["sweet-melon"].replace("thickness = 0.02", "thickness = -1"))
    with pytest.raises(GrowshellError, match=rf"^{path}: shell.thickness"):
        gs.design(path)


def test_simulate_without_ngsolve_is_a_growshell_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ngsolve", None)  # import ngsolve raises ImportError
    with pytest.raises(GrowshellError, match=r"simulate needs NGSolve \(pip install 'growshell\[fem\]'\)"):
        gs.simulate(gs.load_example("sweet-melon"))


def test_simulate_designs_a_case_and_passes_the_settings(monkeypatch):
    """The facade's wiring, with the FE solve replaced: a case is designed first, settings
    override the case's [simulation] table, the progress callback reaches the solver."""
    fem = importlib.import_module("growshell.fem")
    monkeypatch.setattr(api, "require_fem", lambda: None)
    seen = {}

    def fake_simulate_growth(problem, settings, progress=None):
        seen.update(problem=problem, settings=settings, progress=progress)
        return "simulated"

    monkeypatch.setattr(fem, "simulate_growth", fake_simulate_growth, raising=False)
    callback = print
    case = gs.load_example("cereus-forbesii-spiralis")  # [simulation]: elements, path_order 4, factor 10
    assert gs.simulate(case, progress=callback, elements=(6, 3, 1), order=3) == "simulated"
    chosen = seen["settings"]
    assert (chosen.elements, chosen.order) == ((6, 3, 1), 3)  # the overrides win
    assert (chosen.path_order, chosen.path_thickness_factor) == (4, 10.0)  # the case file's table
    assert seen["progress"] is callback and seen["problem"].name == "cereus-forbesii-spiralis"
    assert seen["problem"].thickness == case.thickness


def test_unknown_simulation_setting_names_its_key(monkeypatch):
    monkeypatch.setattr(api, "require_fem", lambda: None)
    design = gs.design(gs.load_example("sweet-melon"), grid=(9, 5))
    with pytest.raises(GrowshellError, match=r"simulation\.colour"):
        gs.simulate(design, colour=3)


def test_both_kinds_of_design_follow_one_protocol(tmp_path):
    """A formula and a mesh design: the same DesignProtocol (kind, case, checks, passed,
    verdict, warnings, save, read), saved and read back by the same calls."""
    import growshell as gs
    from growshell.growth.validity import DesignProtocol
    from growshell.references import WIDER_CYLINDER_CASE

    formula = gs.design(gs.parse_case(WIDER_CYLINDER_CASE), grid=(11, 11))
    gs.load_example("plate-saddle", tmp_path / "case")
    mesh = gs.design(tmp_path / "case" / "plate-saddle.toml")
    for design, kind in ((formula, "formula"), (mesh, "mesh")):
        assert isinstance(design, DesignProtocol) and design.kind == kind
        assert design.passed and design.verdict.startswith("PASSED") and design.warnings == []
        out = design.save(tmp_path / kind, figures=False)
        back = type(design).read(out)
        assert back.kind == kind and back.case.name == design.case.name and back.passed
        assert gs.read_design(out).kind == kind
