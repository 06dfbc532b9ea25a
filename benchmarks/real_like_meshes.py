"""Real-like meshes with the defaults: scan noise, creases, folds, a seam, other units, a shell
centred on a tight bend, 8k and 16k faces.

    python benchmarks/real_like_meshes.py [--cases scan-8k scan-16k fold fold-165 fold-165-allowed seam
                                           millimetres bend bend-middle] [--json FILE]

Each case is made here (nobody's scan is bundled): a plate of ``n x n`` points, jittered in its
plane, grown into a bumpy target with a sharp crease (a ridge of 40 degrees between its
faces, below the fold limit) and scan-like noise along the normal (``1e-3`` of the side) on
both meshes; ``fold`` pulls a vertex through its neighbours, ``fold-165`` turns a corner face
over its inner edge by 165 degrees (an isometry: no stretch, only the fold check sees it;
``fold-165-allowed`` sets ``max_fold_angle = 170``), ``seam`` duplicates three vertices along a
line, ``millimetres`` writes the target in mm against a reference in m; ``bend`` is a panel with
a 90-degree bend of radius 0.1 (the shell 2h = 0.14 on the inside of the bend: 1 - kappa 2h =
-0.4, as a car body's fillet against the thickness its FE model centres on it) grown into a
110-degree bend of radius 0.12, on the base (refused) and ``bend-middle`` on its mid-surface.  Each runs ``growshell design`` and ``growshell simulate`` with the case file's defaults in
a fresh process (its peak resident memory is that run's): rc, time, peak memory against the
estimate of ``simulation.json``, RMS, or the one-line refusal.  Time on an idle machine
(``uptime`` is printed first).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src"))

SIDE = 2.0
THICKNESS = 0.02
#: the bent panel's thickness: 1.4 times its bend radius 0.1
BEND_THICKNESS = 0.14


def _plate(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    from growshell.mesh_examples import parameter_mesh

    theta, faces = parameter_mesh(((-1.0, 1.0), (-1.0, 1.0)), (n, n))
    rng = np.random.default_rng(seed)
    inside = np.all(np.abs(theta) < 1 - 1e-12, axis=1)
    theta = theta + inside[:, None] * rng.uniform(-0.2, 0.2, theta.shape) * (SIDE / (n - 1))
    return theta, faces


def _target_heights(theta: np.ndarray) -> np.ndarray:
    """Bumps and a ridge along x = 0.3: slopes +-tan(20 deg) meet at 40 degrees, smoothed over
    one cell width (a CAD crease)."""
    x, y = theta[:, 0], theta[:, 1]
    bumps = 0.15 * np.exp(-((x + 0.4) ** 2 + (y - 0.3) ** 2) / 0.08) - 0.1 * np.exp(-((x - 0.5) ** 2 + (y + 0.5) ** 2) / 0.05)
    ridge = -np.tan(np.radians(20)) * np.sqrt((x - 0.3) ** 2 + 1e-4)
    return bumps + 0.25 * ridge


def _bent_panel(theta: np.ndarray, radius: float, angle_deg: float) -> np.ndarray:
    """The plate bent about the line x = 0 by ``angle_deg`` over a circular arc of ``radius``
    (x the arc length; the centre of the bend on the side of the plate's normal +z)."""
    x, y = theta[:, 0], theta[:, 1]
    turn = np.radians(angle_deg)
    arc = radius * turn
    phi = np.clip(x, 0.0, arc) / radius
    X = np.where(x < 0, x, radius * np.sin(phi))
    Zp = np.where(x < 0, 0.0, radius * (1 - np.cos(phi)))
    beyond = np.maximum(x - arc, 0.0)
    X, Zp = X + beyond * np.cos(turn), Zp + beyond * np.sin(turn)
    return np.column_stack([X, y, Zp])


def _fold_corner(target: np.ndarray, faces: np.ndarray, angle_deg: float = 165.0) -> np.ndarray:
    """Turn the face at a corner vertex of one face over its inner edge by ``angle_deg``: a rigid
    rotation of that triangle about the edge (its metric unchanged)."""
    counts = np.bincount(faces.ravel(), minlength=len(target))
    v = int(np.flatnonzero(counts == 1)[0])
    a, b = (int(w) for w in faces[np.any(faces == v, axis=1)][0] if w != v)
    axis = (target[b] - target[a]) / np.linalg.norm(target[b] - target[a])
    r = target[v] - target[a]
    t = np.radians(angle_deg)
    rotated = r * np.cos(t) + np.cross(axis, r) * np.sin(t) + axis * (axis @ r) * (1 - np.cos(t))
    out = target.copy()
    out[v] = target[a] + rotated
    return out


def real_like_case(name: str, n: int, directory: Path, seed: int = 11) -> Path:
    """Write the case file and meshes of ``name`` into ``directory``; return the case file."""
    from growshell.mesh_examples import obj_text

    theta, faces = _plate(n, seed)
    rng = np.random.default_rng(seed + 1)
    noise = 1e-3 * SIDE
    reference = np.column_stack([theta, noise * rng.standard_normal(len(theta))])
    target = np.column_stack([theta, _target_heights(theta) + noise * rng.standard_normal(len(theta))])
    if name == "fold":      # one vertex pulled through its neighbours: two faces fold ~165 degrees
        v = int(np.argmin(np.linalg.norm(theta - [0.1, 0.1], axis=1)))
        target[v, 2] += 6 * SIDE / (n - 1)
    if name.startswith("fold-165"):
        target = _fold_corner(target, faces)
    if name == "millimetres":
        target = 1000.0 * target
    if name.startswith("bend"):
        reference, target = _bent_panel(theta, 0.1, 90.0), _bent_panel(theta, 0.12, 110.0)
    if name == "seam":      # three vertices of a line duplicated: the faces on one side use the copies
        line = (n // 2) * n + np.arange(n // 2 - 1, n // 2 + 2)    # grid column n/2, three interior rows
        copies = np.arange(len(theta), len(theta) + len(line))
        reference, target = np.vstack([reference, reference[line]]), np.vstack([target, target[line]])
        right = theta[faces].mean(axis=1)[:, 0] > theta[line[0], 0]
        for old, new in zip(line, copies):
            faces = np.where((faces == old) & right[:, None], new, faces)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "reference.obj").write_text(obj_text(reference, faces))
    (directory / "target.obj").write_text(obj_text(target, faces))
    case = directory / f"{name}.toml"
    shell = f"thickness = {BEND_THICKNESS if name.startswith('bend') else THICKNESS}\n"
    shell += 'placement = "middle"\n' if name == "bend-middle" else ""
    design = "[design]\nmax_fold_angle = 170\n" if name == "fold-165-allowed" else ""
    case.write_text(f'name = "{name}"\n[reference]\nmesh = "reference.obj"\n[target]\nmesh = "target.obj"\n'
                    f'[shell]\n{shell}{design}')
    return case


def one(name: str, n: int) -> dict:
    """Design and simulate one case with the defaults (in this process)."""
    import growshell as gs
    from growshell.errors import GrowshellError

    row = {"case": name, "n": n}
    with tempfile.TemporaryDirectory() as tmp:
        case = gs.load_case(real_like_case(name, n, Path(tmp)))
        t0 = time.perf_counter()
        try:
            design = gs.design(case)
        except GrowshellError as error:
            return {**row, "refused": str(error), "design_s": time.perf_counter() - t0}
        row.update(faces=int(design.reference.n_faces), design_s=time.perf_counter() - t0, design_passed=design.passed)
        if not design.passed:
            return {**row, "refused": design.verdict}
        t1 = time.perf_counter()
        try:
            sim = gs.simulate(design)
        except GrowshellError as error:
            return {**row, "refused": str(error), "simulate_s": time.perf_counter() - t1}
        s = sim.summary
        cost = s.get("cost", {})
        row.update(simulate_s=time.perf_counter() - t1, order=s["mesh"]["order"], dofs=s["mesh"]["dofs"],
                   rms=s["shape_error"]["rms"], passed=s["passed"], warnings=s["warnings"], cost=cost,
                   peak_MiB=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["scan-8k", "scan-16k", "fold", "fold-165", "fold-165-allowed",
                                                        "seam", "millimetres", "bend", "bend-middle"])
    parser.add_argument("--json", type=Path, default=None, help="write the rows as JSON lines")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    sizes = {"scan-8k": 64, "scan-16k": 91, "bend": 48, "bend-middle": 48}
    if args.one:
        name, _, n = args.one.partition(":")
        print(json.dumps(one(name, int(n))))
        return
    print("uptime:", os.getloadavg(), flush=True)
    rows = []
    for name in args.cases:
        n = sizes.get(name, 32)
        done = subprocess.run([sys.executable, __file__, "--one", f"{name}:{n}"], capture_output=True, text=True)
        if done.returncode != 0:
            print(f"{name}: failed: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else done.returncode}")
            continue
        row = json.loads(done.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row), flush=True)
    print("\n| case | faces | order | dofs | design | simulate | peak memory (estimate) | RMS | verdict |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "refused" in r:
            print(f"| {r['case']} | {r.get('faces', '-')} | - | - | {r.get('design_s', 0):.1f} s | - | - | - | "
                  f"refused: {r['refused']} |")
            continue
        est = r["cost"].get("peak_memory_MiB") or r["cost"].get("estimate", {}).get("peak_MiB")
        print(f"| {r['case']} | {r['faces']} | {r['order']} | {r['dofs']} | {r['design_s']:.1f} s | "
              f"{r['simulate_s']:.0f} s | {r['peak_MiB']:.0f} MiB ({est if est is None else f'{est:.0f} MiB'}) | "
              f"{r['rms']:.2e} | {'passed' if r['passed'] else 'FAILED'} |")
    if args.json:
        args.json.write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
