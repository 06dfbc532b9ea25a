"""The symbols of growth expressions (all from :mod:`growshell.expressions`) and the
parameter-box coordinate each one is mapped to (x, y, z of the mesh)."""

from __future__ import annotations

from growshell.expressions import THETA1, THETA2, Z

__all__ = ["THETA1", "THETA2", "Z", "COORDINATE_OF"]

COORDINATE_OF = {"theta1": 0, "theta2": 1, "Z": 2}
