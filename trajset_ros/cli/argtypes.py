"""argparse ``type=`` functions: the one home of what a numeric or path argument may be.

A value outside its range is refused while the command line is parsed (exit 2, one
``error:`` line naming the option), before any work starts, instead of being accepted and
giving nonsense (a negative rate, zero workers) or an unrelated failure later.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Mapping
from pathlib import Path

from trajset_ros.core.errors import ArgumentError, TrajsetError


class CommandLineError(TrajsetError):
    """A flag whose value the command cannot use; the message names the flag."""


def flag_error(exc: ArgumentError, flags: Mapping[str, str]) -> CommandLineError:
    """A lower layer's field error restated with the flag the value came from.

    Args:
        exc: the error, naming a field (``workers: at least 1, got 0``).
        flags: field -> flag (``{"workers": "--workers"}``); a field not listed keeps its name.

    Returns:
        The error naming the flag (``--workers: at least 1, got 0``).
    """
    return CommandLineError(f"{flags.get(exc.field, exc.field)}: {exc.problem}")


def _number(text: str, kind: type[int] | type[float]) -> float:
    try:
        value = kind(text)
    except ValueError:
        name = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"expected {name}, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def int_at_least(minimum: int) -> Callable[[str], int]:
    """An integer ``>= minimum`` (e.g. ``--jobs``: ``int_at_least(1)``)."""

    def parse(text: str) -> int:
        value = int(_number(text, int))
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"  # argparse names the type in "invalid ... value"
    return parse


positive_int = int_at_least(1)
"""An integer >= 1 (counts of workers, scenes, messages)."""


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (rates, delays, timeouts in seconds)."""
    value = _number(text, float)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (durations, radii, resolutions)."""
    value = _number(text, float)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def existing_dir(text: str) -> Path:
    """A folder that exists."""
    path = Path(text)
    if not path.is_dir():
        what = "is not a folder" if path.exists() else "no such folder"
        raise argparse.ArgumentTypeError(f"{path}: {what}")
    return path
