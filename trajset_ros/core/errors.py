"""The package's one exception root, and the error of a value a function cannot use.

Every error the package raises on purpose derives from :class:`TrajsetError` (itself a
``ValueError``, so callers that caught ``ValueError`` keep working). Entry points catch it and
print one line naming the file, field, message or argument at fault.

Lower layers name the field or argument (:class:`ArgumentError`: ``workers: expected >= 1``);
the command line, which knows the flag a value came from, names the flag instead
(``trajset_ros.cli.argtypes.flag_error``).
"""

from __future__ import annotations

from typing import Any


class TrajsetError(ValueError):
    """Root of every error raised on purpose by trajset_ros; the message names what is wrong."""


class ArgumentError(TrajsetError):
    """An argument or field whose value a function cannot use.

    Args:
        field: the argument or field as the code names it (``workers``, ``stride``).
        problem: what is wrong with it (``expected >= 1, got 0``).
    """

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem

    def __reduce__(self) -> tuple[Any, ...]:  # picklable across a process pool
        return (type(self), (self.field, self.problem))
