"""The JSON Schemas of ``docs/schema/``: valid draft 2020-12 schemas, met by real design
summaries (formula and mesh), and able to fail (a required key removed, a wrong type).

The simulation and compensation outputs are validated where the FE tests write them
(``tests/fem``); here they are minimal documents of the documented form.
"""

from __future__ import annotations

import copy
import json

import pytest
from jsonschema import Draft202012Validator

from growshell.api import bundled_examples
from growshell.cli.main import main
from growshell.mesh_examples import plate_cap, plate_saddle
from growshell.references import WIDER_CYLINDER_CASE

from schema_check import SCHEMA_DIR, SCHEMA_NAMES, assert_matches_schema, load_schema, schema_errors

DRAFT = "https://json-schema.org/draft/2020-12/schema"


@pytest.mark.parametrize("name", SCHEMA_NAMES)
def test_each_schema_is_a_valid_draft_2020_12_schema(name):
    schema = load_schema(name)
    assert schema["$schema"] == DRAFT
    Draft202012Validator.check_schema(schema)
    assert schema["type"] == "object" and schema["required"]


# ---------------------------------------------------------------- summary.json of real designs
def _write(folder, files: dict[str, str]):
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder / next(iter(files))


def _designed(folder, files: dict[str, str], *options) -> dict:
    case = _write(folder, files)
    assert main(["-q", "design", str(case), "--out", str(folder / "out"), "--no-figures", *options]) == 0
    return json.loads((folder / "out" / "summary.json").read_text())


DESIGNS = {
    "special, exact thickness": ({"wider.toml": WIDER_CYLINDER_CASE}, ["--grid", "21", "11"]),
    "special, first order": ({"wider.toml": WIDER_CYLINDER_CASE + '[design]\nthickness_order = "first"\n'},
                             ["--grid", "21", "11"]),
    "general, analytic map": ({"cereus.toml": bundled_examples()["cereus-forbesii-spiralis"]}, ["--grid", "21", "21"]),
    "mesh, reference mesh": (plate_saddle(9), []),
    "mesh, flattened reference": (plate_cap(9), []),
}


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    """``designed(label)``: a copy of the summary.json of the design ``DESIGNS[label]`` (designed once)."""
    done = {}

    def summary(label: str) -> dict:
        if label not in done:
            files, options = DESIGNS[label]
            done[label] = _designed(tmp_path_factory.mktemp("design"), files, *options)
        return copy.deepcopy(done[label])

    return summary


@pytest.mark.parametrize("label", [pytest.param(k, marks=pytest.mark.slow) if k.startswith("general") else k
                                   for k in DESIGNS])
def test_design_summaries_match_the_schema(designed, label):
    assert_matches_schema(designed(label), "summary")


@pytest.mark.parametrize("change", [
    ("pop", "passed"), ("pop", "checks"), ("pop", "grid"), ("pop", "growth_functions"),
    ("set", "passed", "yes"), ("set", "warnings", [1]), ("set", "scheme", "hexahedra"),
    ("set", "grid", [21]), ("set", "reference", ["theta1", "theta2"]), ("set", "checks", {"metric": 1e-16}),
    ("set", "thickness", -0.02), ("set", "files", ["growth.csv"]),
])
def test_a_changed_formula_summary_fails(designed, change):
    summary = designed("special, exact thickness")
    assert_matches_schema(summary, "summary")
    if change[0] == "pop":
        summary.pop(change[1])
    else:
        summary[change[1]] = change[2]
    assert schema_errors(summary, "summary")


def test_a_mesh_summary_needs_its_mesh_keys(designed):
    summary = designed("mesh, reference mesh")
    for key in ("faces", "reference_kind", "bbox_diagonal"):
        broken = {k: v for k, v in summary.items() if k != key}
        assert schema_errors(broken, "summary") == [f"(top level): '{key}' is a required property"]
    assert schema_errors({**summary, "vertices": "81"}, "summary") == ["vertices: '81' is not of type 'integer'"]


def test_the_readme_example_checks_a_directory(designed, tmp_path, monkeypatch, capsys):
    """The Python block of docs/schema/README.md, run on a directory of two design summaries."""
    text = (SCHEMA_DIR / "README.md").read_text(encoding="utf-8")
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    for label in ("special, exact thickness", "mesh, reference mesh"):
        folder = tmp_path / "runs" / label.split(",")[0]
        folder.mkdir(parents=True)
        (folder / "summary.json").write_text(json.dumps(designed(label)))
    monkeypatch.chdir(SCHEMA_DIR.parents[1])
    exec(compile(code.replace('"runs/demo"', repr(str(tmp_path / "runs"))), "README.md", "exec"), {})
    assert capsys.readouterr().out.count("matches summary.schema.json") == 2


