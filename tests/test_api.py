"""The Python API facade (growshell.api, README 'Python API'): names, loading, design, simulate's wiring."""

from __future__ import annotations

import importlib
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


@pytest.mark.parametrize("name", sorted(set(gs.__all__) - {"__version__"}))
def test_every_public_name_resolves(name):
    assert getattr(gs, name) is not None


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
