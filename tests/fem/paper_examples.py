"""The growth tensors printed in the paper for the four special-case examples (section 4.1).

Reference: the cylinder ``s = (R0 cos t1, R0 sin t1, t2)``, ``R0 = 4`` (``Eq:SrCylinder``);
``G = lambda1 / sqrt(E_r) ghat1 ghat1 + lambda2 / sqrt(G_r) ghat2 ghat2 + n n`` (``Eq:GT1``)
with ``ghat1 = (-sin t1, cos t1, 0)``, ``ghat2 = e3``, ``n = (cos t1, sin t1, 0)``,
``E_r = R0^2``, ``G_r = 1``.  Used by the tests and benchmarks as an independent check of
the design module.
"""

from __future__ import annotations

import sympy
from sympy import cos, pi, sin, sqrt

from growshell.fem import GrowthProblem
from growshell.expressions import THETA1 as t1, THETA2 as t2, Z

__all__ = ["EXAMPLES", "cylinder_growth", "paper_problem"]

R0 = 4
REFERENCE = (R0 * cos(t1), R0 * sin(t1), t2)
THICKNESS = 0.02


def cylinder_growth(lambda1, lambda2, R0=R0) -> sympy.Matrix:
    """Cartesian ``Eq:GT1`` tensor on the cylinder of radius R0 from lambda1, lambda2."""
    g1 = sympy.Matrix([-sin(t1), cos(t1), 0])
    g2 = sympy.Matrix([0, 0, 1])
    n = sympy.Matrix([cos(t1), sin(t1), 0])
    return lambda1 / R0 * g1 * g1.T + lambda2 * g2 * g2.T + n * n.T


_a = sympy.Rational(9, 40) * pi
EXAMPLES = {
    "sweet-melon": dict(
        domain=((0, pi), (0, 4)),
        target=(4 * cos(2 * t1) * cos(_a * (t2 - 2)), 4 * sin(2 * t1) * cos(_a * (t2 - 2)),
                -4 * cos(pi / 40 * (9 * t2 + 2))),
        lambda1=8 * cos(_a * (t2 - 2)),
        lambda2=_a * (Z + 4)),
    "morning-glory": dict(
        domain=((0, pi), (0, 4)),
        target=(-(1 + t2) * cos(2 * t1), -(1 + t2) * sin(2 * t1), 6 - (7 - 2 * t2) ** 2 / 8),
        lambda1=sympy.Rational(1, 2) * (t2 + 1) * (4 - 4 * (2 * t2 - 7) * Z / ((t2 + 1) * sqrt(4 * t2 * (t2 - 7) + 53)) - Z),
        lambda2=sqrt(t2 * (t2 - 7) + sympy.Rational(53, 4)) - 4 * Z / (4 * t2 * (t2 - 7) + 53)),
    "trachea": dict(
        domain=((0, 2 * pi), (0, 4)),
        target=(cos(t1) * (20 + sin(2 * pi * t2)) / 5, sin(t1) * (20 + sin(2 * pi * t2)) / 5, 2 * (2 + t2)),
        lambda1=-(Z - 4) * sin(2 * pi * t2) / 20 + 4 + Z * (5 * sqrt(2) / sqrt(pi ** 2 * cos(4 * pi * t2) + pi ** 2 + 50) - 1),
        lambda2=sqrt(2) * sqrt(pi ** 2 * cos(4 * pi * t2) + pi ** 2 + 50) / 5
        + 20 * pi ** 2 * Z * sin(2 * pi * t2) / (pi ** 2 * cos(4 * pi * t2) + pi ** 2 + 50)),
    "apple": dict(
        domain=((0, 2 * pi), (0, 4)),
        target=(8 * cos(t1) * cos(pi * t2 / 4) ** 2, 8 * sin(t1) * cos(pi * t2 / 4) ** 2, -6 * sin(pi * t2 / 2)),
        lambda1=-3 * sqrt(2) * Z * cos(pi * t2 / 2) / sqrt(5 * cos(pi * t2) + 13) - 2 * (Z - 4) * cos(pi * t2 / 4) ** 2,
        lambda2=pi * (sqrt(5 * cos(pi * t2) + 13) / sqrt(2) - 6 * Z / (5 * cos(pi * t2) + 13))),
}


def paper_problem(name: str, thickness: float = THICKNESS) -> GrowthProblem:
    """A :class:`GrowthProblem` with the paper's printed growth functions."""
    ex = EXAMPLES[name]
    (a1, b1), (a2, b2) = ex["domain"]
    return GrowthProblem(reference=REFERENCE, target=ex["target"],
                         domain=((float(a1), float(b1)), (float(a2), float(b2))),
                         thickness=thickness,
                         growth_symbolic=cylinder_growth(ex["lambda1"], ex["lambda2"]), name=name)
