"""Render the simulation's progress events (:func:`growshell.fem.simulate_growth`) on stderr.

The solver calls ``progress(s, info)``: after each accepted load step (``info["phase"]``,
``info["step"]``, ``info["newton"]``, ``info["value"]``), before and after the final solve
(``info["done"]``), and after each Newton iteration of the long solves
(``info["newton_iteration"]``, ``info["correction"]``, ``info["energy_change"]``).

- :class:`TerminalProgress` (stderr is a terminal): one tqdm bar, one frame per event, log
  lines written above it.  The bar fills over each phase whose progress is known (the growth
  parameter s, the load factor, a final solve that is done) and is left out while it is not
  (the transfer, the thickness continuation, a final solve under way, the compensation).
- :class:`LogProgress` (a log file, a batch job): plain log lines, no ``\\r``: one when a
  phase starts, and at most one per load step or Newton iteration, only once ``heartbeat``
  seconds have passed since the last line (every one with ``-v``), so a log stays short and a
  long final solve never looks hung.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from typing import Callable, TextIO

log = logging.getLogger("growshell.cli.progress")

PHASES = {"growth": "growth", "transfer": "transfer to the final mesh", "thickness": "thickness continuation",
          "final": "final solve", "load": "load ramp", "compensate": "compensation"}


def phase_label(phase: str) -> str:
    return PHASES.get(phase, phase)


def phase_fraction(s: float, info: dict) -> float | None:
    """How far the event's phase has come, in [0, 1], or None where that is not known."""
    phase = info.get("phase", "growth")
    if phase == "growth":
        return s
    if phase == "load" and info.get("value") is not None:
        return info["value"]
    if phase == "final" and info.get("done"):
        return 1.0
    return None


def step_text(s: float, info: dict) -> str:
    """What one event says: the continuation parameter, or the Newton iteration."""
    if "newton_iteration" in info:
        text = f"Newton iteration {info['newton_iteration']}, correction {info.get('correction', float('nan')):.2e}"
        change = info.get("energy_change")
        return text if change is None else f"{text}, energy change {change:.2e}"
    phase, value = info.get("phase", "growth"), info.get("value")
    if phase == "growth":
        text = f"s = {s:.3f}"
    elif phase == "thickness" and value is not None:
        text = f"thickness factor {value:.3g}"
    elif phase == "final":
        text = "done" if info.get("done", True) else "started"
    elif phase == "load" and value is not None:
        text = f"load factor {value:.3f}"
    elif phase == "compensate" and value is not None:
        text = f"shape error {value:.2e}"
    else:
        text = "s = 1"
    if "step" in info and phase != "final":
        text += f", step {info['step']}"
    if info.get("newton") is not None:
        text += f", {info['newton']} Newton iterations"
    return text


class LogProgress:
    """Plain log lines (no ``\\r``): one when a phase starts and when the final solve ends; a load
    step or Newton iteration once ``heartbeat`` seconds have passed since the last line (every
    one at DEBUG, ``-v``), so a log stays short and a long solve never looks hung."""

    def __init__(self, name: str, heartbeat: float = 10.0, clock: Callable[[], float] = time.monotonic):
        self.name = name
        self.heartbeat = heartbeat
        self.clock = clock
        self._phase = None
        self._last_line = -float("inf")

    def __call__(self, s: float, info: dict) -> None:
        phase, now = info.get("phase", "growth"), self.clock()
        if phase != self._phase:
            self._phase, self._last_line = phase, now
            log.info("%s: %s", self.name, phase_label(phase))
        if phase == "final" and "done" in info:
            if info["done"]:
                log.info("%s: %s: %s", self.name, phase_label(phase), step_text(s, info))
            return
        level = logging.DEBUG
        if now - self._last_line >= self.heartbeat:
            level, self._last_line = logging.INFO, now
        log.log(level, "%s: %s: %s", self.name, phase_label(phase), step_text(s, info))

    def close(self) -> None:
        pass


class TerminalProgress:
    """One tqdm bar on ``stream`` (one frame per event); log records go above it.  The bar starts
    empty in each phase and shows only while the phase's progress is known
    (:func:`phase_fraction`): a phase under way with no measure of progress is its name, the
    latest step and the elapsed time, never a full bar."""

    STEPS = 1000
    KNOWN = "{desc} {percentage:3.0f}%|{bar}| {postfix[0]} [{elapsed}]"
    UNKNOWN = "{desc}: {postfix[0]} [{elapsed}]"

    def __init__(self, name: str, stream: TextIO):
        from tqdm import tqdm
        from tqdm.contrib.logging import logging_redirect_tqdm

        self.name = name
        self.bar = tqdm(total=self.STEPS, desc=f"{name}: growth", file=stream, leave=True,
                        bar_format=self.KNOWN, postfix=[""])
        self._redirect = logging_redirect_tqdm()  # the root handler's format kept
        self._redirect.__enter__()
        self._phase = None
        self._known = True

    def __call__(self, s: float, info: dict) -> None:
        phase = info.get("phase", "growth")
        if phase != self._phase:
            self._phase, self._known = phase, False
            self.bar.n = 0
            log.info("%s: %s", self.name, phase_label(phase))
        fraction = phase_fraction(s, info)
        if fraction is not None:
            self._known = True
            self.bar.n = max(self.bar.n, min(self.STEPS, int(round(self.STEPS * fraction))))
        # a Newton iteration keeps the bar of its phase's last step
        self.bar.bar_format = self.KNOWN if self._known else self.UNKNOWN
        self.bar.set_description_str(f"{self.name}: {phase_label(phase)}", refresh=False)
        self.bar.postfix[0] = step_text(s, info)
        self.bar.refresh()

    def close(self) -> None:
        if self._redirect is not None:
            self._redirect.__exit__(None, None, None)
            self._redirect = None
        self.bar.close()


def progress_renderer(name: str, *, enabled: bool = True, stream: TextIO | None = None):
    """The renderer for ``stream`` (default stderr): None when disabled, a bar on a terminal,
    log lines otherwise (also when tqdm is not installed)."""
    if not enabled:
        return None
    stream = sys.stderr if stream is None else stream
    if getattr(stream, "isatty", lambda: False)():
        try:
            return TerminalProgress(name, stream)
        except ImportError:  # tqdm comes with the fem extra
            pass
    return LogProgress(name)


@contextlib.contextmanager
def shown_progress(name: str, args):
    """The progress renderer of a command's long run (none with ``--no-progress`` or ``-q``),
    closed when the run ends, also by an error or Ctrl-C."""
    from growshell.fem.parallel import is_root

    shown = not (args.no_progress or args.quiet) and is_root()   # under MPI: rank 0's bar only
    progress = progress_renderer(name, enabled=shown, stream=sys.stderr)
    try:
        yield progress
    finally:
        if progress is not None:
            progress.close()
