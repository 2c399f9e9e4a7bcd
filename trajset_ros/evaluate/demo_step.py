"""The demo's evaluation step: the served sets scored on the fixture's sensor-log windows."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from trajset_ros.evaluate.outputs import format_table, overall_rows, write_outputs
from trajset_ros.evaluate.run import EvalConfig, EvaluationRefusedError, evaluate_scenes
from trajset_ros.evaluate.scenes import av2_scene_refs


def evaluate_for_demo(manifest: Path, windows: Path, out: Path, workers: int = 1) -> dict[str, Any]:
    """Evaluate ``manifest`` on the scenes under ``windows``; print the table; write ``out``.

    A run the refusal rule stops (the build saw these windows' log, or records no scenes) is
    reported with its one line and run again with ``allow_in_sample``, marked in every output.

    Returns:
        The overall rows and the outputs written (empty when ``windows`` does not exist).
    """
    if not windows.is_dir():
        print(f"[demo] evaluate: no scenes at {windows}, skipped", flush=True)
        return {}
    refs = av2_scene_refs([windows])
    cfg = EvalConfig(manifest=manifest, workers=workers, progress=False)
    try:
        result = evaluate_scenes(cfg, refs)
    except EvaluationRefusedError as exc:
        print(f"[demo] evaluate: refused: {exc}", file=sys.stderr, flush=True)
        cfg = EvalConfig(manifest=manifest, workers=workers, progress=False, allow_in_sample=True)
        result = evaluate_scenes(cfg, refs)
    written = write_outputs(result, out, str(manifest))
    print(
        f"[demo] evaluate: {len(result.records)} of {result.scenes_total} windows scored "
        f"({result.provenance['status']}); skipped {result.skipped}",
        flush=True,
    )
    print(format_table(overall_rows(result)), flush=True)
    return {
        "provenance": result.provenance["status"],
        "overall": [r.flat() for r in overall_rows(result)],
        "files": [str(p) for p in written],
    }
