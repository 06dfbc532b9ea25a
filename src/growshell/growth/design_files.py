"""Write a :class:`~growshell.growth.result.Design` into an output directory.

Files (the contract with users' scripts is described in docs/outputs.md):

- ``growth.csv`` / ``growth.npz``: ``theta1, theta2``, the 18 Cartesian components of
  ``G0`` and ``G1`` (``G = G0 + Z G1 + O(Z^2)``), then the design's extra fields
  (``lambda1_0, lambda1_1, lambda2_0, lambda2_1`` in the special case, ``eta1, eta2`` in
  the general case);
- ``summary.json``: case, scheme, symbolic growth functions (text and LaTeX), checks,
  timings, files;
- ``case.toml``: the case file's text (``Case.text``), so that ``Design.read`` gets the
  case back;
- ``base_surfaces.vtu``: reference, target (and intermediate) base surfaces with the
  growth fields as point data, for ParaView;
- ``abaqus/``: per-component tables of ``G0`` and ``G1`` in the reference's orthonormal
  frame ``{ghat1, ghat2, n}`` on the regular grid (for UMAT-based workflows);
- PNG figures: growth functions at Z = 0 and Z = 2h, surfaces with their nets, residuals,
  and (general case) the parameter regions Omega_r and Omega_r* with the eta-net.
"""

from __future__ import annotations

import json
import logging
import platform
from pathlib import Path

import numpy as np
import sympy

from growshell import __version__
from growshell.growth.validity import principal_growth_stretches
from growshell.io.tables import write_grid_tables, write_growth_table, write_json
from growshell.io.vtk import write_surfaces_vtu
from growshell.geometry.placement import DEFAULT_PLACEMENT
from growshell.settings import DEFAULT_THICKNESS_ORDER

__all__ = ["write_design", "design_summary", "reference_frame_components", "case_toml"]

log = logging.getLogger(__name__)


def reference_frame_components(design, tensor: np.ndarray) -> np.ndarray:
    """Components ``e_i . T e_j`` of Cartesian tensors in ``{ghat1, ghat2, n}``, (n1, n2, 3, 3).

    ``ghat_alpha = g_alpha / |g_alpha|`` are the unit tangents of the reference (an
    orthogonal net), ``n`` its normal.
    """
    T1, T2 = design.grid
    sample = design.reference.evaluate(T1, T2)
    e1 = sample.g1 / np.linalg.norm(sample.g1, axis=-1)[..., None]
    e2 = sample.g2 / np.linalg.norm(sample.g2, axis=-1)[..., None]
    frame = np.stack([e1, e2, sample.n], axis=-2)  # rows e_i
    return frame @ tensor @ np.swapaxes(frame, -1, -2)


def _expression_entry(expr) -> dict[str, str]:
    return {"text": sympy.sstr(expr), "latex": sympy.latex(expr)}


def design_summary(design, files: list[str]) -> dict:
    """The JSON-ready summary of a design."""
    case = design.case
    functions = {}
    if design.functions is not None:
        functions = {name: _expression_entry(e) for name, e in design.functions.as_dict().items()}
        functions["lambda1"] = _expression_entry(design.functions.lambda1)
        functions["lambda2"] = _expression_entry(design.functions.lambda2)
    # general case with an analytic map: the growth functions of G_1 (Eq:G1, as Eq:G1e1)
    general = design.symbolic_general
    if general is not None:
        for name, expr in general.G1_functions.items():
            functions[f"G1: {name}"] = _expression_entry(expr)
        functions["G1"] = {"text": general.G1_text, "variables": general.G1_variables}
    eta_map = design.change_of_variables
    exact = getattr(design, "exact", None)
    if exact is not None and exact.functions:
        for name, expr in exact.functions.items():
            functions[f"exact: {name}"] = _expression_entry(expr)
    return {
        "growshell_version": __version__,
        "python": platform.python_version(),
        "case": case.name,
        "source": str(case.source),
        "scheme": design.scheme,
        "equation": "Eq:GT1" if design.scheme == "special" else "Eq:GT2",
        "change_of_variables": None if eta_map is None else eta_map.kind,
        "eta_normalisation": None if eta_map is None else eta_map.normalisation,
        "grid": [int(design.theta1.size), int(design.theta2.size)],
        "domain": {"theta1": [float(v) for v in case.domain.theta1],
                   "theta2": [float(v) for v in case.domain.theta2]},
        "thickness": float(case.thickness),
        "placement": case.placement,
        "z_interval": [case.z_bottom, case.z_bottom + float(case.thickness)],
        "thickness_order": case.thickness_order,
        "exact_growth": None if exact is None else exact.kind,
        "reference": [sympy.sstr(c) for c in case.reference],
        "target": [sympy.sstr(c) for c in case.target],
        "growth_functions": functions,
        "checks": {k: v for k, v in design.checks.items() if k != "warnings"},
        "warnings": list(design.checks.get("warnings", [])),
        "passed": design.passed,
        "timings_s": {k: round(float(v), 6) for k, v in design.timings.items()},
        "files": sorted(files),
    }


