"""The paper's examples along their bundled growth histories: an independent check of each
history and its FE simulation from the reference.

    python benchmarks/paper_histories.py check pumpkin-tendril [--s 401] [--grid 61]
    python benchmarks/paper_histories.py simulate pumpkin-tendril apple [--thickness 0.01]

``check`` samples the ``[growth_path]`` itself (SymPy derivatives lambdified to NumPy, no
growshell geometry code): on a grid of s in (0, 1] and of theta it reports the smallest
``|g1 x g2| / (|g1| |g2|)`` (regularity), whether the normal ever turns over between two
samples of s, the largest ``|kappa|`` and so the margin ``1 - 2h max|kappa|`` (thinness), and
the limit s -> 0 and the value at s = 1 of each component (SymPy).  ``simulate`` runs
``growshell.simulate`` on the bundled case (its thickness replaced with ``--thickness``) and
prints the shape error, the warnings, the load steps and the time, with the machine's load
average beside it (the FE timings are noisy on a shared machine).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import sympy as sp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

EXAMPLES = ROOT / "src" / "growshell" / "examples"
THETA1, THETA2, S = sp.symbols("theta1 theta2 s", real=True)


def check_history(name: str, s_samples: int = 401, grid: int = 61) -> dict:
    """The margins of the bundled history of ``name`` (module docstring)."""
    data = tomllib.loads((EXAMPLES / f"{name}.toml").read_text())
    symbols = {"theta1": THETA1, "theta2": THETA2, "s": S, "pi": sp.pi}
    r = sp.Matrix([sp.sympify(c, locals=symbols) for c in data["growth_path"]["position"]])
    (a1, b1), (a2, b2) = ([float(sp.sympify(v, locals=symbols)) for v in data["domain"][k]] for k in ("theta1", "theta2"))
    thickness = float(data["shell"]["thickness"])
    d1, d2 = r.diff(THETA1), r.diff(THETA2)
    f = sp.lambdify((THETA1, THETA2, S), [*r, *d1, *d2, *d1.diff(THETA1), *d1.diff(THETA2), *d2.diff(THETA2)], "numpy")
    T1, T2 = np.meshgrid(np.linspace(a1, b1, grid), np.linspace(a2, b2, grid), indexing="ij")
    out = {"min_regularity": np.inf, "max_kappa": 0.0, "normal_turns_over_at": None}
    previous = None
    for s in np.linspace(1e-6, 1.0, s_samples):
        v = [np.broadcast_to(np.asarray(q, float), T1.shape) for q in f(T1, T2, s)]
        _, g1, g2, g11, g12, g22 = (np.stack(v[3 * i:3 * i + 3], -1) for i in range(6))
        a = np.cross(g1, g2)
        la = np.linalg.norm(a, axis=-1)
        regularity = la / (np.linalg.norm(g1, axis=-1) * np.linalg.norm(g2, axis=-1))
        n = a / la[..., None]
        E, F, G = (g1 * g1).sum(-1), (g1 * g2).sum(-1), (g2 * g2).sum(-1)
        L, M, N = (g11 * n).sum(-1), (g12 * n).sum(-1), (g22 * n).sum(-1)
        K, H = (L * N - M * M) / (E * G - F * F), (E * N - 2 * F * M + G * L) / (2 * (E * G - F * F))
        root = np.sqrt(np.maximum(H * H - K, 0.0))
        kappa = np.maximum(np.abs(H + root), np.abs(H - root))
        if previous is not None and out["normal_turns_over_at"] is None and ((previous * n).sum(-1) <= 0).any():
            out["normal_turns_over_at"] = float(s)
        previous = n
        if regularity.min() < out["min_regularity"]:
            out["min_regularity"], out["min_regularity_s"] = float(regularity.min()), float(s)
        if kappa.max() > out["max_kappa"]:
            out["max_kappa"], out["max_kappa_s"] = float(kappa.max()), float(s)
    out["thin_margin"] = 1.0 - thickness * out["max_kappa"]
    out["start"] = [str(sp.simplify(sp.limit(c, S, 0))) for c in r]
    out["end"] = [str(sp.simplify(c.subs(S, 1))) for c in r]
    return out


def simulate_example(name: str, thickness: float | None = None) -> dict:
    import growshell
    from growshell.case import parse_case

    text = growshell.example_files(name)[f"{name}.toml"]
    if thickness is not None:
        text = re.sub(r"(?m)^thickness = [0-9.eE+-]+$", f"thickness = {thickness!r}", text)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    try:
        sim = growshell.simulate(parse_case(text, f"{name}.toml"))
    except growshell.GrowshellError as error:
        return {"case": name, "error": str(error), "time_s": time.perf_counter() - t0, "load": load}
    summary = sim.summary
    return {"case": name, "rms": sim.shape_error.rms, "warnings": summary["warnings"],
            "steps": summary["steps"]["accepted"], "time_s": time.perf_counter() - t0, "load": load}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("check", "simulate"))
    ap.add_argument("names", nargs="+")
    ap.add_argument("--s", type=int, default=401, help="samples of s (check)")
    ap.add_argument("--grid", type=int, default=61, help="samples of each theta (check)")
    ap.add_argument("--thickness", type=float, default=None, help="2h instead of the case file's (simulate)")
    args = ap.parse_args(argv)
    for name in args.names:
        result = check_history(name, args.s, args.grid) if args.what == "check" else simulate_example(name, args.thickness)
        print(name, result, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
