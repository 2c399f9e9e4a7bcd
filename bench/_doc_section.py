"""The generated section of a docs page: the text between two marker lines, replaced whole.

Bench scripts that write figures into docs (``--doc``) call :func:`replace_section`, so a
figure in the docs is always a script's output, never typed by hand.
"""

from __future__ import annotations

from pathlib import Path

from trajset_ros.core.atomic_io import atomic_write_bytes


def replace_section(page: Path, begin: str, end: str, body: str) -> None:
    """Replace what stands between ``begin`` and ``end`` in ``page`` with ``body`` (atomic).

    Afterwards the page holds ``begin``, a newline, ``body`` (ending in a newline: one is added
    when it does not) and ``end``; everything before and after the markers is kept.

    Raises:
        SystemExit: ``page`` does not hold exactly one of each marker (one line naming both).
    """
    text = page.read_text()
    if text.count(begin) != 1 or text.count(end) != 1:
        raise SystemExit(f"{page}: expected one {begin!r} and one {end!r} marker")
    head, rest = text.split(begin)
    _, tail = rest.split(end)
    if not body.endswith("\n"):
        body += "\n"
    atomic_write_bytes(page, f"{head}{begin}\n{body}{end}{tail}".encode())