STRETCH_TITLE = ("growth stretches over Ω_r\n(dimensionless: length after growth / length before; "
                 "the singular values of G − n⊗n)")


def growth_stretch_panels(design) -> dict[str, np.ndarray]:
    """The dimensionless growth stretches at Z = 0 and Z = 2h, each (n1, n2), by panel title.

    Special case: ``lambda_alpha / sqrt(E_r alpha)`` with the paper's ``lambda_alpha =
    lambda_alpha_0 + Z lambda_alpha_1`` (``Eq:GF1``, ``Eq:GF3``, a length), the stretch
    along the reference's theta-alpha curve; general case: the largest and smallest
    singular value of the in-plane part of ``G0 + Z G1``.
    """
    h2, panels = design.case.thickness, {}
    if design.functions is not None or "lambda1_0" in design.fields:
        T1, T2 = design.grid
        E_r, _, G_r = design.reference.evaluate(T1, T2).first_fundamental_form
        f = design.fields
        for label, Zvalue in (("Z = 0", 0.0), (f"Z = 2h = {h2:g}", h2)):
            panels[f"λ₁/|g_r1| at {label} (along θ¹)"] = (f["lambda1_0"] + Zvalue * f["lambda1_1"]) / np.sqrt(E_r)
            panels[f"λ₂/|g_r2| at {label} (along θ²)"] = (f["lambda2_0"] + Zvalue * f["lambda2_1"]) / np.sqrt(G_r)
        return panels
    T1, T2 = design.grid
    n = design.reference.evaluate(T1, T2).n
    for label, Zvalue in (("Z = 0", 0.0), (f"Z = 2h = {h2:g}", h2)):
        largest, smallest = principal_growth_stretches(design.G_at(Zvalue), n)
        panels[f"largest stretch at {label}"] = largest
        panels[f"smallest stretch at {label}"] = smallest
    return panels


def _figures(design, directory: Path) -> list[str]:
    from growshell import plot

    case = design.case
    plot.plot_growth_functions(directory / "growth_functions.png", design.theta1, design.theta2,
                               growth_stretch_panels(design), title=f"{case.name}: {STRETCH_TITLE}")
    written = ["growth_functions.png"]
    nice = {"reference": "reference S_r", "intermediate": "intermediate S_i", "target": "target S"}
    surfaces = {nice.get(k, k): v for k, v in design.surfaces.items()}
    plot.plot_surfaces_3d(directory / "surfaces.png", surfaces, title=f"{case.name}: base surfaces")
    written.append("surfaces.png")
    if design.metric_residual is not None:
        plot.plot_check_residuals(directory / "check_residuals.png", design.theta1, design.theta2,
                                  {"metric check residual": design.metric_residual},
                                  title=f"{case.name}: G^T G vs target shell metric")
        written.append("check_residuals.png")
    if "eta1" in design.fields:
        plot.plot_change_of_variables(
            directory / "parameter_domains.png", design.theta1, design.theta2,
            design.fields["eta1"], design.fields["eta2"], title=f"{case.name}: change of variables θ → η")
        written.append("parameter_domains.png")
    return written


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, (int, float)):
        return repr(value)
    return json.dumps(value if isinstance(value, str) else sympy.sstr(value))


