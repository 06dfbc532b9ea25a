"""Growth tensor fields: the closed form of the special case (Eq:GT1), the general case
(Eq:GT2), and the built-in self-checks."""

from growshell.expressions import Z
from growshell.growth.special import GrowthFunctions

__all__ = ["Z", "GrowthFunctions", "Design", "GrowthDesign", "design"]


def __getattr__(name):  # the design pulls in the case module; import it on first use
    if name in ("Design", "GrowthDesign", "design"):
        from growshell.growth import design as _design_module

        return getattr(_design_module, name)
    raise AttributeError(name)
