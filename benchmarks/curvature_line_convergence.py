"""Convergence and cost of the numeric change of variables theta -> eta (general case, Eq:GT2).

For the bundled general-case examples (the pumpkin tendril; the Cereus forbesii spiralis
without its analytic map) this prints, against the resolution of the numeric curvature-line
coordinates (nodes along the leaves x leaves per family), the design's residuals: the
metric check (J_X^T G^T G J_X = J_x^T J_x at orders Z^0 and Z^1), F and M of x*(eta), and
C^(0) - I, C^(1); then the automatic resolution and the wall time of a full ``design`` on
the 101 x 101 grid, numeric and (for the Cereus) analytic.

Run:  python benchmarks/curvature_line_convergence.py [--grid N] [--repeat R]
"""

from __future__ import annotations

import argparse
import time
from importlib import resources

from growshell.case import parse_case
from growshell.growth.design import design
from growshell.growth.general import design_general

EXAMPLES = ("pumpkin-tendril", "cereus-forbesii-spiralis")
RESOLUTIONS = ((9, 8), (17, 16), (33, 32), (65, 64), (129, 128))


def case_of(name: str, analytic: bool = False):
    text = (resources.files("growshell") / "examples" / f"{name}.toml").read_text()
    if not analytic:
        text = text.split("[change_of_variables]")[0]
    return parse_case(text, source=name)


def residuals(d) -> str:
    c = d.checks
    return (f"{c['metric']['order0']:10.2e} {c['metric']['order1']:10.2e} {c['eta_net']['max_F_relative']:10.2e} "
            f"{c['eta_net']['max_M_relative']:10.2e} {c['stress_free']['C0_minus_I']:10.2e} "
            f"{c['stress_free']['C1']:10.2e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=101)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    grid = (args.grid, args.grid)
    head = f"{'resolution':>12} {'metric Z^0':>10} {'metric Z^1':>10} {'F*':>10} {'M*':>10} {'C0 - I':>10} {'C1':>10}"
    for name in EXAMPLES:
        print(f"\n{name}: numeric change of variables, {grid[0]} x {grid[1]} grid")
        print(head + f" {'eta [s]':>8}")
        for resolution in RESOLUTIONS:
            d = design_general(case_of(name), grid, resolution=resolution, strict=False)
            print(f"{str(resolution):>12} {residuals(d)} {d.timings['change_of_variables']:8.3f}")
        best = None
        for _ in range(args.repeat):
            start = time.perf_counter()
            d = design(case_of(name), grid)
            wall = time.perf_counter() - start
            best = wall if best is None else min(best, wall)
        report = d.change_of_variables.report["fans"]
        auto = ", ".join(f"{k}: {v['nodes']} x {v['leaves']} ({v['basis']})" for k, v in report.items())
        print(f"{'automatic':>12} {residuals(d)}   [{auto}]")
        print(f"design({name}) numeric: best of {args.repeat}: {best:.3f} s; phases of the last: "
              + ", ".join(f"{k} {v:.3f}" for k, v in d.timings.items()))
        if "change_of_variables" in (resources.files("growshell") / "examples" / f"{name}.toml").read_text():
            start = time.perf_counter()
            d = design(case_of(name, analytic=True), grid)
            print(f"design({name}) analytic map: {time.perf_counter() - start:.3f} s "
                  f"(symbolic {d.timings.get('symbolic', 0.0):.3f} s); residuals {residuals(d)}")


if __name__ == "__main__":
    main()
