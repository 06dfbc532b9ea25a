"""``growshell simulate CASE.toml --out DIR [--design DIR] [--grid N1 N2] [--no-progress] [--force]``.

Designs the growth tensor of the case (or reuses the output of an earlier
``growshell design`` run), simulates the growth with NGSolve and writes
``deformed_base.csv``, ``simulation.json``, ``growth.pvd`` (+ ``.vtu``) and PNG figures
into ``--out`` (completely or not at all).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
import time
from pathlib import Path

import numpy as np

from growshell.cli.options import add_output_args, check_output
from growshell.cli.progress import progress_renderer
from growshell.errors import GrowshellError

log = logging.getLogger("growshell.cli.simulate")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.toml", help="case file (TOML); its [simulation] table applies")
    add_output_args(parser)
    parser.add_argument("--design", type=Path, metavar="DIR", default=None,
                        help="reuse the output of 'growshell design' for this case instead of designing again")
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101), metavar=("N1", "N2"),
                        help="design grid when designing (default 101 101)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar or progress lines (warnings and the result still shown)")


#: the parts of a case that decide its growth tensor; a reused design must agree on them
DESIGN_FIELDS = ("domain", "reference", "target", "thickness", "change_of_variables")


def _check_same_geometry(designed_case, case, directory: Path) -> None:
    for name in DESIGN_FIELDS:
        if getattr(designed_case, name) != getattr(case, name):
            raise GrowshellError(f"--design {directory}: designed for another {name} than this case file "
                                 "(run growshell design again)")


@dataclasses.dataclass(frozen=True)
class _TabulatedDesign:
    """TODO(merge): stands in for ``Design.read`` (growth helper's branch): the tables of growth.npz."""

    case: object
    theta1: np.ndarray
    theta2: np.ndarray
    G0: np.ndarray
    G1: np.ndarray


def _read_growth_npz(directory: Path, case) -> _TabulatedDesign:
    path = directory / "growth.npz"
    if not path.is_file():
        raise GrowshellError(f"--design {directory}: no growth.npz (expected the output of 'growshell design')")
    try:
        with np.load(path) as data:
            table = [np.asarray(data[k], float) for k in ("theta1", "theta2", "G0", "G1")]
    except (OSError, KeyError, ValueError) as exc:
        raise GrowshellError(f"--design {path}: not a growth table ({exc})") from None
    t1, t2 = table[0], table[1]
    (a1, b1), (a2, b2) = case.domain.theta1, case.domain.theta2
    tol = 1e-9 * max(1.0, abs(b1 - a1), abs(b2 - a2))
    if max(abs(t1[0] - a1), abs(t1[-1] - b1), abs(t2[0] - a2), abs(t2[-1] - b2)) > tol:
        raise GrowshellError(f"--design {path}: grid [{t1[0]:g}, {t1[-1]:g}] x [{t2[0]:g}, {t2[-1]:g}] does not "
                             f"cover the case domain [{a1:g}, {b1:g}] x [{a2:g}, {b2:g}]")
    return _TabulatedDesign(case, *table)


def read_design(directory: Path, case):
    """The design saved in ``directory``, simulated with the settings of ``case``."""
    from growshell.growth import design as growth_design

    design_class = getattr(growth_design, "Design", None)
    if design_class is None or not hasattr(design_class, "read"):
        return _read_growth_npz(directory, case)  # TODO(merge): Design.read replaces this
    saved = design_class.read(directory)
    _check_same_geometry(saved.case, case, directory)
    return dataclasses.replace(saved, case=case)


def save_simulation(sim, out: Path, *, force: bool, protect: list) -> Path:
    """``sim.save(out, force=...)`` (contract 3; ``protect`` checked before the work)."""
    if hasattr(sim, "save"):
        return sim.save(out, force=force)
    # TODO(merge): Simulation.save comes with the FEM helper's branch; then only the line above stays
    from growshell.fem import write_outputs
    from growshell.io import atomic_output_dir

    with atomic_output_dir(out, command="simulate", force=force, protect=protect) as tmp:
        write_outputs(sim, tmp)
    return out


def _shape_error_rms(sim) -> float:
    shape_error = getattr(sim, "shape_error", None)
    return float(shape_error.rms) if hasattr(shape_error, "rms") else float(sim.rms_error)


def run(args: argparse.Namespace) -> int:
    from growshell import api

    start = time.perf_counter()
    protect = [args.case] + ([args.design] if args.design is not None else [])
    out = check_output(args, command="simulate", protect=protect)
    case = api.load_case(args.case)
    api.require_fem()
    if args.design is not None:
        design = read_design(Path(args.design), case)
        log.info("%s: growth from %s", case.name, args.design)
    else:
        design = api.design(case, grid=tuple(args.grid))
    progress = progress_renderer(case.name, enabled=not (args.no_progress or args.quiet), stream=sys.stderr)
    try:
        sim = api.simulate(design, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    save_simulation(sim, out, force=args.force, protect=protect)
    log.info("%s: shape error RMS %.2e (of the bounding-box diagonal); wrote %s in %.1f s", case.name,
             _shape_error_rms(sim), out, time.perf_counter() - start)
    return 0
