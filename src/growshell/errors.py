"""The exception family of growshell.

Every error a user can cause with a case file or a command-line flag derives from
:class:`GrowshellError`; the command line turns one into a single line on stderr and
exit status 2.  Messages say what was expected and what was found, and name the file
and the field, e.g. ``case.toml: target.position[2]: unknown symbol 'theta3'``.
"""

from __future__ import annotations


def with_source(message: str, source: str | None) -> str:
    """``"<source>: message"`` unless ``message`` already starts with it (or there is no source):
    errors raised where the case file is not known get its name once, where it is."""
    if source is None or message.startswith(f"{source}: "):
        return message
    return f"{source}: {message}"


class GrowshellError(ValueError):
    """Base class of all errors growshell reports to users."""

    def command_line_message(self) -> str:
        """The message in the command line's terms (flags, not keyword arguments); as ``str``
        unless a subclass words it differently."""
        return str(self)


class CaseFileError(GrowshellError):
    """A case file is malformed: syntax, missing or unknown tables and keys, bad values."""


class ExpressionError(CaseFileError):
    """A formula is not an admissible expression (unknown symbol or function, too large...)."""


class DegenerateSurfaceError(GrowshellError):
    """A parametric surface is singular (g1 x g2 = 0) or not finite and real on the domain."""


class NotCurvatureLineNetError(GrowshellError):
    """A parametrisation is required to be an orthogonal net of curvature lines (F = M = 0)."""


class UmbilicPointError(GrowshellError):
    """The principal directions are undefined (kappa1 = kappa2) in or near the domain."""


class ShellTooThickError(GrowshellError):
    """1 - kappa_alpha Z vanishes or changes sign for some Z in [0, 2h]."""


class ChangeOfVariablesError(GrowshellError):
    """A change of variables theta -> eta is wrong, singular, or cannot be constructed."""


class SettingError(GrowshellError):
    """A bad value of one setting: ``key`` (below ``simulation``, e.g. ``"elements[1]"``,
    ``"loads.density"``), what was ``expected``, the ``value`` found.  The message has no file
    prefix (the case reader adds it)."""

    def __init__(self, key: str, expected, value):
        self.key, self.expected, self.value = key, expected, value
        super().__init__(f"simulation.{key}: expected {expected}, found {value!r}")


class ConvergenceError(GrowshellError):
    """A nonlinear solver did not converge."""
