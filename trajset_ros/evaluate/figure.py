"""``evaluate.png``: the CDF of minADE_K per method, and the 2 m miss rate in every stratum.

The strata: overall, moving, on / off the drivable area, scene type, speed bin, ``dac_mode``.

One colour per method (:data:`METHOD_COLORS`) in every panel, and a legend on each panel.
matplotlib, Agg backend, imported lazily.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.evaluate.methods import METHODS

if TYPE_CHECKING:
    from trajset_ros.evaluate.run import EvalResult

MISS_SHOWN: Final[str] = "miss_2m"
METHOD_COLORS: Final[dict[str, str]] = {
    m: f"C{i}" for i, m in enumerate(METHODS)
}  # matplotlib's tab10 cycle, fixed per method
PANELS: Final[tuple[tuple[tuple[str, ...], str], ...]] = (
    (("overall", "moving"), "overall and by motion"),
    (("drivable",), "agent on / off the drivable area"),
    (("scene_type",), "by scene type"),
    (("speed_bin",), "by speed bin at t=49"),
    (("dac_mode",), "by the served answer's dac_mode"),
)


def _miss_panel(ax: Any, result: EvalResult, kinds: tuple[str, ...], title: str) -> None:
    """Grouped bars: the miss rate of each method in each stratum of ``kinds``, with 95% CIs."""
    groups = [
        (r.group_kind, r.group, r.n)
        for r in result.rows
        if r.group_kind in kinds and r.method == METHODS[0]
    ]
    width = 0.8 / max(1, len(METHODS))
    for j, method in enumerate(METHODS):
        means, errs = [], []
        for kind, g, _ in groups:
            row = next(
                r
                for r in result.rows
                if r.group_kind == kind and r.group == g and r.method == method
            )
            e = row.metrics[MISS_SHOWN]
            means.append(100 * e.mean)
            errs.append([100 * max(0.0, e.mean - e.lo), 100 * max(0.0, e.hi - e.mean)])
        x = np.arange(len(groups)) + (j - (len(METHODS) - 1) / 2) * width
        err = np.nan_to_num(np.array(errs).T) if errs else None
        ax.bar(
            x,
            np.nan_to_num(means),
            width,
            yerr=err,
            capsize=2,
            label=method,
            color=METHOD_COLORS[method],
        )
    ax.set_xticks(np.arange(len(groups)), [f"{g}\n(n={n})" for _, g, n in groups], fontsize=8)
    ax.set_ylabel("miss rate at 2 m (%), 95% CI")
    ax.set_title(f"Miss rate {title}", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)


def write_figure(result: EvalResult, path: Path, provenance: str) -> Path:
    """Draw the figure into ``path`` (atomic); the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(18, 9.5))
    ax_cdf = axes[0, 0]
    ade = np.array([r.min_ade for r in result.records], dtype=np.float64).reshape(-1, len(METHODS))
    for j, method in enumerate(METHODS):
        vals = np.sort(ade[:, j][np.isfinite(ade[:, j])])
        if len(vals):
            ax_cdf.step(
                vals,
                np.arange(1, len(vals) + 1) / len(vals),
                where="post",
                label=method,
                color=METHOD_COLORS[method],
            )
    ax_cdf.set_xscale("symlog", linthresh=0.1)
    ax_cdf.set_xlabel("minADE_K (m)")
    ax_cdf.set_ylabel("share of scenes")
    ax_cdf.set_title("CDF of minADE_K per method", fontsize=10)
    ax_cdf.legend(fontsize=6, ncol=2)
    ax_cdf.grid(alpha=0.3)
    for ax, (kinds, title) in zip(axes.flat[1:], PANELS, strict=True):
        _miss_panel(ax, result, kinds, title)
    title = f"trajset evaluate: {len(result.records)} scenes (intervals: bootstrap over tracks)"
    if provenance != "out_of_sample":
        title += f" - {provenance.upper().replace('_', '-')} (--allow-in-sample)"
    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path