def _simulation_lines(sim) -> list[str]:
    """``[simulation]`` with the keys a case gave, then its ``[simulation.supports]`` and
    ``[simulation.loads]`` tables (the keys that differ from the defaults)."""
    from growshell.settings import CASE_KEYS

    tables = ("supports", "loads")
    lines = ["", "[simulation]"]
    lines += [f"{key} = {_toml_value(getattr(sim, key))}" for key in CASE_KEYS if key in sim.given
              and key not in tables]
    for name in tables:
        if name in sim.given:
            value, default = getattr(sim, name).as_dict(), type(getattr(sim, name))().as_dict()
            lines += ["", f"[simulation.{name}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in value.items() if v != default[k]]
    return lines


def case_toml(case) -> str:
    """The text of a case file for ``case``: its own text where that parses to ``case``
    (comments kept), else one written from its fields (a case changed after parsing)."""
    from growshell.case import parse_case

    if case.text and parse_case(case.text, case.source) == case:
        return case.text
    lines = [f"name = {_toml_value(case.name)}", "", "[domain]"]
    lines += [f"{k} = {_toml_value(getattr(case.domain, k + '_exact'))}" for k in ("theta1", "theta2")]
    lines += ["", "[reference]", f"position = {_toml_value(case.reference)}",
              "", "[target]", f"position = {_toml_value(case.target)}",
              "", "[shell]", f"thickness = {case.thickness!r}"]
    if case.placement != DEFAULT_PLACEMENT:
        lines.append(f"placement = {_toml_value(case.placement)}")
    if case.change_of_variables is not None:
        lines += ["", "[change_of_variables]"]
        lines += [f"{k} = {_toml_value(getattr(case.change_of_variables, k))}" for k in ("eta1", "eta2")]
    if case.growth_path is not None:
        lines += ["", "[growth_path]", f"position = {_toml_value(case.growth_path)}"]
    if case.thickness_order != DEFAULT_THICKNESS_ORDER or case.z_samples != 3:
        lines += ["", "[design]", f"thickness_order = {_toml_value(case.thickness_order)}",
                  f"z_samples = {case.z_samples}"]
    if case.simulation is not None and (case.simulation.given or case.growth_path is None):
        lines += _simulation_lines(case.simulation)
    return "\n".join(lines) + "\n"


def mesh_case_toml(case) -> str:
    """The case-file text of a :class:`growshell.mesh_case.MeshCase` (its own text where that parses to it)."""
    from growshell.case import parse_case

    if case.text and parse_case(case.text, case.source, base=case.base) == case:
        return case.text
    lines = [f"name = {_toml_value(case.name)}", "", "[reference]"]
    if case.reference_kind == "mesh":
        lines.append(f"mesh = {_toml_value(case.reference_mesh)}")
    elif case.reference_kind == "flatten":
        lines += [f"flatten = {_toml_value(case.flatten)}", f"scale = {case.scale!r}"]
    else:
        lines.append(f"position = {_toml_value(case.reference)}")
    lines += ["", "[target]", f"mesh = {_toml_value(case.target_mesh)}"]
    if case.theta is not None:
        lines.append(f"theta = {_toml_value(case.theta)}")
    lines += ["", "[shell]", f"thickness = {case.thickness!r}"]
    if case.placement != DEFAULT_PLACEMENT:
        lines.append(f"placement = {_toml_value(case.placement)}")
    if case.thickness_order != DEFAULT_THICKNESS_ORDER or case.z_samples != 3:
        lines += ["", "[design]", f"thickness_order = {_toml_value(case.thickness_order)}",
                  f"z_samples = {case.z_samples}"]
    if case.simulation is not None and case.simulation.given:
        lines += _simulation_lines(case.simulation)
    return "\n".join(lines) + "\n"


def case_text(case) -> str:
    """:func:`case_toml` or :func:`mesh_case_toml`, whichever kind ``case`` is."""
    from growshell.mesh_case import MeshCase

    return mesh_case_toml(case) if isinstance(case, MeshCase) else case_toml(case)


#: columns of ``growth_z.csv`` (a contract)
GROWTH_Z_COLUMNS = ("theta1", "theta2", "Z") + tuple(f"G_{a}{b}" for a in "xyz" for b in "xyz")


def write_growth_z(design, path: Path) -> str:
    """``growth_z.csv``: the exact growth at each grid point (theta1 slowest) and each Z of
    ``z_values`` (both faces and the middle among them: 0, h, 2h on the base), Z fastest; returns the file name."""
    from growshell.growth.exact_thickness import z_values

    case = design.case
    Zs = np.unique(np.concatenate([z_values(case.thickness, case.z_samples, case.z_bottom),
                                   [case.z_bottom + case.thickness / 2]]))
    T1, T2 = design.grid
    n = T1.size
    blocks = []
    for Zv in Zs:
        G = design.exact.G(T1, T2, np.full(T1.shape, Zv)).reshape(n, 9)
        blocks.append(np.column_stack([T1.ravel(), T2.ravel(), np.full(n, Zv), G]))
    table = np.stack(blocks, axis=1).reshape(-1, 12)
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        np.savetxt(fh, table, fmt="%.17g", delimiter=",", header=",".join(GROWTH_Z_COLUMNS), comments="")
    return path.name


def write_design(design, directory: Path, figures: bool = True) -> dict:
    """Write all design outputs into ``directory`` (which must exist); return the summary."""
    directory = Path(directory)
    files = ["growth.csv", "growth.npz", "base_surfaces.vtu", "summary.json", "case.toml"]
    (directory / "case.toml").write_text(case_toml(design.case), encoding="utf-8")
    write_growth_table(directory / "growth.csv", directory / "growth.npz", design.theta1,
                       design.theta2, design.G0, design.G1, design.fields)
    point_data = {"G0": design.G0, "G1": design.G1, **design.fields}
    write_surfaces_vtu(directory / "base_surfaces.vtu", design.surfaces, point_data,
                       theta1=design.theta1, theta2=design.theta2)
    tables = {"G0": reference_frame_components(design, design.G0),
              "G1": reference_frame_components(design, design.G1)}
    abaqus = directory / "abaqus"
    files.append("abaqus/README.txt")
    for path in write_grid_tables(abaqus, design.theta1, design.theta2, tables,
                                  frame_name="reference orthonormal {ghat1, ghat2, n}"):
        files.append(str(Path(path).relative_to(directory)))
    if getattr(design, "exact", None) is not None:
        files.append(write_growth_z(design, directory / "growth_z.csv"))
    if figures:
        log.info("writing figures")
        with np.errstate(all="ignore"):  # NaN at poles is masked in the figures
            files.extend(_figures(design, directory))
    summary = design_summary(design, files)
    write_json(directory / "summary.json", summary)
    return summary
