"""[simulation.supports] and [simulation.loads]: parsing, validation, the case file written back."""

from __future__ import annotations

import dataclasses

import pytest

import growshell as gs
from growshell.errors import GrowshellError
from growshell.growth.design_files import case_toml
from growshell.loads import Loads, Supports, clamped_edges
from growshell.references import STRIP_CASE

STRIP = STRIP_CASE + "[simulation]\norder = 3\n"
HELD = '[simulation.supports]\nclamped = ["theta2 = 0"]\n'
WEIGHT = '[simulation.loads]\ngravity = [0.0, 0.0, -9.81]\ndensity = 1100.0\n'


def test_supports_and_loads_are_read_and_written_back():
    case = gs.parse_case(STRIP + HELD + WEIGHT + "load_after_growth = true\n")
    sim = case.simulation
    assert sim.supports == Supports(clamped=("theta2 = 0",))
    assert sim.loads.body_force == pytest.approx((0.0, 0.0, -9.81 * 1100.0))
    assert sim.loads.load_after_growth and sim.loads.any
    text = case_toml(dataclasses.replace(case, text=""))
    assert "[simulation.supports]" in text and "load_after_growth = true" in text
    assert gs.parse_case(text).simulation == sim
    assert sim.as_dict()["loads"]["density"] == 1100.0


def test_defaults_hold_and_load_nothing():
    sim = gs.parse_case(STRIP).simulation
    assert not sim.supports.held and not sim.loads.any


@pytest.mark.parametrize("entry, face", [("theta2 = 0", "theta2_start"), ("theta2=1", "theta2_end"),
                                         ("theta1 = 1/20", "theta1_end"), ("theta1_start", "theta1_start")])
def test_edges_name_the_domain_bounds(entry, face):
    assert clamped_edges(Supports(clamped=(entry,)), ((0.0, 0.05), (0.0, 1.0))) == (face,)


@pytest.mark.parametrize("table, message", [
    ('[simulation.supports]\nclamped = ["theta2 = 0.5"]\n', "supports.clamped[0]: expected an edge of the domain"),
    ('[simulation.supports]\nclamped = "theta2 = 0"\n', "supports.clamped: expected a list"),
    ('[simulation.supports]\nclamped = ["theta3 = 0"]\n', "supports.clamped[0]: expected \"theta1 = <bound>\""),
    ('[simulation.supports]\nclamped = ["theta2 = x"]\n', "supports.clamped[0]: expected a number or a constant"),
    ('[simulation.supports]\nclamp = ["theta2 = 0"]\n', "simulation.supports: unknown key 'clamp'"),
    (HELD + '[simulation.loads]\ndensity = -1.0\n', "loads.density: expected a number >= 0"),
    (HELD + '[simulation.loads]\ngravity = [0.0, -9.81]\n', "loads.gravity: expected a list of 3 numbers"),
    (HELD + '[simulation.loads]\ngravity = [0.0, "g", 1.0]\n', "loads.gravity[1]: expected a finite number"),
    (HELD + '[simulation.loads]\ngravity = [0.0, 0.0, -9.81]\n', "loads.density: expected a positive number"),
    (HELD + '[simulation.loads]\npressure = "high"\n', "loads.pressure: expected a finite number"),
    (HELD + '[simulation.loads]\npressure_face = "side"\n', "loads.pressure_face: expected one of"),
    (HELD + '[simulation.loads]\nload_after_growth = 1\n', "loads.load_after_growth: expected true or false"),
    (HELD + '[simulation.loads]\nwind = 1.0\n', "simulation.loads: unknown key 'wind'"),
    (WEIGHT, "simulation.loads: a loaded shell needs clamped edges"),
    (HELD + '[simulation.loads]\npressure = 10.0\n', "simulation.loads.pressure: the base face has free edges"),
])
def test_bad_tables_are_one_line_errors(table, message):
    with pytest.raises(GrowshellError) as info:
        gs.parse_case(STRIP + table, "case.toml")
    text = str(info.value)
    assert text.startswith("case.toml: ") and message in text and "\n" not in text


def test_a_closed_reference_has_no_theta1_edges():
    tube = STRIP.replace('theta1 = [0.0, 0.05]', 'theta1 = [0.0, "2*pi"]').replace(
        '["theta1", "theta2", "0"]', '["cos(theta1)", "sin(theta1)", "theta2"]')
    with pytest.raises(GrowshellError, match=r"supports.clamped\[0\]: expected a theta2 edge"):
        gs.parse_case(tube + '[simulation.supports]\nclamped = ["theta1 = 0"]\n')
    # both ends held: the pressure face (a closed tube wall) has no free edge
    held = gs.parse_case(tube + '[simulation.supports]\nclamped = ["theta2 = 0", "theta2 = 1"]\n'
                         '[simulation.loads]\npressure = 5.0\n')
    assert held.simulation.loads.pressure == 5.0


def test_loads_and_supports_as_python_values():
    with pytest.raises(GrowshellError, match="loads.pressure_face"):
        Loads(pressure_face="inside")
    from growshell.settings import settings_from_case

    assert settings_from_case(None, loads={"pressure": 2.0}).loads == gs.Loads(pressure=2.0)


def test_mesh_clamped_vertices_name_loops_and_vertices():
    import numpy as np

    from growshell.loads import free_boundary_vertices, mesh_clamped_vertices

    # a 3 x 3 vertex grid with its centre vertex 4 inside
    faces = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6], [4, 5, 8], [4, 8, 7]])
    held, words = mesh_clamped_vertices(Supports(clamped=("boundary",)), faces, 9)
    assert list(held) == [0, 1, 2, 3, 5, 6, 7, 8] and words == ["every boundary loop (1)"]
    held, words = mesh_clamped_vertices(Supports(clamped=("loop 0", 4)), faces, 9)
    assert 4 in held and words[1] == "vertex 4"
    assert list(free_boundary_vertices(np.array([0, 1, 2]), faces)) == [3, 5, 6, 7, 8]
    for entry, message in (("loop 1", "a loop number below 1"), (9, "a vertex number below 9"),
                           ("theta2 = 0", "\"boundary\", \"loop K\" or a vertex number")):
        with pytest.raises(GrowshellError, match=message):
            mesh_clamped_vertices(Supports(clamped=(entry,)), faces, 9)
