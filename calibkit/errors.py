"""One exception root for calibkit.

Library code raises these; only :mod:`calibkit.cli` turns them into a one-line
message and exit code 2. Anything else that escapes is a bug and keeps its
traceback (exit 1).
"""

from __future__ import annotations


class CalibkitError(Exception):
    """Root of every error calibkit raises on purpose."""

    def one_line(self) -> str:
        """The message folded onto one line, as the CLI prints it."""
        return " ".join(str(self).split())


class InputError(CalibkitError, ValueError):
    """Bad input: a malformed file, a wrong shape, a missing column, a NaN, a bad flag value."""


class DegenerateError(CalibkitError):
    """The data are well formed but cannot determine the answer (too few views,
    pure-translation motion, coplanar points, ...). The message says what to add."""


class ConvergenceError(CalibkitError):
    """An iterative solver did not converge; the message says how far it got."""


class CalibkitWarning(UserWarning):
    """A condition worth a user's attention that does not stop the computation
    (a renormalised quaternion, poorly conditioned data, ...)."""


def where(source: str | None, row: int | None = None, column: str | None = None) -> str:
    """Format the location prefix of a message: ``file.csv: row 3, column qw: ``."""
    parts = []
    if row is not None:
        parts.append(f"row {row}")
    if column is not None:
        parts.append(f"column {column}")
    loc = ", ".join(parts)
    if source and loc:
        return f"{source}: {loc}: "
    if source:
        return f"{source}: "
    if loc:
        return f"{loc}: "
    return ""
