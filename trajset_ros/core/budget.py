"""The resource budget: the most one input may make the package decompress, parse or hold.

Each input kind has one limit (:class:`Budget`), checked on sizes a file declares BEFORE the
work they would cost: an MCAP chunk's decompressed length from its record (and chunk index),
a parquet file's row count and uncompressed size from its footer, a map JSON's length before
parsing, a manifest's or set's file size before reading. Past a limit the input is refused
with one line naming the file, the size and the limit, and how to raise it: ``--budget
KIND=SIZE`` on the ``trajset`` command line, or ``TRAJSET_BUDGET="KIND=SIZE,..."`` in the
environment (the node, worker processes). ``docs/limits.md`` gives the defaults and why.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Final

from trajset_ros.core.errors import TrajsetError

ENV_VAR: Final[str] = "TRAJSET_BUDGET"
"""Environment variable holding ``KIND=SIZE`` items, comma-separated."""
MIB: Final[int] = 2**20
_UNITS: Final[dict[str, int]] = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}
_SIZE_RE: Final[re.Pattern[str]] = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*([KMGT]?)(?:I?B)?\s*$", re.I)


class BudgetError(TrajsetError):
    """A bad ``--budget`` item (unknown kind, not a size)."""


@dataclass(frozen=True)
class Budget:
    """The limit per input kind (defaults: docs/limits.md).

    Attributes:
        map_json: bytes of one map JSON document (file or ``/av2/map`` message).
        mcap_chunk: decompressed bytes of one MCAP chunk.
        mcap_message: bytes of one MCAP message (its CDR data).
        parquet_rows: rows of one scenario parquet file.
        parquet_bytes: uncompressed bytes of one scenario parquet file (all row groups).
        manifest: bytes of one ``manifest.json``.
        set_file: bytes of one set artifact (``.npz``).
    """

    map_json: int = 64 * MIB
    mcap_chunk: int = 64 * MIB
    mcap_message: int = 64 * MIB
    parquet_rows: int = 2_000_000
    parquet_bytes: int = 256 * MIB
    manifest: int = 64 * MIB
    set_file: int = 1024 * MIB

    @staticmethod
    def kinds() -> tuple[str, ...]:
        """The kind names, as the budget items take them."""
        return tuple(f.name for f in dataclasses.fields(Budget))

    def with_items(self, items: Iterable[str], source: str = "budget") -> Budget:
        """This budget with ``KIND=SIZE`` items applied (sizes: ``123``, ``64M``, ``2G``).

        ``source`` names where the items came from in errors (``TRAJSET_BUDGET``; the command
        line passes its flag, ``--budget``).

        Raises:
            BudgetError: an unknown kind or a size that is not a positive number.
        """
        changes: dict[str, int] = {}
        for item in items:
            for part in (p for p in item.split(",") if p.strip()):
                kind, sep, size = part.partition("=")
                kind = kind.strip().replace("-", "_")
                if not sep or kind not in self.kinds():
                    raise BudgetError(
                        f"{source} {part!r}: expected KIND=SIZE with KIND one of "
                        f"{', '.join(self.kinds())}"
                    )
                changes[kind] = parse_size(size, f"{source} {part!r}")
        return dataclasses.replace(self, **changes)

    def to_items(self) -> str:
        """The items that differ from the defaults, as ``TRAJSET_BUDGET`` holds them."""
        default = Budget()
        return ",".join(
            f"{k}={getattr(self, k)}"
            for k in self.kinds()
            if getattr(self, k) != getattr(default, k)
        )


def parse_size(text: str, where: str) -> int:
    """``123``, ``64M``, ``1.5G``, ``2GiB`` -> a positive integer (binary units).

    Raises:
        BudgetError: not a positive size (``where`` names the argument).
    """
    m = _SIZE_RE.match(text)
    value = int(float(m[1]) * _UNITS[m[2].upper()]) if m else 0
    if value < 1:
        raise BudgetError(f"{where}: expected a positive size such as 5000000, 64M or 2G")
    return value


_cache: tuple[str, Budget] | None = None


def current_budget() -> Budget:
    """The budget in force: the defaults with ``TRAJSET_BUDGET`` applied.

    Raises:
        BudgetError: ``TRAJSET_BUDGET`` holds a bad item.
    """
    global _cache
    text = os.environ.get(ENV_VAR, "")
    if _cache is None or _cache[0] != text:
        _cache = (text, Budget().with_items([text], ENV_VAR) if text.strip() else Budget())
    return _cache[1]


def set_budget(budget: Budget) -> None:
    """Make ``budget`` the one in force here and in child processes (via ``TRAJSET_BUDGET``)."""
    items = budget.to_items()
    if items:
        os.environ[ENV_VAR] = items
    else:
        os.environ.pop(ENV_VAR, None)


def over_budget(kind: str, size: int, what: str) -> str | None:
    """The refusal text when ``size`` exceeds the ``kind`` limit in force, else None.

    Args:
        kind: a :class:`Budget` field name.
        size: the size the input declares (bytes or rows).
        what: what has that size (e.g. ``"chunk at offset 123 decompresses to"``).

    Returns:
        e.g. ``"chunk at offset 123 decompresses to 1024.0 MiB, beyond the mcap_chunk budget
        of 64.0 MiB (raise it with --budget mcap_chunk=SIZE)"``; the caller prefixes the file.
    """
    limit = int(getattr(current_budget(), kind))
    if size <= limit:
        return None
    rows = kind.endswith("_rows")
    shown, cap = (f"{size}", f"{limit}") if rows else (_mib(size), _mib(limit))
    return (
        f"{what} {shown}{' rows' if rows else ''}, beyond the {kind} budget of {cap} "
        f"(raise it with --budget {kind}=SIZE)"
    )


def _mib(n: int) -> str:
    return f"{n} bytes ({n / MIB:.1f} MiB)"
