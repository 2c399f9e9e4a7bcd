"""``evaluate.png``: the CDF of minADE_K per method; the 2 m miss rate per method and scene type.

matplotlib, Agg backend, imported lazily.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np

from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.evaluate.methods import METHODS

if TYPE_CHECKING:
    from trajset_ros.evaluate.run import EvalResult

MISS_SHOWN: Final[str] = "miss_2m"


def write_figure(result: EvalResult, path: Path, provenance: str) -> Path:
    """Draw the figure into ``path`` (atomic); the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_cdf, ax_miss) = plt.subplots(1, 2, figsize=(13, 4.8))
    ade = np.array([r.min_ade for r in result.records], dtype=np.float64).reshape(-1, len(METHODS))
    for j, method in enumerate(METHODS):
        vals = np.sort(ade[:, j][np.isfinite(ade[:, j])])
        if len(vals):
            ax_cdf.step(vals, np.arange(1, len(vals) + 1) / len(vals), where="post", label=method)
    ax_cdf.set_xscale("symlog", linthresh=0.1)
    ax_cdf.set_xlabel("minADE_K (m)")
    ax_cdf.set_ylabel("share of scenes")
    ax_cdf.set_title("CDF of minADE_K per method")
    ax_cdf.legend(fontsize=8)
    ax_cdf.grid(alpha=0.3)
    groups = [("overall", "overall")] + [
        ("scene_type", g)
        for g in dict.fromkeys(r.group for r in result.rows if r.group_kind == "scene_type")
    ]
    width = 0.8 / max(1, len(METHODS))
    for j, method in enumerate(METHODS):
        means, errs = [], []
        for kind, g in groups:
            row = next(
                r
                for r in result.rows
                if r.group_kind == kind and r.group == g and r.method == method
            )
            e = row.metrics[MISS_SHOWN]
            means.append(100 * e.mean)
            errs.append([100 * max(0.0, e.mean - e.lo), 100 * max(0.0, e.hi - e.mean)])
        x = np.arange(len(groups)) + (j - (len(METHODS) - 1) / 2) * width
        err = np.nan_to_num(np.array(errs).T)
        ax_miss.bar(x, np.nan_to_num(means), width, yerr=err, capsize=2, label=method)
    ax_miss.set_xticks(np.arange(len(groups)), [g for _, g in groups])
    ax_miss.set_ylabel("miss rate at 2 m (%), 95% CI")
    ax_miss.set_title("Miss rate per method and scene type")
    ax_miss.grid(axis="y", alpha=0.3)
    title = f"trajset evaluate: {len(result.records)} scenes"
    if provenance != "out_of_sample":
        title += f" - {provenance.upper().replace('_', '-')} (--allow-in-sample)"
    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path