# ---------------------------------------------------------------- simulation.json, the unified form
_SHAPE_ERROR = {"rms": 1.6e-5, "max": 3.7e-5, "rms_abs": 1.1e-4, "max_abs": 2.4e-4, "bbox_diagonal": 6.6,
                "rms_nodes": 1.8e-5, "max_nodes": 3.3e-5, "mirror_rms": 0.13, "mirror_max": 0.24}
_MESH = {
    "formula": {"elements": [4, 2, 1], "order": 3, "periodic_theta1": False, "dofs": 1156, "free_coupling_dofs": 894,
                "pressure_order": 1, "integration_points": 512, "path_elements": [4, 2, 1], "path_order": 3,
                "growth_path_elements": [4, 2, 1], "path_dofs": 1092},
    "mesh": {"vertices": 25, "faces": 32, "layers": 1, "prisms": 32, "order": 2, "dofs": 729,
             "free_coupling_dofs": 441, "pressure_order": None, "integration_points": 192},
}


def _simulation(kind: str) -> dict:
    """A minimal simulation.json of the documented form (the values of a small run)."""
    return {
        "kind": kind, "growshell_version": "0.1.0", "source": "case.toml", "name": "case", "passed": True,
        "tolerance": 5e-4, "converged": True, "verdict": "passed when ...", "path_used": "compressible-start",
        "path": {"path": "compressible-start", "phases": ["growth", "thickness", "final"]},
        "mesh": dict(_MESH[kind]),
        "material": {"law": "neo-Hookean", "youngs_modulus": 906512.0, "poisson_ratio": 0.4995,
                     "incompressible": False},
        "growth": {"kind": "symbolic", "load": "linear", "thickness_order": "exact"},
        "thickness": 0.02,
        "supports": {"vertices": [27, 0, 42]},
        "loads": None,
        "steps": {"accepted": 10, "cutbacks": 0, "end_shape_error": {"rms": 1.9e-4, "max": 3.7e-4}},
        "thickness_continuation": {"thickness_factor_used": 5.0},
        "newton_iterations": {"path": 15, "final": 14, "total": 29},
        "growth_history": None,
        "final": {"converged": True, "correction_tolerance": 1e-10, "newton_correction": 4.2e-11},
        "shape_error": dict(_SHAPE_ERROR),
        "energy": {"elastic_energy": 4.4e-6, "distortion": None},
        "self_contact": {"pairs": 0, "fraction": 0.0, "closest": None, "target_distance": None},
        "warnings": [],
        "wall_time": {"final": 1.9, "total": 25.6},
        "cost": {"estimate": {"peak_MiB": 262.5, "time_s": {"low": 10.1, "high": 40.6},
                              "models": [{"role": "path", "order": 3, "formulation": "displacement", "dofs": 1092,
                                          "memory_MiB": 5.1},
                                         {"role": "final", "order": 3, "formulation": "mixed", "dofs": 1156,
                                          "memory_MiB": 7.4}]},
                 "limit_MiB": 18200.0, "limit_source": "MemAvailable",
                 "order": {"order": 3, "reason": "set by the user"}, "measured_peak_MiB": 391.2,
                 "measured": "the peak resident memory of the process so far (ru_maxrss)"},
        "settings": {"order": 3, "path": "compressible-start", "tolerance": 1e-10, "shape_tolerance": 5e-4,
                     "youngs_modulus": 906512.0, "poisson_ratio": 0.4995, "incompressible": False,
                     "supports": {"clamped": []}, "loads": {"density": 0.0}},
        "settings_given": ["order"],
        "ngsolve": "6.2.2608",
    }


_LOADS = {"gravity": [0.0, 0.0, -9.81], "density": 5.0, "pressure": 0.0, "pressure_face": "base",
          "load_after_growth": False, "body_force": [0.0, 0.0, -49.05], "ramp": "with the growth (load factor = s)",
          "load_steps": None, "snaps": []}
_HISTORY = {"kind": "designed", "steps": [{"s": 1.0, "newton": 3, "distortion": None, "shape_error_rms": 2.6e-5,
                                           "shape_error_max": 6.0e-5}],
            "max_distortion": None, "max_distortion_at_s": None, "max_shape_error_rms": 2.6e-5,
            "newton_per_step_mean": 3.0}


@pytest.mark.parametrize("kind", ["formula", "mesh"])
def test_a_minimal_simulation_of_either_kind_matches(kind):
    document = _simulation(kind)
    assert_matches_schema(document, "simulation")
    # the values that may be null, and their non-null forms
    assert_matches_schema({**document, "loads": _LOADS, "growth_history": _HISTORY, "source": None}, "simulation")


@pytest.mark.parametrize("key", load_schema("simulation")["required"])
def test_every_top_level_key_of_simulation_json_is_required(key):
    document = _simulation("formula")
    del document[key]
    assert schema_errors(document, "simulation") == [f"(top level): '{key}' is a required property"]


