"""Closed forms and exact one-dimensional solutions the held, loaded simulations are measured
against (tests and ``benchmarks/loads_references.py``).

- :func:`cantilever_elastica`: Euler's elastica of a clamped cantilever under its own weight,
  inextensible, ``theta'' = -alpha (1 - s) cos theta``, ``theta(0) = 0``, ``theta'(1) = 0``,
  ``alpha = q L^3 / (E I)``; for small ``alpha`` the tip deflection is the beam's ``alpha / 8``.
- :func:`lame_inner_displacement`: the radial displacement of the inner wall of a thick tube
  under internal pressure (Lamé, plane strain, linear elasticity).
"""

from __future__ import annotations

import numpy as np

__all__ = ["cantilever_elastica", "lame_inner_displacement", "STRIP_CASE", "TUBE_CASE", "CANTILEVER_CASE",
           "PRESSURISED_TUBE_CASE", "TUBE_PRESSURE", "WIDER_CYLINDER_CASE"]

#: A quarter cylinder grown uniformly by 10 %: ``Eq:GT1`` gives ``G = 1.1 I`` exactly, and the
#: grown shell is the reference scaled by 1.1; it designs in about a second (the command line's
#: file rules, verdicts and interrupts are tested on it).  Append ``[simulation]`` where needed.
WIDER_CYLINDER_CASE = """name = "wider-cylinder"
[domain]
theta1 = [0.0, "pi/2"]
theta2 = [0.0, 2.0]
[reference]
position = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
[target]
position = ["4.4*cos(theta1)", "4.4*sin(theta1)", "1.1*theta2"]
[shell]
thickness = 0.02
"""

#: A flat strip grown into itself (no growth): L = 1 m along theta2, width = thickness = 0.05 m;
#: append ``[simulation]``, supports and loads.
STRIP_CASE = """name = "strip"
[domain]
theta1 = [0.0, 0.05]
theta2 = [0.0, 1.0]
[reference]
position = ["theta1", "theta2", "0"]
[target]
position = ["theta1", "theta2", "0"]
[shell]
thickness = 0.05
"""

#: A thick tube grown into itself: radii 1 and 1.5 m (2h = 0.5, n outward: the base face is
#: the inner wall), 12 m long; append ``[simulation]``, supports and loads.
TUBE_CASE = """name = "tube"
[domain]
theta1 = [0.0, "2*pi"]
theta2 = [0.0, 12.0]
[reference]
position = ["cos(theta1)", "sin(theta1)", "theta2"]
[target]
position = ["cos(theta1)", "sin(theta1)", "theta2"]
[shell]
thickness = 0.5
"""

#: The strip as a cantilever: clamped at theta2 = 0, nu = 0.3, the requested law from the start;
#: append ``[simulation.loads]``.
CANTILEVER_CASE = STRIP_CASE + """[simulation]
path = "direct"
poisson_ratio = 0.3
[simulation.supports]
clamped = ["theta2 = 0"]
"""

#: The internal pressure of :data:`PRESSURISED_TUBE_CASE`, Pa.
TUBE_PRESSURE = 100.0

#: The tube clamped at both ends under the internal pressure :data:`TUBE_PRESSURE` on its base
#: (inner) face, nu = 0: the ends' only effect is a bending layer that decays over about
#: sqrt(R t), so at mid-length it is Lame's plane-strain tube.
PRESSURISED_TUBE_CASE = TUBE_CASE + f"""[simulation]
path = "direct"
poisson_ratio = 0.0
[simulation.supports]
clamped = ["theta2 = 0", "theta2 = 12"]
[simulation.loads]
pressure = {TUBE_PRESSURE!r}
"""


def cantilever_elastica(alpha: float, points: int = 201) -> tuple[float, float, float]:
    """``(delta / L, x_tip / L, theta_tip)`` of the self-weight elastica with ``alpha = q L^3 / EI``:
    the tip's drop and horizontal position over the length, and its slope (rad)."""
    from scipy.integrate import solve_bvp

    s = np.linspace(0.0, 1.0, points)
    sol = solve_bvp(lambda s, y: np.vstack([y[1], -alpha * (1 - s) * np.cos(y[0])]),
                    lambda a, b: np.array([a[0], b[1]]), s, np.zeros((2, s.size)), tol=1e-9, max_nodes=100000)
    if sol.status != 0:
        raise RuntimeError(f"the elastica did not converge for alpha = {alpha}: {sol.message}")
    th = sol.sol(s)[0]
    return float(np.trapezoid(np.sin(th), s)), float(np.trapezoid(np.cos(th), s)), float(th[-1])


def lame_inner_displacement(p: float, a: float, b: float, E: float, nu: float) -> float:
    """``u_r(a) = (1 + nu) p a^2 / (E (b^2 - a^2)) ((1 - 2 nu) a + b^2 / a)`` (plane strain)."""
    return (1 + nu) * p * a * a / (E * (b * b - a * a)) * ((1 - 2 * nu) * a + b * b / a)
