"""Classify AV2 scenarios and measure Algorithm 1 against the ground-truth label (SPEC 3).

For each scenario: the focal track (data layer, fast path), the paper's filter (vehicle, all
110 steps), the map's cached lane graph, one ``classify_scene`` call per setting, and the
ground truth ``future_enters_intersection`` of the true future t=50..109. :func:`evaluate`
turns the records into a confusion matrix per setting.

Agreement counts an unknown tag (None) as a disagreement (it is never silently put in a bin);
``agreement_classified`` leaves the unknown scenes out, and ``unknown_share`` says how many.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import orjson

from trajset_ros.argoverse.scan import read_scenario
from trajset_ros.argoverse.scenarios import ScenarioFiles
from trajset_ros.classify.ground_truth import future_enters_intersection
from trajset_ros.classify.lane_graph import get_lane_graph
from trajset_ros.classify.scene_type import REASONS, SceneResult, classify_scene
from trajset_ros.classify.settings import (
    SETTING_PRESETS,
    ClassifierSettings,
    ClassifierSettingsError,
)
from trajset_ros.core.process_pool import TaskRunner

SYNTH_META_PREFIX: Final[str] = "synth_meta_"
"""Synthetic scenes carry ``synth_meta_<id>.json`` beside the parquet (key
``enters_intersection``: the generator's own label, cross-checked against the map's)."""

DEFAULT_EVAL_SETTINGS: Final[tuple[str, ...]] = tuple(SETTING_PRESETS)


@dataclass(frozen=True)
class ScenarioClassification:
    """Algorithm 1 on one scenario, under one or more settings.

    Attributes:
        scenario_id: the scenario's id.
        path: the scenario parquet.
        skip_reason: why the scenario is not used (data-layer reason), else None.
        error: the message behind a file-level skip.
        truth: ground-truth label (1: the true future enters an intersection lane polygon).
        speed: focal speed at t=49 (m/s).
        displacement_m: distance from the t=49 position to the t=109 position (m).
        results: setting name -> result.
        synth_label: ``enters_intersection`` of a synthetic scene's sidecar, if any.
    """

    scenario_id: str
    path: str
    skip_reason: str | None = None
    error: str | None = None
    truth: int | None = None
    speed: float | None = None
    displacement_m: float | None = None
    results: Mapping[str, SceneResult] = field(default_factory=dict)
    synth_label: int | None = None

    def to_dict(self, setting: str | None = None) -> dict[str, Any]:
        """JSON-ready record; with ``setting``, that setting's result flattened in."""
        out: dict[str, Any] = {
            "scenario_id": self.scenario_id,
            "path": self.path,
            "ground_truth": self.truth,
            "speed_mps": None if self.speed is None else round(self.speed, 3),
            "displacement_m": None
            if self.displacement_m is None
            else round(self.displacement_m, 3),
        }
        if self.synth_label is not None:
            out["synth_label"] = self.synth_label
        if self.skip_reason is not None:
            out.update(scene_type=None, skip_reason=self.skip_reason, reason=self.error)
            return out
        if setting is not None:
            out["setting"] = setting
            out.update(self.results[setting].to_dict())
        else:
            out["results"] = {k: r.to_dict() for k, r in self.results.items()}
        return out


def read_synth_label(files: ScenarioFiles) -> int | None:
    """The ``enters_intersection`` label of a synthetic scene's sidecar, or None."""
    meta = files.parquet_path.parent / f"{SYNTH_META_PREFIX}{files.scenario_id}.json"
    if not meta.is_file():
        return None
    try:
        doc = orjson.loads(meta.read_bytes())
    except (OSError, orjson.JSONDecodeError):
        return None
    value = doc.get("enters_intersection") if isinstance(doc, dict) else None
    return None if value is None else int(bool(value))


def classify_files(
    files: ScenarioFiles, settings: Mapping[str, ClassifierSettings]
) -> ScenarioClassification:
    """Classify one scenario under each setting and compute its ground-truth label.

    Never raises on a bad scenario: what the scan policy
    (:func:`~trajset_ros.argoverse.scan.read_scenario`) does not keep comes back with
    ``skip_reason`` set.

    Args:
        files: the scenario's files.
        settings: setting name -> classifier settings.

    Returns:
        The record.
    """
    sid, path = files.scenario_id, str(files.parquet_path)
    synth = read_synth_label(files)
    record = read_scenario(files)
    if record.skip_reason is not None:
        message = record.error if record.error is not None else f"focal track: {record.skip_reason}"
        return ScenarioClassification(sid, path, record.skip_reason, message, synth_label=synth)
    focal, vm = record.focal, record.vector_map
    assert focal is not None and vm is not None  # a kept record holds both
    graph = get_lane_graph(vm)
    pos, heading, speed = (
        focal.position_at_current,
        focal.heading_at_current,
        focal.speed_at_current,
    )
    results = {
        name: classify_scene(graph, pos, heading, s, speed=speed) for name, s in settings.items()
    }
    future = focal.future_map()
    truth = int(future_enters_intersection(vm, future))
    moved = float(math.hypot(*(future[-1] - pos)))
    return ScenarioClassification(
        sid,
        path,
        truth=truth,
        speed=speed,
        displacement_m=moved,
        results=results,
        synth_label=synth,
    )


