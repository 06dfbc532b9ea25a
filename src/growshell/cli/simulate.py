"""``growshell simulate CASE.toml --out DIR [--design DIR]``: forward FE verification.

Designs the growth tensor of the case (or reuses ``DIR/growth.npz`` of an earlier
``growshell design`` run), simulates the growth with NGSolve and writes
``deformed_base.csv``, ``simulation.json``, ``growth.pvd`` (+ ``.vtu``) and PNG figures
into ``--out`` (atomically: nothing is left behind on failure or Ctrl-C).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np

from growshell.errors import GrowshellError

log = logging.getLogger("growshell.cli.simulate")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE", help="case file (TOML)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="output directory, written when the run succeeds; an existing one only if it "
                             "is an earlier 'growshell simulate' output (or with --force)")
    parser.add_argument("--force", action="store_true",
                        help="replace an existing output directory that growshell did not write "
                             "(never one holding the case file, the design or the current directory)")
    parser.add_argument("--design", type=Path, metavar="DIR", default=None,
                        help="reuse a design directory (its growth.npz: theta1, theta2, G0, G1) "
                             "instead of designing again")
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="design grid when designing (default 101 101)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _read_design(directory: Path, case):
    path = directory / "growth.npz"
    if not path.is_file():
        raise GrowshellError(f"{directory}: no growth.npz (expected the output of 'growshell design')")
    try:
        with np.load(path) as data:
            table = tuple(np.asarray(data[k], float) for k in ("theta1", "theta2", "G0", "G1"))
    except (OSError, KeyError, ValueError) as exc:
        raise GrowshellError(f"{path}: not a growth table ({exc})") from None
    t1, t2 = table[0], table[1]
    (a1, b1), (a2, b2) = case.domain.theta1, case.domain.theta2
    tol = 1e-9 * max(1.0, abs(b1 - a1), abs(b2 - a2))
    if abs(t1[0] - a1) > tol or abs(t1[-1] - b1) > tol or abs(t2[0] - a2) > tol or abs(t2[-1] - b2) > tol:
        raise GrowshellError(f"{path}: grid [{t1[0]:g}, {t1[-1]:g}] x [{t2[0]:g}, {t2[-1]:g}] does not cover "
                             f"the case domain [{a1:g}, {b1:g}] x [{a2:g}, {b2:g}]")
    return table


class _Bar:
    """A tqdm bar over the growth parameter s (0..1) on stderr, naming the solver phase.

    While it is shown, log records go through ``tqdm.write`` so they do not break the bar.
    """

    PHASES = {"growth": "growth", "transfer": "transfer to the final mesh", "thickness": "thickness continuation",
              "material": "material continuation", "final": "final solve"}

    def __init__(self, enabled: bool, name: str):
        self.bar = None
        self.name = name
        self._redirect = None
        if enabled:
            try:
                from tqdm import tqdm
                from tqdm.contrib.logging import logging_redirect_tqdm
            except ImportError:  # pragma: no cover - tqdm is a dependency of the fem extra
                return
            self.bar = tqdm(total=1000, desc=f"{name}: growth", file=sys.stderr,
                            bar_format="{desc} {percentage:3.0f}%|{bar}| {postfix[0]} [{elapsed}]",
                            postfix=["s = 0"], leave=True)
            self._redirect = logging_redirect_tqdm()  # the root logger's handler, its format kept
            self._redirect.__enter__()

    def __call__(self, s, info):
        if self.bar is None:
            return
        phase = info.get("phase", "growth")
        label = self.PHASES.get(phase, phase)
        if phase == "final":
            label += " done" if info.get("done", True) else " ..."
        self.bar.set_description_str(f"{self.name}: {label}", refresh=False)
        value = info.get("value")
        if phase == "growth":
            self.bar.postfix[0] = f"s = {s:.3f}"
        elif phase == "thickness" and value is not None:
            self.bar.postfix[0] = f"factor {value:.3g}"
        elif phase == "material" and value is not None:
            self.bar.postfix[0] = f"t = {value:.2f}"
        else:
            self.bar.postfix[0] = "s = 1"
        self.bar.update(max(0, int(round(1000 * s)) - self.bar.n))
        self.bar.refresh()

    def close(self):
        if self._redirect is not None:
            self._redirect.__exit__(None, None, None)
            self._redirect = None
        if self.bar is not None:
            self.bar.close()


def run(args: argparse.Namespace) -> int:
    from growshell.case import load_case
    from growshell.io import atomic_output_dir, check_output_dir

    try:
        from growshell.fem import GrowthProblem, settings_from_case, simulate_growth, write_outputs
        from growshell.fem.api import problem_from_design
        import ngsolve  # noqa: F401  - fail early and clearly without the fem extra
    except ImportError as exc:
        raise GrowshellError(f"simulate needs NGSolve (pip install growshell[fem]): {exc}") from None

    start = time.perf_counter()
    protect = [args.case] + ([args.design] if args.design is not None else [])
    check_output_dir(args.out, command="simulate", force=args.force, protect=protect)
    case = load_case(args.case)
    settings = settings_from_case(case.simulation)
    if args.design is not None:
        table = _read_design(Path(args.design), case)
        problem = GrowthProblem(reference=case.reference, target=case.target,
                                domain=(tuple(case.domain.theta1), tuple(case.domain.theta2)),
                                thickness=case.thickness, growth_table=table, name=case.name)
        log.info("%s: growth from %s/growth.npz (%d x %d grid)", case.name, args.design, table[0].size,
                 table[1].size)
    else:
        from growshell.growth.design import design

        result = design(case, grid=tuple(args.grid))
        problem = problem_from_design(case, result)
        log.info("%s: designed (%s case, %s growth)", case.name, result.scheme,
                 "symbolic" if problem.is_symbolic else "tabulated")
    bar = _Bar(not args.no_progress and not getattr(args, "quiet", False), case.name)
    try:
        with atomic_output_dir(args.out, command="simulate", force=args.force, protect=protect) as tmp:
            sim = simulate_growth(problem, settings, progress=bar)
            write_outputs(sim, tmp)
    finally:
        bar.close()
    s = sim.summary
    log.info("%s: shape error RMS %.2e, max %.2e (of the bbox diagonal), path %s, %d load steps, "
             "%d Newton iterations, %.1f s", case.name, sim.rms_error, sim.max_error, s["path_used"],
             s["steps"]["accepted"], s["newton_iterations"]["total"], time.perf_counter() - start)
    log.info("%s: wrote %s", case.name, args.out)
    return 0
