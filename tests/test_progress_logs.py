"""Progress and logs: the terminal bar, the compensation loop's log lines, the simulate log
line, the thickness factor recorded in simulation.json."""

from __future__ import annotations

import io
import logging
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from growshell.cli import progress as progress_module


# ------------------------------------------------------------------------------- the bar
class _FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def _frames(events):
    pytest.importorskip("tqdm")
    stream = _FakeTerminal()
    renderer = progress_module.progress_renderer("melon", stream=stream)
    assert isinstance(renderer, progress_module.TerminalProgress)
    frames = []
    for s, info in events:
        renderer(s, info)
        frames.append(stream.getvalue().split("\r")[-1])
    renderer.close()
    return frames


def _bar(frame: str) -> str | None:
    """The bar of a frame (between the two '|'), None when the frame has none."""
    found = re.search(r"(\d+)%\|(.*)\|", frame)
    return None if found is None else found.group(0)


def test_a_final_solve_under_way_shows_no_full_bar():
    growth = [(s, {"phase": "growth", "step": k, "newton": 4, "value": s}) for k, s in enumerate((0.5, 1.0), 1)]
    started = (1.0, {"phase": "final", "done": False, "step": 2})
    newton = (1.0, {"phase": "final", "newton_iteration": 1, "correction": 0.1, "energy_change": -0.1})
    done = (1.0, {"phase": "final", "done": True, "step": 2, "newton": 1})
    frames = _frames([*growth, started, newton, done])
    assert "50%" in frames[0] and "100%" in frames[1]  # the growth's progress is s
    for frame in frames[2:4]:  # under way: the phase, the step, the time; no percentage, no bar
        assert "final solve" in frame and _bar(frame) is None and "100%" not in frame, frame
    assert "started" in frames[2] and "Newton iteration 1" in frames[3]
    assert "final solve 100%" in frames[4] and "done" in frames[4]


def test_each_phase_with_known_progress_starts_its_bar_empty():
    events = [(1.0, {"phase": "growth", "step": 3, "newton": 4, "value": 1.0}),
              (1.0, {"phase": "thickness", "step": 4, "newton": 3, "value": 2.0}),
              (1.0, {"phase": "load", "step": 1, "newton": 2, "value": 0.25}),
              (1.0, {"phase": "load", "newton_iteration": 1, "correction": 0.1, "energy_change": None}),
              (1.0, {"phase": "load", "step": 2, "newton": 2, "value": 1.0}),
              (1.0, {"phase": "compensate", "step": 0, "value": 1e-2})]
    frames = _frames(events)
    assert "100%" in frames[0]
    assert _bar(frames[1]) is None and "thickness factor 2" in frames[1]
    assert " 25%" in frames[2] and " 25%" in frames[3] and "100%" in frames[4]  # the load factor
    assert _bar(frames[5]) is None and "compensation" in frames[5]


def test_phase_fraction():
    fraction = progress_module.phase_fraction
    assert fraction(0.3, {"phase": "growth"}) == 0.3
    assert fraction(1.0, {"phase": "load", "value": 0.5}) == 0.5
    assert fraction(1.0, {"phase": "final", "done": False}) is None
    assert fraction(1.0, {"phase": "final", "done": True}) == 1.0
    for phase in ("transfer", "thickness", "compensate"):
        assert fraction(1.0, {"phase": phase, "value": 2.0}) is None


# ------------------------------------------------------------ the compensation loop's log
class _Vector:
    """What the loop does with NGSolve vectors: ``v.data = w``, ``v.data += a * w``."""

    def __init__(self, values):
        self.values = np.array(values, float)

    @property
    def data(self):
        return self

    @data.setter
    def data(self, other):
        self.values = np.array(other.values, float)

    def __iadd__(self, other):
        self.values = self.values + other.values
        return self

    def __rmul__(self, a):
        return _Vector(a * self.values)


class _LinearCompensator:
    """A compensator whose equilibrium is the state ``x = c`` (two coefficients) and whose
    residual is ``A x - b`` (six numbers, two points): a fit that cannot reach zero."""

    A = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0], [0.5, -1.0], [2.0, 0.3], [0.0, 1.0]])
    b = np.array([1.0, -2.0, 0.5, 3.0, 1.0, -1.0])

    def __init__(self):
        self.model = SimpleNamespace(new_vector=lambda: _Vector(np.zeros(2)))
        self.x = _Vector(np.zeros(2))
        self.c = np.zeros(2)

    def residual(self, x):
        return self.A @ x.values - self.b

    def sensitivities(self, x):
        return self.A.copy(), [_Vector(e) for e in np.eye(2)]

    def apply(self, c):
        self.c = np.asarray(c, float).copy()

    def solve(self, x, final=False):
        x.values = self.c.copy()
        return SimpleNamespace(converged=True, iterations=1, reason="")


