"""Case-file texts used by several test files (imported as ``from case_texts import MELON``;
pytest puts this folder on ``sys.path`` beside ``conftest.py``)."""

from __future__ import annotations

__all__ = ["MELON"]

#: The sweet melon (Eq:ExampleSphere): the bundled ``sweet-melon.toml`` without its comments and
#: growth history, the smallest complete case file (test_case checks it against the bundled one).
MELON = """\
name = "sweet-melon"
[domain]
theta1 = [0.0, "pi"]
theta2 = [0.0, 4.0]
[reference]
position = ["4*cos(theta1)", "4*sin(theta1)", "theta2"]
[target]
position = ["4*cos(2*theta1)*cos(9*pi/40*(theta2-2))", "4*sin(2*theta1)*cos(9*pi/40*(theta2-2))", "-4*cos(pi/40*(9*theta2+2))"]
[shell]
thickness = 0.02
"""