def _classify_task(args: tuple[ScenarioFiles, dict[str, ClassifierSettings]]) -> Any:
    return classify_files(*args)


def classify_many(
    scenarios: Sequence[ScenarioFiles],
    settings: Mapping[str, ClassifierSettings],
    jobs: int = 1,
) -> Iterator[ScenarioClassification]:
    """Classify scenarios in order, in ``jobs`` processes (1: in this process).

    Args:
        scenarios: from :func:`~trajset_ros.argoverse.scenarios.find_scenarios`.
        settings: setting name -> classifier settings.
        jobs: worker processes.

    Yields:
        One record per scenario, in input order.
    """
    if jobs <= 1 or len(scenarios) < 2:
        for files in scenarios:
            yield classify_files(files, settings)
        return
    work = [(f, dict(settings)) for f in scenarios]
    with TaskRunner(jobs) as runner:
        done: dict[int, ScenarioClassification] = {}
        next_index = 0
        for idx, rec in runner.run(_classify_task, enumerate(work)):
            done[idx] = rec
            while next_index in done:
                yield done.pop(next_index)
                next_index += 1


@dataclass
class Confusion:
    """Confusion of one setting against the ground truth (None = unknown tag).

    Attributes:
        counts: (truth, tag) -> count; truth in {0, 1}, tag in {0, 1, None}.
    """

    counts: dict[tuple[int, int | None], int] = field(default_factory=dict)
    reasons: dict[str, int] = field(default_factory=dict)

    def add(self, truth: int, tag: int | None, reason: str | None = None) -> None:
        """Count one scene (an unknown tag also by its reason code, ``scene_type.REASONS``)."""
        self.counts[(truth, tag)] = self.counts.get((truth, tag), 0) + 1
        if tag is None:
            code = reason_code(reason)
            self.reasons[code] = self.reasons.get(code, 0) + 1

    def get(self, truth: int, tag: int | None) -> int:
        """Count of scenes with this truth and tag."""
        return self.counts.get((truth, tag), 0)

    @property
    def total(self) -> int:
        """Scenes counted."""
        return sum(self.counts.values())

    @property
    def unknown(self) -> int:
        """Scenes tagged None."""
        return self.get(0, None) + self.get(1, None)

    @property
    def agreement(self) -> float:
        """Share of scenes whose tag equals the truth (unknown counts as wrong)."""
        return (self.get(0, 0) + self.get(1, 1)) / self.total if self.total else math.nan

    @property
    def agreement_classified(self) -> float:
        """Agreement over the scenes with a tag (unknown left out)."""
        n = self.total - self.unknown
        return (self.get(0, 0) + self.get(1, 1)) / n if n else math.nan

    @property
    def unknown_share(self) -> float:
        """Share of scenes tagged None."""
        return self.unknown / self.total if self.total else math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready matrix and figures."""
        return {
            "truth0_tag0": self.get(0, 0),
            "truth0_tag1": self.get(0, 1),
            "truth0_unknown": self.get(0, None),
            "truth1_tag0": self.get(1, 0),
            "truth1_tag1": self.get(1, 1),
            "truth1_unknown": self.get(1, None),
            "total": self.total,
            "agreement": _r(self.agreement),
            "agreement_classified": _r(self.agreement_classified),
            "unknown_share": _r(self.unknown_share),
            "unknown_reasons": dict(sorted(self.reasons.items())),
        }


def _r(x: float) -> float | None:
    return None if math.isnan(x) else round(x, 4)


@dataclass
class EvalReport:
    """Agreement of every setting on a set of scenarios.

    Attributes:
        settings: setting name -> settings.
        confusion: setting name -> confusion matrix.
        num_scenarios: scenarios found.
        skipped: skip reason -> count.
        truth_positive: scenes whose true future enters an intersection.
        synth_checked: scenes with a synthetic sidecar label.
        synth_agree: of those, how many labels equal the map-computed ground truth.
    """

    settings: dict[str, ClassifierSettings]
    confusion: dict[str, Confusion] = field(default_factory=dict)
    num_scenarios: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    truth_positive: int = 0
    synth_checked: int = 0
    synth_agree: int = 0

    def add(self, rec: ScenarioClassification) -> None:
        """Count one scenario."""
        self.num_scenarios += 1
        if rec.skip_reason is not None or rec.truth is None:
            key = rec.skip_reason or "no_ground_truth"
            self.skipped[key] = self.skipped.get(key, 0) + 1
            return
        self.truth_positive += rec.truth
        if rec.synth_label is not None:
            self.synth_checked += 1
            self.synth_agree += int(rec.synth_label == rec.truth)
        for name, result in rec.results.items():
            self.confusion.setdefault(name, Confusion()).add(rec.truth, result.tag, result.reason)

    @property
    def num_evaluated(self) -> int:
        """Scenes with a ground-truth label."""
        return self.num_scenarios - sum(self.skipped.values())

    def best_setting(self) -> str | None:
        """The setting with the highest agreement (ties: the first in order)."""
        best: str | None = None
        for name, c in self.confusion.items():
            if best is None or c.agreement > self.confusion[best].agreement:
                best = name
        return best

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready report."""
        return {
            "num_scenarios": self.num_scenarios,
            "num_evaluated": self.num_evaluated,
            "truth_positive": self.truth_positive,
            "skipped": dict(sorted(self.skipped.items())),
            "synth_label_checked": self.synth_checked,
            "synth_label_agree": self.synth_agree,
            "best_setting": self.best_setting(),
            "settings": {
                name: {"settings": self.settings[name].to_dict(), **c.to_dict()}
                for name, c in self.confusion.items()
            },
        }

    def table(self) -> str:
        """A Markdown table: one row per setting."""
        head = (
            "| setting | T0:0 | T0:1 | T0:? | T1:0 | T1:1 | T1:? | agreement "
            "| agreement (tagged) | unknown |\n"
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        )
        rows = [head]
        for name, c in self.confusion.items():
            rows.append(
                f"| {name} | {c.get(0, 0)} | {c.get(0, 1)} | {c.get(0, None)} | {c.get(1, 0)} "
                f"| {c.get(1, 1)} | {c.get(1, None)} | {_pct(c.agreement)} "
                f"| {_pct(c.agreement_classified)} | {_pct(c.unknown_share)} |"
            )
        return "\n".join(rows)

    def reason_table(self) -> str:
        """A Markdown table: the unknown tags of each setting by reason code."""
        head = "| setting | unknown | " + " | ".join(f"`{c}`" for c in REASONS) + " |"
        rows = [head, "|---|---:|" + "---:|" * len(REASONS)]
        for name, c in self.confusion.items():
            cells = [str(c.reasons.get(code, 0)) for code in REASONS]
            rows.append(f"| {name} | {c.unknown} | " + " | ".join(cells) + " |")
        return "\n".join(rows)


