"""Data classes of a growth simulation: the problem, the settings and the result.

Nothing here imports NGSolve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
import sympy

from growshell.errors import GrowshellError

__all__ = ["GrowthProblem", "SimulationSettings", "SimulationResult", "settings_from_case",
           "DEFAULTS", "PATHS", "LOADS"]

#: Load paths: ``"compressible-start"`` grows with a compressible law (Poisson ratio
#: ``initial_poisson_ratio``) and then re-solves the fully grown state with the requested law;
#: ``"direct"`` uses the requested law on every load step; ``"from-target"`` takes no growth
#: path: it starts at full growth from the designed target shell ``x + Z n_t`` and solves for
#: the equilibrium nearby (is the target a stress-free equilibrium of the design, and how far
#: from it does the shell settle?), which says nothing about the state the growth reaches.
PATHS = ("compressible-start", "direct", "from-target")

#: Load ramps of the growth: ``"linear"`` ramps ``G_s = I + s (G - I)`` (the paper's);
#: ``"stretch"`` ramps ``U_s = I + s (U - I)`` with ``U = sqrt(G^T G)``: the same end state
#: for isotropic laws, without the spurious shrinking of ``I + s (G - I)`` when ``G`` holds
#: a large rotation (the general case, ``Eq:GT2``: ``G = Q^T G1 F0``).
LOADS = ("linear", "stretch")


@dataclass(frozen=True)
class GrowthProblem:
    """A reference shell, its growth tensor and the target it is meant to grow into.

    Attributes
    ----------
    reference : tuple of 3 sympy.Expr
        The base surface ``s(theta1, theta2)`` of the reference shell (``Eq:ParaEqu``).
    target : tuple of 3 sympy.Expr
        The target base surface ``x(theta1, theta2)``; used for the shape error only.
    domain : ((a1, b1), (a2, b2))
        Omega_r.
    thickness : float
        ``2h``; the shell is ``X = s + Z n``, ``0 <= Z <= 2h`` (``Eq:2``).
    growth_symbolic : sympy.Matrix or None
        3x3 Cartesian growth tensor in THETA1, THETA2 and :data:`growshell.fem.Z`
        (``G = sum G_ij e_i e_j``).  Used when given.
    growth_table : tuple or None
        ``(theta1 (n1,), theta2 (n2,), G0 (n1, n2, 3, 3), G1 (n1, n2, 3, 3))`` with
        ``G = G0 + Z G1``; interpolated by bicubic splines.
    name : str
        Used in messages and figure titles.
    """

    reference: tuple
    target: tuple
    domain: tuple
    thickness: float
    growth_symbolic: Any = None
    growth_table: tuple | None = None
    name: str = "shell"

    def __post_init__(self):
        if len(self.reference) != 3 or len(self.target) != 3:
            raise GrowshellError("reference and target need three components each")
        object.__setattr__(self, "reference", tuple(sympy.sympify(c) for c in self.reference))
        object.__setattr__(self, "target", tuple(sympy.sympify(c) for c in self.target))
        try:
            (a1, b1), (a2, b2) = self.domain
            dom = ((float(a1), float(b1)), (float(a2), float(b2)))
        except (TypeError, ValueError) as exc:
            raise GrowshellError(f"domain must be ((a1, b1), (a2, b2)), got {self.domain!r}") from exc
        if not (dom[0][0] < dom[0][1] and dom[1][0] < dom[1][1]):
            raise GrowshellError(f"domain bounds must satisfy lo < hi, got {dom}")
        object.__setattr__(self, "domain", dom)
        h = float(self.thickness)
        if not (h > 0 and math.isfinite(h)):
            raise GrowshellError(f"thickness must be positive, got {self.thickness!r}")
        object.__setattr__(self, "thickness", h)
        if self.growth_symbolic is None and self.growth_table is None:
            raise GrowshellError("a growth problem needs growth_symbolic or growth_table")
        if self.growth_symbolic is not None:
            G = sympy.Matrix(self.growth_symbolic)
            if G.shape != (3, 3):
                raise GrowshellError(f"growth_symbolic must be 3x3, got {G.shape}")
            names = {s.name for s in G.free_symbols}
            if not names <= {"theta1", "theta2", "Z"}:
                raise GrowshellError(f"growth_symbolic has unknown symbols {sorted(names - {'theta1', 'theta2', 'Z'})}")
            object.__setattr__(self, "growth_symbolic", sympy.ImmutableMatrix(G))
        if self.growth_table is not None:
            t1, t2, G0, G1 = self.growth_table
            t1 = np.asarray(t1, float)
            t2 = np.asarray(t2, float)
            G0 = np.asarray(G0, float)
            G1 = np.asarray(G1, float)
            shape = (t1.size, t2.size, 3, 3)
            if G0.shape != shape or G1.shape != shape:
                raise GrowshellError(f"growth_table tensors must have shape {shape}, got {G0.shape}, {G1.shape}")
            if t1.size < 4 or t2.size < 4 or np.any(np.diff(t1) <= 0) or np.any(np.diff(t2) <= 0):
                raise GrowshellError("growth_table grids need >= 4 strictly increasing values each")
            if not (np.all(np.isfinite(G0)) and np.all(np.isfinite(G1))):
                raise GrowshellError("growth_table has non-finite values")
            object.__setattr__(self, "growth_table", (t1, t2, G0, G1))

    @property
    def is_symbolic(self) -> bool:
        return self.growth_symbolic is not None


@dataclass(frozen=True)
class SimulationSettings:
    """Settings of a forward simulation; the first nine fields are the ``[simulation]`` keys.

    Attributes
    ----------
    elements : (n1, n2, n3) or None
        Hexahedra along theta1, theta2 and through the thickness.  ``None`` chooses them
        from the target (turning of its normal and variation of its metric), see
        :func:`growshell.fem.mesh.auto_elements`.
    order : int
        Polynomial order of the displacement (>= 3 advised: order 2 locks in bending).
    youngs_modulus, poisson_ratio : float
        The compressible neo-Hookean law ``W = mu/2 (I1 - 3 - 2 ln J) + lam/2 (ln J)^2``.
    incompressible : bool
        Exactly incompressible neo-Hookean, ``W = mu/2 (I1 - 3 - 2 ln J)`` with ``ln J = 0``
        enforced by a discontinuous pressure (mixed formulation); ``poisson_ratio`` unused.
    path : str
        ``"compressible-start"``, ``"direct"`` or ``"from-target"``, see :data:`PATHS`.
    initial_poisson_ratio : float
        Poisson ratio of the growth path for ``"compressible-start"``.
    max_steps : int
        Largest number of load steps (tried steps, cut-backs included).
    tolerance : float
        Final convergence: the Newton correction, RMS over the shell, relative to the
        target's bounding-box diagonal.
    """

    elements: tuple[int, int, int] | None = None
    order: int = 4
    youngs_modulus: float = 906512.0
    poisson_ratio: float = 0.4995
    incompressible: bool = False
    path: str = "compressible-start"
    initial_poisson_ratio: float = 0.0
    max_steps: int = 400
    tolerance: float = 1e-10
    # --- not in the case file ---
    path_order: int | None = None       # polynomial order of the growth path (None: order - 1, >= 3)
    step_tolerance: float = 3e-4        # convergence of intermediate load steps (relative)
    pressure_order: int | None = None   # mixed formulation: order of the pressure (None: order - 2)
    penalty_factor: float = 10.0        # augmented Lagrangian: penalty / mu
    threads: int = 2
    max_newton: int = 25                # Newton iterations per load step (final solve: 4 x)
    initial_step: float = 0.01
    max_step: float = 0.25
    min_step: float = 1e-5
    record_states: bool = True          # keep the growth stages for the PVD/PNG outputs
    compile: str = "real"               # coefficient functions: "real" (C++), "plain" or "none"
    path_elements: tuple | None = None  # mesh of the growth path (None: the final elements)
    predictor_order: int = 1            # load-step predictor: 0 none, 1 secant, 2 quadratic
    path_thickness_factor: float = 5.0  # compressible-start: grow a c times thicker shell first (1: off)
    final_formulation: str | None = None  # "mixed" / "displacement" (None: mixed from nu >= 0.45)
    final_augmented: bool = True        # mixed final solve by augmented Lagrangian (else plain Newton)
    material_continuation: bool = False  # compressible-start: raise nu to 0.45 on the path mesh first
    path_coarsening: float = 0.5        # compressible-start: growth path on ceil(c n) elements (1: final mesh)
    load: str = "linear"                # "linear" (G_s = I + s (G - I)) or "stretch" (U_s, U = sqrt(G^T G))

    def __post_init__(self):
        if self.elements is not None:
            try:
                el = tuple(int(n) for n in self.elements)
            except (TypeError, ValueError) as exc:
                raise GrowshellError(f"simulation.elements must be [n1, n2, n3], got {self.elements!r}") from exc
            if len(el) != 3 or min(el) < 1:
                raise GrowshellError(f"simulation.elements must be three positive integers, got {self.elements!r}")
            object.__setattr__(self, "elements", el)
        if int(self.order) != self.order or not 1 <= self.order <= 8:
            raise GrowshellError(f"simulation.order must be an integer in 1..8, got {self.order!r}")
        object.__setattr__(self, "order", int(self.order))
        if not self.youngs_modulus > 0:
            raise GrowshellError(f"simulation.youngs_modulus must be positive, got {self.youngs_modulus!r}")
        for name in ("poisson_ratio", "initial_poisson_ratio"):
            nu = getattr(self, name)
            if not -1.0 < nu < 0.5:
                raise GrowshellError(f"simulation.{name} must lie in (-1, 0.5), got {nu!r}")
        if self.path not in PATHS:
            raise GrowshellError(f"simulation.path must be one of {', '.join(PATHS)}, got {self.path!r}")
        if int(self.max_steps) != self.max_steps or self.max_steps < 1:
            raise GrowshellError(f"simulation.max_steps must be a positive integer, got {self.max_steps!r}")
        if self.compile not in ("real", "plain", "none"):
            raise GrowshellError(f"compile must be real, plain or none, got {self.compile!r}")
        if self.load not in LOADS:
            raise GrowshellError(f"load must be one of {', '.join(LOADS)}, got {self.load!r}")
        if self.final_formulation not in (None, "mixed", "displacement"):
            raise GrowshellError(f"final_formulation must be mixed or displacement, got {self.final_formulation!r}")
        if self.incompressible and self.final_formulation == "displacement":
            raise GrowshellError("an incompressible material needs the mixed formulation")
        if self.path_elements is not None:
            object.__setattr__(self, "path_elements", tuple(int(n) for n in self.path_elements))
        if self.path_order is not None and (int(self.path_order) != self.path_order or not 1 <= self.path_order <= 8):
            raise GrowshellError(f"simulation.path_order must be an integer in 1..8, got {self.path_order!r}")
        if not self.path_thickness_factor >= 1.0:
            raise GrowshellError(f"simulation.path_thickness_factor must be at least 1, got {self.path_thickness_factor!r}")
        if not 0 < self.tolerance < 1:
            raise GrowshellError(f"simulation.tolerance must lie in (0, 1), got {self.tolerance!r}")

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2 * (1 + self.poisson_ratio))

    def lame(self, nu: float | None = None) -> tuple[float, float]:
        """``(mu, lambda)`` for Poisson ratio ``nu`` (default: ``poisson_ratio``) at fixed mu."""
        mu = self.shear_modulus
        nu = self.poisson_ratio if nu is None else nu
        return mu, 2 * mu * nu / (1 - 2 * nu)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


DEFAULTS = SimulationSettings()

_CASE_KEYS = ("elements", "order", "youngs_modulus", "poisson_ratio", "incompressible", "path",
              "initial_poisson_ratio", "max_steps", "tolerance", "path_order", "path_thickness_factor", "load")


def settings_from_case(case_settings=None, **overrides) -> SimulationSettings:
    """Fill the defaults into a ``[simulation]`` table (``growshell.case.SimulationSettings``).

    Any object with (some of) the attributes ``elements, order, youngs_modulus,
    poisson_ratio, incompressible, path, initial_poisson_ratio, max_steps, tolerance,
    path_order, path_thickness_factor, load`` works,
    as does a mapping or None; a value None means "use the default".  Keyword overrides
    (any :class:`SimulationSettings` field) win.
    """
    values = {}
    for key in _CASE_KEYS:
        if case_settings is None:
            value = None
        elif isinstance(case_settings, dict):
            value = case_settings.get(key)
        else:
            value = getattr(case_settings, key, None)
        if value is not None:
            values[key] = value
    values.update({k: v for k, v in overrides.items() if v is not None})
    return replace(DEFAULTS, **values)


@dataclass(frozen=True)
class SimulationResult:
    """What a forward simulation produced.

    Attributes
    ----------
    summary : dict
        Everything written to ``simulation.json`` (mesh, dofs, material, steps, Newton
        iterations, cut-backs, timings, residual, shape error, energy, path).
    theta1, theta2 : (N,) arrays
        Parameters of the base-surface sample points (all base mesh nodes included).
    base_positions : (N, 3) array
        The grown base surface (Z = 0) at those points, moved by the best rigid motion
        onto the target.
    target_positions : (N, 3) array
        The target ``x(theta)`` at the same points.
    distance : (N,) array
        ``|base_positions - target_positions|``.
    rms_error, max_error : float
        RMS and max distance divided by the target's bounding-box diagonal.
    elastic_energy : float
        Elastic energy of the final state.
    rotation, translation : arrays
        The best rigid motion applied to the simulated points, ``R x + t``.
    node_mask : (N,) bool array
        True for the points that are mesh vertices (the CSV rows).
    stages : list
        Recorded growth stages (dicts with ``s`` and sampled fields), for outputs.
    """

    summary: dict
    theta1: np.ndarray
    theta2: np.ndarray
    base_positions: np.ndarray
    target_positions: np.ndarray
    distance: np.ndarray
    rms_error: float
    max_error: float
    elastic_energy: float
    rotation: np.ndarray
    translation: np.ndarray
    node_mask: np.ndarray
    stages: list = field(default_factory=list, repr=False)
    volume_sample: dict = field(default_factory=dict, repr=False)
    state: Any = field(default=None, repr=False, compare=False)  # (final model, vector): for resolve()
