"""Design every bundled example and print the check residuals and the time of each phase.

    python benchmarks/design_examples.py [--grid N1 N2]

Accuracy: the metric check (G^T G against the target shell metric to first order in Z),
C^(0) - I and C^(1), and for the general case Eq:QG and F, M in eta coordinates.  Size of
the growth: the smallest and largest principal growth stretch at Z = 0 (dimensionless,
singular values of G - n (x) n).
"""

from __future__ import annotations

import argparse
import time
from importlib import resources

from growshell.case import parse_case
from growshell.growth.design import design


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", nargs=2, type=int, default=(101, 101))
    args = parser.parse_args()
    folder = resources.files("growshell") / "examples"
    print(f"grid {args.grid[0]} x {args.grid[1]}")
    print(f"{'case':26s} {'scheme':8s} {'metric Z^0':>11s} {'metric Z^1':>11s} {'C0 - I':>9s} {'C1':>9s} "
          f"{'Eq:QG':>9s} {'stretch':>13s} {'total s':>8s}  phases")
    for path in sorted(folder.iterdir(), key=lambda p: p.name):
        if not path.name.endswith(".toml"):
            continue
        case = parse_case(path.read_text(), source=path.name)
        start = time.perf_counter()
        result = design(case, grid=tuple(args.grid))
        total = time.perf_counter() - start
        c = result.checks
        qg = f"{c['QG']['residual']:9.1e}" if "QG" in c else f"{'-':>9s}"
        phases = ", ".join(f"{k} {v:.2f}" for k, v in result.timings.items())
        low, high = (c["validity"][f"principal_growth_stretch_{m}"]["Z=0"] for m in ("min", "max"))
        print(f"{case.name:26s} {result.scheme:8s} {c['metric']['order0']:11.1e} {c['metric']['order1']:11.1e} "
              f"{c['stress_free']['C0_minus_I']:9.1e} {c['stress_free']['C1']:9.1e} {qg} {low:6.3f}-{high:6.3f} "
              f"{total:8.2f}  {phases}")


if __name__ == "__main__":
    main()
