"""The report's table type and cell formats (Markdown and CSV): one home for both."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from typing import Any, Final

from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
)

MISSING: Final[str] = "—"
# The paper's cluster names (Table 2 headers); the report's one home of them.
CLUSTER_TITLES: Final[dict[str, str]] = {
    CLUSTER_NON_INTERSECTION: "Non-Intersection Set",
    CLUSTER_INTERSECTION: "Intersection Set",
    CLUSTER_ALL: "T_full",
}


def size_label(k: int) -> str:
    """The paper's size label: 1000 -> ``1k``, 1500 -> ``1.5k``, 50 -> ``50``."""
    return f"{k / 1000:g}k" if k >= 1000 and k % 100 == 0 else str(k)


def fmt(v: float | None, digits: int = 3) -> str:
    """A number with ``digits`` decimals, or the missing-value dash."""
    return MISSING if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def fmt_dac(d: tuple[float, float] | None) -> str:
    """DAC as ``mean ± se``."""
    return MISSING if d is None else f"{d[0]:.3f} ± {d[1]:.3f}"


@dataclass(frozen=True)
class Table:
    """A report table: a Markdown rendering and CSV rows (numbers unformatted).

    Attributes:
        name: file stem (``table1`` ...).
        title: caption.
        header: Markdown header cells.
        rows: Markdown rows.
        csv_header: CSV column names.
        csv_rows: CSV rows.
        notes: lines printed under the Markdown table.
    """

    name: str
    title: str
    header: list[str]
    rows: list[list[str]]
    csv_header: list[str]
    csv_rows: list[list[Any]]
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        """The table as GitHub Markdown."""
        out = [f"### {self.title}", ""]
        out.append("| " + " | ".join(self.header) + " |")
        out.append("|" + "|".join("---" for _ in self.header) + "|")
        out.extend("| " + " | ".join(r) + " |" for r in self.rows)
        if self.notes:
            out.append("")
            out.extend(self.notes)
        return "\n".join(out) + "\n"

    def csv(self) -> str:
        """The table as CSV (empty cells for missing values)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.csv_header)
        for r in self.csv_rows:
            w.writerow(["" if v is None else v for v in r])
        return buf.getvalue()
