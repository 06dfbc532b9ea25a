"""Growth histories of mesh cases: the ramp, the straight blend and a two-stage history, side by side.

    python benchmarks/mesh_histories.py [--cases plate-cap bumpy-plate] [--paths ramp blend stages]
                                        [--out docs/mesh_histories.jsonl]

Each bundled mesh example (:mod:`growshell.mesh_examples`, default resolution, order 2, one prism
layer) is simulated

- by the ramp (``path = "compressible-start"``, the default),
- by the blend ``x_s = (1 - s) X + s x`` (``path = "blend"``),
- by a two-stage history (``[growth_path] meshes``, at s = 0.4 and 0.7), geometrically meaningful:
  plate-cap: spherical caps of curvature s / R, turned from the flattened plate's placement (LSCM
  turns the plate in its plane) to the target's as s grows; bumpy-plate: the three bumps grown one
  after another (the first by s = 0.4, the second by 0.7, the third and the noise by 1).

One JSON line per run (``--out``) and a Markdown table at the end: load steps, Newton per step of
the growth path (mean, max), Newton of the path and of the final solve, the largest shape error of a
step to its member x_s, the final shape error (RMS, max, of the bounding-box diagonal) and the time.
Check ``uptime`` first: the times are those of the machine as it was.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

STAGE_S = (0.4, 0.7)
PATHS = {"ramp": "compressible-start", "blend": "blend", "stages": "designed"}


def _cap_stages(reference: np.ndarray, target: np.ndarray) -> list[np.ndarray]:
    """Spherical caps of curvature s / R (R the target's radius) over footprints blended from the
    plate's (turned into the target's orientation) to the target's, turned back by (1 - s) of the
    plate's in-plane angle: x_0 is the plate, x_1 the target's cap."""
    from growshell.mesh_examples import CAP_RADIUS

    P, T = reference[:, :2], target[:, :2]
    U, _, Vt = np.linalg.svd(T.T @ P)        # 2-D Kabsch: P ~ T Q, Q the plate's in-plane rotation
    Q = U @ np.diag([1.0, np.linalg.det(U @ Vt)]) @ Vt
    angle = np.arctan2(Q[0, 1], Q[0, 0])
    P_aligned = P @ Q.T
    stages = []
    for s in STAGE_S:
        xy = (1 - s) * P_aligned + s * T
        radius = CAP_RADIUS / s
        z = np.sqrt(radius ** 2 - np.sum(xy ** 2, axis=1)) - radius
        a = (1 - s) * angle
        turn = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
        stages.append(np.column_stack([xy @ turn, z]))
    return stages


def _bump_stages(reference: np.ndarray, target: np.ndarray) -> list[np.ndarray]:
    """The bumps of :func:`growshell.mesh_examples.bumpy_plate` grown one after another."""
    x, y = target[:, 0], target[:, 1]
    bumps = [0.25 * np.exp(-((x - 0.35) ** 2 + (y - 0.3) ** 2) / 0.12),
             -0.2 * np.exp(-((x + 0.4) ** 2 + (y + 0.2) ** 2) / 0.1),
             0.15 * np.exp(-((x + 0.1) ** 2 + (y - 0.6) ** 2) / 0.05)]
    noise = target[:, 2] - sum(bumps)
    return [np.column_stack([x, y, bumps[0] + s * noise]) for s in STAGE_S[:1]] + \
        [np.column_stack([x, y, bumps[0] + bumps[1] + STAGE_S[1] * noise])]


STAGES = {"plate-cap": _cap_stages, "bumpy-plate": _bump_stages}


def _write_case(name: str, directory: Path, path: str) -> Path:
    """The example's files in ``directory``; for ``stages`` its two stage meshes and [growth_path]."""
    import growshell as gs
    from growshell.mesh_examples import MESH_EXAMPLES, obj_text

    for file_name, text in MESH_EXAMPLES[name][1]().items():
        (directory / file_name).write_text(text)
    case_file = directory / f"{name}.toml"
    if path == "stages":
        reference, target = gs.load_case(case_file).meshes()
        names = []
        for k, vertices in enumerate(STAGES[name](reference.vertices, target.vertices)):
            names.append(f"{name}-stage-{k + 1}.obj")
            (directory / names[-1]).write_text(obj_text(vertices, target.faces, header=f"stage at s = {STAGE_S[k]}"))
        case_file.write_text(case_file.read_text() + "\n[growth_path]\nmeshes = [" + ", ".join(f'"{n}"' for n in names)
                             + f"]\ns = [{', '.join(map(str, STAGE_S))}]\n")
    return case_file


def one(name: str, path: str) -> dict:
    import growshell as gs

    with tempfile.TemporaryDirectory() as tmp:
        case = gs.load_case(_write_case(name, Path(tmp), path))
        design = gs.design(case)
        t0 = time.perf_counter()
        sim = gs.simulate(design, path=PATHS[path])
        elapsed = time.perf_counter() - t0
    s = sim.summary
    history = s["growth_history"] or {}
    steps = history.get("steps", [])
    its = s["steps"]["newton_per_step"]
    return {"case": name, "path": path, "path_used": s["path_used"], "faces": s["mesh"]["faces"],
            "dofs": s["mesh"]["dofs"], "load_steps": s["steps"]["accepted"], "newton_per_step": its,
            "newton_per_step_mean": sum(its) / max(1, len(its)), "newton_per_step_max": max(its, default=0),
            "newton_path": s["newton_iterations"]["path"], "newton_thickness": s["newton_iterations"]["thickness"],
            "newton_final": s["newton_iterations"]["final"],
            "max_step_shape_error": max((st["shape_error_rms"] for st in steps), default=None),
            "rms": s["shape_error"]["rms"], "max": s["shape_error"]["max"], "passed": s["passed"],
            "simulate_s": elapsed, "path_s": s["wall_time"].get("path"), "final_s": s["wall_time"].get("final")}


def _row(r: dict) -> str:
    step_error = "–" if r["max_step_shape_error"] is None else f"{r['max_step_shape_error']:.1e}"
    return (f"| {r['case']} | {r['path']} | {r['load_steps']} | {r['newton_per_step_mean']:.1f} "
            f"(max {r['newton_per_step_max']}) | {r['newton_path']} + {r['newton_thickness']} + {r['newton_final']} | "
            f"{step_error} | {r['rms']:.2e} | {r['max']:.2e} | {r['simulate_s']:.0f} s ({r['path_s']:.0f}, "
            f"{r['final_s']:.0f}) |")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["plate-cap", "bumpy-plate"], choices=sorted(STAGES))
    parser.add_argument("--paths", nargs="+", default=list(PATHS), choices=list(PATHS))
    parser.add_argument("--out", default="mesh_histories.jsonl")
    args = parser.parse_args(argv)
    rows = []
    with open(args.out, "w", encoding="utf-8") as stream:
        for name in args.cases:
            for path in args.paths:
                row = one(name, path)
                rows.append(row)
                stream.write(json.dumps(row) + "\n")
                stream.flush()
                print(json.dumps(row), flush=True)
    print("\n| case | path | load steps | Newton per step (path) | Newton (path + thickness + final) | "
          "max step error to x_s | RMS | max | simulate (path, final) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(_row(row))


if __name__ == "__main__":
    main()
