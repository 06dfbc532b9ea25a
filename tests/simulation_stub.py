"""A stand-in for :func:`growshell.api.simulate`, for tests of the command line around a simulation
(``growshell demo``) that need neither NGSolve nor its minutes (imported as
``from simulation_stub import stub_simulation``, like ``case_texts``)."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["StubSimulation", "stub_simulation"]


class StubSimulation:
    """What ``api.simulate`` returns, reduced to the verdict and ``save``: ``simulation.json``
    with ``passed``, written through the same atomic output directory as a real simulation."""

    def __init__(self, design, passed: bool, progress=None):
        self.design, self.passed = design, passed
        word = "PASSED" if passed else "FAILED"
        self.verdict = f"{word}: shape error RMS 1.00e-06 {'<=' if passed else '>'} tolerance 5e-04 (stub)"
        if progress is not None:  # one event per phase, as the solver reports them
            progress(0.5, {"phase": "growth", "step": 1, "newton": 2})
            progress(1.0, {"phase": "final", "done": True})

    def save(self, directory, *, force: bool = False, protect=()) -> Path:
        from growshell.io import atomic_output_dir

        with atomic_output_dir(directory, command="simulate", force=force, protect=protect) as tmp:
            (tmp / "simulation.json").write_text(json.dumps({"passed": self.passed, "case": self.design.case.name}))
        return Path(directory)


def stub_simulation(monkeypatch, *, passed: bool = True) -> list:
    """Replace ``api.simulate`` (and ``api.require_fem``) by :class:`StubSimulation`; return the
    list of the designs it was given, in order."""
    from growshell import api

    given = []

    def simulate(design, *, progress=None, **settings):
        given.append(design)
        return StubSimulation(design, passed, progress)

    monkeypatch.setattr(api, "require_fem", lambda: None)
    monkeypatch.setattr(api, "simulate", simulate)
    return given