def test_compensation_logs_each_gradient_with_the_iteration_it_belongs_to(caplog):
    from growshell.fem.compensation.fit import fit_correction

    events = []

    def progress(s, info):
        events.append((len(caplog.records), info))

    with caplog.at_level(logging.INFO, logger="growshell.fem.compensation.fit"):
        out = fit_correction(_LinearCompensator(), tolerance=1e-12, max_iterations=5, progress=progress)
    history = {step.iteration: step for step in out.history}
    lines = [r.getMessage() for r in caplog.records if "compensate: iteration" in r.getMessage()]
    assert len(lines) == len(out.history) - 1 >= 2
    for line in lines:
        found = re.search(r"iteration (\d+), shape error RMS (\S+) .*from iteration (\d+) \(gradient (\S+)\)", line)
        assert found, line
        it, rms, of, gradient = int(found[1]), float(found[2]), int(found[3]), float(found[4])
        assert math.isclose(rms, history[it].rms, rel_tol=1e-3)
        assert of == it - 1 and math.isclose(gradient, history[of].gradient_norm, rel_tol=1e-2), line
    # the heading (the phase's first progress event) comes before the first iteration's line
    first_line = next(i for i, r in enumerate(caplog.records) if "compensate: iteration" in r.getMessage())
    assert events[0][1]["phase"] == "compensate" and events[0][1]["step"] == 0 and events[0][0] <= first_line
    assert math.isclose(events[0][1]["value"], out.history[0].rms)


# ------------------------------------------------------------------- the simulate log line
@pytest.mark.parametrize("periodic, words", [(True, "theta1 closed (periodic)"), (False, "theta1 open")])
def test_simulate_log_says_in_words_whether_theta1_is_closed(monkeypatch, caplog, periodic, words):
    pytest.importorskip("ngsolve")
    import growshell.fem.pipeline.phases as phases
    import growshell.fem.measurement.report as report
    from growshell.fem.pipeline import simulate as api

    disc = SimpleNamespace(elements=(4, 8, 1), order=2)
    the_plan = SimpleNamespace(final=disc, growth=disc, path="direct", periodic=periodic)
    from growshell.fem.discretisations.shells import FormulaShell

    shell = SimpleNamespace(describe_elements=lambda e: "x".join(map(str, e)),
                            describe_closure=lambda p: FormulaShell.describe_closure(None, p))
    monkeypatch.setattr(api, "new_run", lambda *a, **k: SimpleNamespace(timings={}, name="tube", shell=shell))
    monkeypatch.setattr(api, "checked_cost", lambda *a, **k: {})
    monkeypatch.setattr(phases, "run_phases", lambda run: None)
    monkeypatch.setattr(report, "postprocess", lambda run: "result")
    with caplog.at_level(logging.INFO, logger="growshell.fem.pipeline.simulate"):
        assert api._execute(SimpleNamespace(name="tube"), SimpleNamespace(threads=1), the_plan, None) == "result"
    line = next(r.getMessage() for r in caplog.records if r.getMessage().startswith("simulate tube"))
    assert line.endswith(words) and "periodic=" not in line


# --------------------------------------------------------- the thickness factor recorded
def test_the_record_names_the_thickness_factor_used():
    """One record for formula and mesh runs (report._steps of the one pipeline)."""
    from growshell.fem.measurement.report import THICKNESS_FACTOR_NOTE, _steps

    log = SimpleNamespace(steps=2, tried=2, cutbacks=0, s_history=[0.5, 1.0], its_history=[3, 3], outer=0,
                          snaps=0, newton=6)
    run = SimpleNamespace(logs={"growth": log, "thickness": log, "transfer": log, "load": log},
                          path_end=None, thickness_factor=math.sqrt(5.0), final=SimpleNamespace(iterations=2))
    record = _steps(run)["thickness_continuation"]
    assert record["thickness_factor_used"] == pytest.approx(math.sqrt(5.0))
    assert "path_thickness_factor" not in record and record["note"] == THICKNESS_FACTOR_NOTE
    assert "settings.path_thickness_factor" in record["note"]
    assert set(record) == {"thickness_factor_used", "note", "steps", "cutbacks", "newton"}
