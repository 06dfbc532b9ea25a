"""Held and loaded shells against closed forms: the cantilever under its own weight (beam and
elastica) over a range of loads, and the thick tube under internal pressure (Lamé).

    python benchmarks/loads_references.py [--alphas 0.008 1 3 6] [--elements 8 16 32]

The strip: L = 1 m, width = thickness = 0.05 m, nu = 0.3, clamped at theta2 = 0, ``path =
"direct"``, order 4, n elements along; ``alpha = q L^3 / EI``.  The tube: radii 1 and 1.5 m,
12 m long, clamped at both ends, nu = 0, p = 100 Pa, order 4, 8 x 12 x 1 elements.  Errors
relative to the reference; time on an idle machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))

E, G, T = 906512.0, 9.81, 0.05


def cantilever(alpha: float, n: int) -> dict:
    import growshell as gs
    from growshell.references import CANTILEVER_CASE, cantilever_elastica

    density = alpha * E * T ** 2 / (12 * G)
    t0 = time.perf_counter()
    sim = gs.simulate(gs.parse_case(CANTILEVER_CASE), elements=(1, n, 1), order=4,
                      loads=gs.Loads(gravity=(0.0, 0.0, -G), density=density))
    seconds = time.perf_counter() - t0
    tip = np.isclose(sim.theta2, 1.0)
    dz = float((sim.base_positions[tip] - sim.target_positions[tip]).mean(axis=0)[2])
    delta, _, th = cantilever_elastica(alpha)
    reference = -delta + T / 2 * (1 - np.cos(th))      # the bottom fibre of the tip
    return {"alpha": alpha, "n": n, "fe": dz, "elastica": reference, "beam": -alpha / 8,
            "error": abs(dz / reference - 1), "seconds": seconds}


def tube() -> dict:
    import growshell as gs
    from growshell.references import PRESSURISED_TUBE_CASE, TUBE_PRESSURE, lame_inner_displacement

    t0 = time.perf_counter()
    sim = gs.simulate(gs.parse_case(PRESSURISED_TUBE_CASE), elements=(8, 12, 1), order=4)
    seconds = time.perf_counter() - t0
    mid = np.isclose(sim.theta2, 6.0)
    u_r = float(np.mean(np.hypot(*sim.base_positions[mid, :2].T)) - 1.0)
    lame = lame_inner_displacement(TUBE_PRESSURE, 1.0, 1.5, E, 0.0)
    return {"fe": u_r, "lame": lame, "error": abs(u_r / lame - 1), "seconds": seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alphas", nargs="+", type=float, default=[0.008, 1.0, 3.0, 6.0])
    parser.add_argument("--elements", nargs="+", type=int, default=[8, 16])
    args = parser.parse_args()
    print("| alpha = qL³/EI | elements | FE tip drop / L | elastica | beam (α/8) | FE vs elastica | time |")
    print("|---|---|---|---|---|---|---|")
    for alpha in args.alphas:
        for n in args.elements:
            r = cantilever(alpha, n)
            print(f"| {alpha:g} | {n} | {-r['fe']:.5f} | {-r['elastica']:.5f} | {-r['beam']:.5f} | "
                  f"{100 * r['error']:.2f} % | {r['seconds']:.0f} s |", flush=True)
    r = tube()
    print(f"\ntube: u_r(a) FE {r['fe']:.6e}, Lamé {r['lame']:.6e}, {100 * r['error']:.3f} % off, "
          f"{r['seconds']:.0f} s")


if __name__ == "__main__":
    main()