@pytest.mark.parametrize("kind, key", [("formula", k) for k in ("elements", "periodic_theta1", "path_dofs")]
                         + [("mesh", k) for k in ("vertices", "faces", "layers", "prisms")]
                         + [(kind, k) for kind in ("formula", "mesh") for k in ("order", "free_coupling_dofs",
                                                                                "pressure_order")])
def test_the_mesh_entry_needs_its_kinds_keys(kind, key):
    document = _simulation(kind)
    del document["mesh"][key]
    assert schema_errors(document, "simulation") == [f"mesh: '{key}' is a required property"]


@pytest.mark.parametrize("path, value", [
    (("passed",), "true"), (("converged",), 1), (("kind",), "hexahedra"), (("source",), 3),
    (("warnings",), ["ok", 2]), (("tolerance",), None), (("mesh", "elements"), [4, 2]),
    (("mesh", "dofs"), 1156.0 + 0.5), (("mesh", "periodic_theta1"), "no"), (("shape_error", "rms"), None),
    (("shape_error", "mirror_max"), "0.2"), (("energy", "elastic_energy"), "4e-6"), (("loads",), {}),
    (("growth_history",), {"kind": "designed"}), (("settings_given",), "order"), (("path_used",), "sideways"),
    (("cost", "measured_peak_MiB"), "391"), (("cost", "limit_source"), "guess"), (("cost", "order", "order"), 0),
])
def test_a_wrong_type_in_simulation_json_fails(path, value):
    document = _simulation("formula")
    target = document
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    errors = schema_errors(document, "simulation")
    assert errors and all(e.startswith("/".join(path)) for e in errors), errors


def test_shape_error_needs_every_measure():
    for key in _SHAPE_ERROR:
        document = _simulation("mesh")
        del document["shape_error"][key]
        assert schema_errors(document, "simulation") == [f"shape_error: '{key}' is a required property"]


def test_the_failure_names_the_json_path(tmp_path):
    document = _simulation("mesh")
    del document["mesh"]["prisms"]
    path = tmp_path / "simulation.json"
    path.write_text(json.dumps(document))
    with pytest.raises(AssertionError, match=r"simulation\.json does not match .*\n  mesh: 'prisms' is a required"):
        assert_matches_schema(path, "simulation")
    with pytest.raises(ValueError, match="schema name"):
        assert_matches_schema(document, "design")


# ---------------------------------------------------------------- compensation.json
_COMPENSATION = {
    "name": "plate", "reached": True, "reason": "shape error 2.426e-04 <= tolerance 0.0005", "tolerance": 5e-4,
    "shape_error": {"uncorrected": {"rms": 8.3e-4, "max": 2.5e-3}, "corrected": {"rms": 2.4e-4, "max": 7.1e-4},
                    "improvement": 3.4},
    "history": [{"iteration": 0, "rms": 8.3e-4, "max": 2.5e-3, "gradient_norm": 2.4e-3, "damping": None,
                 "newton": 0, "time": 0.0},
                {"iteration": 1, "rms": 2.4e-4, "max": 7.1e-4, "gradient_norm": None, "damping": 2.5e-4,
                 "newton": 3, "time": 1.2}],
    "correction": {"form": "G' = G (I + A + Z B)", "basis": "Chebyshev x Chebyshev", "degree": 0, "coefficients": 2,
                   "values": [8.2e-4, -6.0e-2]},
    "method": "Levenberg-Marquardt", "stress_free": False,
    "stress": {"von_mises_over_mu_max": 0.056, "von_mises_over_mu_rms": 0.019, "strain_max": 0.047,
               "elastic_energy": 2.2},
    "supports": {"clamped": ["boundary"], "dofs": 288}, "loads": _LOADS,
    "wall_time": {"uncorrected": 16.2, "correction": 1.6, "total": 18.0},
}


def test_a_minimal_compensation_matches():
    assert_matches_schema(_COMPENSATION, "compensation")
    mesh = copy.deepcopy(_COMPENSATION)
    mesh["correction"]["coordinates"] = "coordinates in the reference plate's plane"
    assert_matches_schema(mesh, "compensation")


@pytest.mark.parametrize("key", load_schema("compensation")["required"])
def test_every_top_level_key_of_compensation_json_is_required(key):
    document = copy.deepcopy(_COMPENSATION)
    del document[key]
    assert schema_errors(document, "compensation") == [f"(top level): '{key}' is a required property"]


@pytest.mark.parametrize("change", [
    lambda d: d.update(reached="yes"), lambda d: d.update(history=[]),
    lambda d: d["history"][1].update(rms=None), lambda d: d["shape_error"].pop("corrected"),
    lambda d: d["correction"].update(degree=1.5), lambda d: d["correction"].update(values=["0.1"]),
    lambda d: d["stress"].update(strain_max="big"), lambda d: d["wall_time"].pop("total"),
])
def test_a_wrong_compensation_fails(change):
    document = copy.deepcopy(_COMPENSATION)
    change(document)
    assert schema_errors(document, "compensation")
