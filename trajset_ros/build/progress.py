"""What a run tells its user: stage lines and progress bars on stderr, and the stage times."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any


@dataclass
class StageTimes:
    """Wall time and work per stage of one run (for the summary and the benchmark)."""

    seconds: dict[str, float] = field(default_factory=dict)
    items: dict[str, int] = field(default_factory=dict)
    reused: dict[str, bool] = field(default_factory=dict)


def log(msg: str) -> None:
    """One ``trajset build:`` line on stderr."""
    print(f"trajset build: {msg}", file=sys.stderr, flush=True)


def progress_bar(total: int, desc: str, unit: str, enabled: bool, done: int = 0) -> Any:
    """A tqdm bar on stderr (drawn only when ``enabled``), started at ``done``."""
    from tqdm import tqdm

    tqdm.monitor_interval = 0  # no monitor thread (the pool forks)
    bar = tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        mininterval=0.5,
    )
    bar.update(done)
    return bar
