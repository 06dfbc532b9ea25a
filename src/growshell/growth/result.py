"""The result of a design: :class:`Design`, its typed parts, and its save and read.

A design directory (written by :meth:`Design.save`, the files by
:func:`growshell.growth.design_files.write_design`) holds ``growth.npz`` (the tables),
``summary.json`` (scheme, checks, timings) and ``case.toml`` (the case file's text);
:meth:`Design.read` turns it back into a :class:`Design` with tabulated ``G0, G1`` and
no symbolic parts.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import sympy

from growshell.case import Case, parse_case
from growshell.errors import GrowshellError
from growshell.geometry import ParametricSurface
from growshell.growth.special import GrowthFunctions, growth_tensor_special_symbolic
from growshell.growth.validity import SelfCheckedDesign

__all__ = ["Design", "GrowthDesign", "CoordinateChange", "GeneralSymbolic"]

GROWTH_FILE, SUMMARY_FILE, CASE_FILE = "growth.npz", "summary.json", "case.toml"


@dataclass(frozen=True)
class CoordinateChange:
    """The change of variables ``theta -> eta`` of a general-case design (``Eq:Transformation1``).

    Attributes
    ----------
    kind : str
        ``"analytic"`` (the case's ``[change_of_variables]``) or ``"numeric"`` (integrated
        lines of curvature).
    normalisation : str
        How the free reparametrisations of eta were fixed (text).
    coordinates : callable
        ``(theta1, theta2) -> (eta S + (2,), J S + (2, 2))``,
        ``J[..., beta, alpha] = d eta^beta / d theta^alpha``.
    report : dict
        Resolution and accuracy of the construction (JSON-ready).
    periodic : (bool, bool)
        Whether theta1, theta2 are closed directions.
    """

    kind: str
    normalisation: str
    coordinates: Callable
    report: dict
    periodic: tuple[bool, bool]


@dataclass(frozen=True)
class GeneralSymbolic:
    """Symbolic results of the general case for an analytic map.

    Attributes
    ----------
    tensors : (sympy.Matrix, sympy.Matrix)
        Cartesian ``(G0, G1)`` in theta1, theta2 (first order of ``Eq:GT2``).
    G1_functions : dict of str to sympy.Expr
        Growth functions of the paper's G_1 (``Eq:G1``, printed as ``Eq:G1e1``), keyed
        ``"g1(eta) (x) g^1(eta)"`` and ``"g2(eta) (x) g^2(eta)"``.
    G1_text : str
        ``"G_1 = [...] g1(eta) (x) g^1(eta) + ..."``.
    G1_variables : str
        ``"eta"`` where the map could be inverted, else ``"theta"``.
    inverse_map : dict of str to sympy.Expr or None
        ``{"theta1": ..., "theta2": ...}`` in eta1, eta2.
    """

    tensors: tuple[sympy.Matrix, sympy.Matrix]
    G1_functions: dict
    G1_text: str
    G1_variables: str
    inverse_map: dict | None


@dataclass(frozen=True, eq=False)
class Design(SelfCheckedDesign):
    """A growth tensor field on a grid over Omega_r, with its checks.

    Attributes
    ----------
    case : Case
    scheme : str
        ``"special"`` (``Eq:GT1``) or ``"general"`` (``Eq:GT2``).
    theta1 : ndarray, shape (n1,)
    theta2 : ndarray, shape (n2,)
        Grid vectors, domain edges included; grid arrays use ``indexing="ij"``.
    G0, G1 : ndarray, shape (n1, n2, 3, 3)
        ``G(theta, Z) = G0 + Z G1 + O(Z^2)`` in Cartesian components, first index the row.
    fields : dict of str to ndarray (n1, n2)
        Extra per-point fields: ``lambda1_0, lambda1_1, lambda2_0, lambda2_1`` (special
        case), ``eta1, eta2`` (general case).
    surfaces : dict of str to ndarray (n1, n2, 3)
        Sampled base surfaces: ``reference``, ``target`` (and ``intermediate``).
    checks : dict
        Residuals of the self-checks and validity margins (JSON-ready), ``warnings``.
    timings : dict of str to float
        Seconds per phase.
    reference, target : ParametricSurface
        The case's base surfaces.
    functions : GrowthFunctions or None
        Symbolic growth functions (special case; None for a design read back).
    metric_residual : ndarray (n1, n2) or None
        Pointwise residual of the metric check (:func:`growshell.growth.checks.metric_check`).
    change_of_variables : CoordinateChange or None
        The map theta -> eta (general case).
    symbolic_general : GeneralSymbolic or None
        Symbolic tensors and G_1 functions (general case with an analytic map).
    G_exact : callable or None
        ``(theta1, theta2, Z) -> (..., 3, 3)``: ``Eq:GT2`` anywhere in Omega_r, all orders
        in Z (general case).
    exact : growshell.growth.exact_thickness.ExactGrowth or None
        With ``[design] thickness_order = "exact"``: the growth exact at every Z.
    """

    case: Case
    scheme: str
    #: The kind of case (a mesh design's is ``"mesh"``).
    kind = "formula"
    theta1: np.ndarray
    theta2: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    fields: dict
    surfaces: dict
    checks: dict
    timings: dict
    reference: ParametricSurface
    target: ParametricSurface
    functions: GrowthFunctions | None = None
    metric_residual: np.ndarray | None = None
    change_of_variables: CoordinateChange | None = None
    symbolic_general: GeneralSymbolic | None = None
    G_exact: Callable | None = None
    exact: object = None

    @property
    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """``(theta1, theta2)`` grid arrays, each (n1, n2)."""
        return tuple(np.meshgrid(self.theta1, self.theta2, indexing="ij"))

    @cached_property
    def symbolic_tensors(self) -> tuple[sympy.Matrix, sympy.Matrix] | None:
        """Symbolic Cartesian ``(G0, G1)`` in theta1, theta2, or None when numeric."""
        if self.functions is not None:
            return growth_tensor_special_symbolic(self.reference, self.functions)
        return None if self.symbolic_general is None else self.symbolic_general.tensors

    @property
    def G0_symbolic(self) -> sympy.Matrix | None:
        return None if self.symbolic_tensors is None else self.symbolic_tensors[0]

    @property
    def G1_symbolic(self) -> sympy.Matrix | None:
        return None if self.symbolic_tensors is None else self.symbolic_tensors[1]

    def G_at(self, Zvalue: float) -> np.ndarray:
        """``G0 + Z G1`` on the grid, shape (n1, n2, 3, 3)."""
        return self.G0 + Zvalue * self.G1

    def save(self, directory: str | os.PathLike, *, figures: bool = True, force: bool = False,
             protect=()) -> Path:
        """Write the design's files into ``directory``, all or none
        (:func:`growshell.growth.design_files.write_design`, the output-directory rules of
        :func:`growshell.io.atomic_output_dir`: an existing directory is replaced only when it is
        an earlier design output, or with ``force``, and never when it holds the case file or one
        of the ``protect`` paths); returns ``directory``."""
        from growshell.growth.design_files import write_design
        from growshell.io import atomic_output_dir

        inputs = [p for p in (self.case.source,) if p is not None and os.path.exists(p)]
        with atomic_output_dir(directory, command="design", force=force, protect=[*inputs, *protect]) as tmp:
            write_design(self, tmp, figures=figures)
        return Path(directory)

    @classmethod
    def read(cls, directory: str | os.PathLike, *, case: Case | None = None) -> Design:
        """The design saved in ``directory``: tabulated ``G0, G1``, the case, checks; no symbolic parts.

        Parameters
        ----------
        directory : path-like
            A :func:`growshell.save_design` (or ``growshell design``) output.
        case : Case, optional
            Use this case instead of the directory's ``case.toml`` (``growshell simulate
            CASE --design DIR``: its settings apply); it must have the saved case's surfaces,
            thickness and change of variables, and the grid must cover its domain.

        Raises
        ------
        GrowshellError
            One line naming the file that is missing or unreadable, whose grid does not
            cover the case's domain, or the part of ``case`` the design was not made for.
        """
        directory = Path(directory)
        if not (directory / GROWTH_FILE).is_file():
            raise GrowshellError(f"{directory / GROWTH_FILE}: no such file (expected the output of 'growshell design')")
        saved = _read_case(directory / CASE_FILE)
        case = saved if case is None else case
        table = read_growth_npz(directory / GROWTH_FILE, case)
        _require_same_growth(saved, case, directory)
        summary = _read_summary(directory / SUMMARY_FILE)
        reference, target = ParametricSurface(case.reference), ParametricSurface(case.target)
        T1, T2 = np.meshgrid(table["theta1"], table["theta2"], indexing="ij")
        surfaces = {"reference": reference.evaluate(T1, T2).r, "target": target.evaluate(T1, T2).r}
        return cls(case=case, scheme=summary["scheme"], theta1=table["theta1"], theta2=table["theta2"],
                   G0=table["G0"], G1=table["G1"], fields=table["fields"], surfaces=surfaces,
                   checks={**summary["checks"], "warnings": summary["warnings"]},
                   timings=summary["timings_s"], reference=reference, target=target)


GrowthDesign = Design
"""The former name of :class:`Design`."""


#: the parts of a case that decide its growth tensor: a design read for another case must agree on them
DESIGN_FIELDS = ("domain", "reference", "target", "thickness", "change_of_variables")


def _require_same_growth(saved: Case, case: Case, directory: Path) -> None:
    for name in DESIGN_FIELDS:
        if getattr(saved, name) != getattr(case, name):
            raise GrowshellError(f"{directory}: designed for another {name} than {case.source} "
                                 "(run growshell design again)")


def _read_case(path: Path) -> Case:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GrowshellError(f"{path}: no such file (expected the output of 'growshell design')") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GrowshellError(f"{path}: cannot read the case file ({exc})") from None
    return parse_case(text, source=str(path))


def _read_summary(path: Path) -> dict:
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise GrowshellError(f"{path}: no such file (expected the output of 'growshell design')") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GrowshellError(f"{path}: not a design summary ({exc})") from None
    keys = ("scheme", "checks", "warnings", "timings_s")
    if not isinstance(summary, dict) or any(k not in summary for k in keys):
        raise GrowshellError(f"{path}: not a design summary (expected the keys {', '.join(keys)})")
    return summary


def read_growth_npz(path: Path, case: Case) -> dict:
    """``theta1 (n1,), theta2 (n2,), G0, G1 (n1, n2, 3, 3), fields`` of a ``growth.npz``.

    Raises
    ------
    GrowshellError
        The file is missing, is not a growth table (keys, shapes, finite numbers), or its
        grid does not span the domain of ``case``.
    """
    if not path.is_file():
        raise GrowshellError(f"{path}: no such file (expected the output of 'growshell design')")
    try:
        with np.load(path) as data:
            arrays = {k: np.asarray(data[k], float) for k in data.files}
    except (OSError, KeyError, ValueError, EOFError) as exc:
        raise GrowshellError(f"{path}: not a growth table ({exc})") from None
    missing = [k for k in ("theta1", "theta2", "G0", "G1") if k not in arrays]
    if missing:
        raise GrowshellError(f"{path}: not a growth table (no {', '.join(missing)})")
    t1, t2 = arrays.pop("theta1"), arrays.pop("theta2")
    shape = (t1.size, t2.size)
    for name, value in arrays.items():
        expected = shape + (3, 3) if name in ("G0", "G1") else shape
        if value.shape != expected or not np.all(np.isfinite(value)):
            raise GrowshellError(f"{path}: {name} has shape {value.shape}, expected {expected} finite numbers")
    _check_domain(path, t1, t2, case)
    G0, G1 = arrays.pop("G0"), arrays.pop("G1")
    return {"theta1": t1, "theta2": t2, "G0": G0, "G1": G1, "fields": arrays}


def _check_domain(path: Path, t1: np.ndarray, t2: np.ndarray, case: Case) -> None:
    (a1, b1), (a2, b2) = case.domain.theta1, case.domain.theta2
    tol = 1e-9 * max(1.0, abs(b1 - a1), abs(b2 - a2))
    if t1.ndim != 1 or t2.ndim != 1 or min(t1.size, t2.size) < 2 or not (
            abs(t1[0] - a1) <= tol and abs(t1[-1] - b1) <= tol and abs(t2[0] - a2) <= tol and abs(t2[-1] - b2) <= tol):
        found = f"[{t1.min():g}, {t1.max():g}] x [{t2.min():g}, {t2.max():g}]" if t1.size and t2.size else "empty"
        raise GrowshellError(f"{path}: grid {found} does not cover the case domain [{a1:g}, {b1:g}] x "
                             f"[{a2:g}, {b2:g}]")