def reason_code(reason: str | None) -> str:
    """The code an unknown tag's reason starts with (``scene_type.REASONS``)."""
    head = (reason or "").split(":", 1)[0].strip()
    return head if head in REASONS else "other"


def _pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{100 * x:.1f}%"


def evaluate(
    records: Iterable[ScenarioClassification],
    settings: Mapping[str, ClassifierSettings],
    min_displacement_m: float | None = None,
    below: bool = False,
) -> EvalReport:
    """Confusion matrices per setting over classified scenarios.

    Args:
        records: from :func:`classify_many`.
        settings: the settings the records were classified with.
        min_displacement_m: count only scenes whose focal track moves at least this far
            between t=49 and t=109 (a reporting split, e.g. 2 m for "moving"); None: all.
        below: count the other scenes instead, those moving less than ``min_displacement_m``
            (the "standing" stratum).

    Returns:
        The report.
    """
    report = EvalReport(settings=dict(settings))
    for name in settings:
        report.confusion[name] = Confusion()
    for rec in records:
        kept = min_displacement_m is None or rec.skip_reason is not None
        if kept or _moves(rec, min_displacement_m) != below:
            report.add(rec)
    return report


def _moves(rec: ScenarioClassification, min_displacement_m: float | None) -> bool:
    """Whether a record passes the displacement split (skipped records always pass)."""
    if min_displacement_m is None or rec.skip_reason is not None:
        return True
    return rec.displacement_m is not None and rec.displacement_m >= min_displacement_m


def resolve_settings(names: Iterable[str]) -> dict[str, ClassifierSettings]:
    """Preset settings by name.

    Raises:
        ValueError: an unknown preset name.
    """
    out: dict[str, ClassifierSettings] = {}
    for name in names:
        if name not in SETTING_PRESETS:
            raise ClassifierSettingsError(
                f"unknown classifier setting {name!r}; presets: {', '.join(SETTING_PRESETS)}"
            )
        out[name] = SETTING_PRESETS[name]
    return out


def scenarios_from_paths(paths: Iterable[Path | str]) -> list[ScenarioFiles]:
    """Every scenario under each path (a root, a folder or a parquet), in order, no repeats."""
    from trajset_ros.argoverse.scenarios import find_scenarios

    seen: set[Path] = set()
    out: list[ScenarioFiles] = []
    for p in paths:
        for files in find_scenarios(p):
            key = files.parquet_path.resolve()
            if key not in seen:
                seen.add(key)
                out.append(files)
    return out
