"""Dataset scans: the one scan and skip policy of AV2 scenarios, and its counts.

:func:`read_scenario` decides, for one scenario, whether it is kept and why not (file-level
and track-level skip reasons, :data:`~trajset_ros.argoverse.focal.SKIP_REASONS`); the builder, the
classifier evaluation and ``trajset av2 info`` (:func:`summarize`) all use it, so a scenario is
skipped for the same reason everywhere. A scan never stops at a bad file.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from trajset_ros.argoverse.focal import (
    SKIP_BAD_MAP,
    SKIP_BAD_SCENARIO,
    SKIP_MISSING_MAP,
    SKIP_NO_DRIVABLE_AREA,
    SKIP_NO_FOCAL,
    FocalTrack,
    SkipReason,
    check_focal,
)
from trajset_ros.argoverse.map_cost import SCAN_RESOLUTION_M, map_cost_problem
from trajset_ros.argoverse.map_limits import PROBLEM_NO_DRIVABLE_AREA, map_problem
from trajset_ros.argoverse.scenarios import (
    NoFocalTrackError,
    ScenarioError,
    ScenarioFiles,
    find_scenarios,
    load_focal_track,
)
from trajset_ros.argoverse.vector_map import MapFormatError, VectorMap
from trajset_ros.core.errors import ArgumentError
from trajset_ros.core.process_pool import TaskRunner

SCAN_CHUNK: Final[int] = 256  # scenarios per task of a parallel scan


@dataclass(frozen=True)
class ScenarioRecord:
    """One scenario of a dataset scan.

    Attributes:
        files: the scenario's files.
        focal: its focal track, when it could be read.
        vector_map: its map, when asked for and readable.
        skip_reason: None if the scenario is kept, else why not.
        error: the message of the error behind a file-level skip reason.
    """

    files: ScenarioFiles
    focal: FocalTrack | None
    vector_map: VectorMap | None
    skip_reason: SkipReason | None
    error: str | None = None

    @property
    def kept(self) -> bool:
        """Whether the scenario passes every check."""
        return self.skip_reason is None


def read_scenario(
    files: ScenarioFiles,
    load_vector_map: bool = True,
    map_loader: Callable[[Path], VectorMap] = VectorMap.from_file,
) -> ScenarioRecord:
    """The scan and skip policy: read one scenario, decide whether it is kept, never raise.

    Checks, in this order (the first that fails is the skip reason; cheap checks first, so a
    skipped scenario costs little):

    1. the scenario file is readable with every focal column (:data:`SKIP_BAD_SCENARIO`) and
       its ``focal_track_id`` has rows (:data:`SKIP_NO_FOCAL`);
    2. the focal track passes the paper's filter, :func:`~trajset_ros.argoverse.focal.check_focal`
       (:data:`SKIP_NOT_VEHICLE`, :data:`SKIP_MISSING_STEPS`, :data:`SKIP_NON_FINITE`);
    3. the map file exists (:data:`SKIP_MISSING_MAP`);
    4. with ``load_vector_map``, the map parses (:data:`SKIP_BAD_MAP`) and has a drivable
       area (:data:`SKIP_NO_DRIVABLE_AREA`: the node refuses such a map, so no set is built
       from it).

    Args:
        files: the scenario.
        load_vector_map: parse (and so validate) the map; False leaves step 4 to the caller
            (``vector_map`` is then None even for a kept scenario).
        map_loader: parses a map file (for example a caching loader); it raises
            :class:`MapFormatError` on a bad map.

    Returns:
        The record: ``focal`` whenever the track could be read, ``vector_map`` when parsed,
        ``skip_reason`` None when kept, and ``error`` the message behind a file-level reason.
    """
    try:
        focal = load_focal_track(files)
    except NoFocalTrackError as exc:
        return ScenarioRecord(files, None, None, SKIP_NO_FOCAL, str(exc))
    except (ScenarioError, OSError) as exc:
        return ScenarioRecord(files, None, None, SKIP_BAD_SCENARIO, str(exc))
    reason = check_focal(focal)
    if reason is not None:
        return ScenarioRecord(files, focal, None, reason)
    if not files.has_map:
        msg = f"{files.parquet_path}: no map file beside it (expected {files.map_path.name})"
        return ScenarioRecord(files, focal, None, SKIP_MISSING_MAP, msg)
    vmap: VectorMap | None = None
    if load_vector_map:
        try:
            vmap = map_loader(files.map_path)
        except (MapFormatError, OSError) as exc:
            return ScenarioRecord(files, focal, None, SKIP_BAD_MAP, str(exc))
        problem = map_problem(vmap)  # the node refuses such a map: no set is built from it
        if problem is not None:
            reason = (
                SKIP_NO_DRIVABLE_AREA if problem.kind == PROBLEM_NO_DRIVABLE_AREA else SKIP_BAD_MAP
            )
            return ScenarioRecord(files, focal, None, reason, problem.message)
        cost = map_cost_problem(vmap, SCAN_RESOLUTION_M)  # bounded work in every later stage
        if cost is not None:
            return ScenarioRecord(files, focal, None, SKIP_BAD_MAP, cost)
    return ScenarioRecord(files, focal, vmap, None)


def scan_scenarios(
    scenarios: Sequence[ScenarioFiles], load_vector_map: bool = True
) -> Iterator[ScenarioRecord]:
    """Read and check scenarios one by one; bad ones are yielded with a reason, never raised.

    Args:
        scenarios: from :func:`find_scenarios`.
        load_vector_map: also parse each map.

    Yields:
        One :class:`ScenarioRecord` per scenario, in order.
    """
    for files in scenarios:
        yield read_scenario(files, load_vector_map)


@dataclass
class ScanSummary:
    """Counts of a dataset scan (``trajset av2 info``).

    Attributes:
        num_scenarios: scenarios found.
        num_kept: scenarios that pass every check.
        focal_types: focal object type -> count (readable scenarios).
        skip_reasons: skip reason -> count.
        cities: city -> count (readable scenarios).
        examples: skip reason -> first error message seen.
    """

    num_scenarios: int = 0
    num_kept: int = 0
    focal_types: Counter[str] = field(default_factory=Counter)
    skip_reasons: Counter[str] = field(default_factory=Counter)
    cities: Counter[str] = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)

    def add(self, record: ScenarioRecord) -> None:
        """Count one scanned scenario."""
        self.num_scenarios += 1
        if record.focal is not None:
            self.focal_types[record.focal.object_type] += 1
            self.cities[record.focal.city_name] += 1
        if record.skip_reason is None:
            self.num_kept += 1
        else:
            self.skip_reasons[record.skip_reason] += 1
            if record.error is not None:
                self.examples.setdefault(record.skip_reason, record.error)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready counts."""
        return {
            "num_scenarios": self.num_scenarios,
            "num_kept": self.num_kept,
            "focal_types": dict(sorted(self.focal_types.items())),
            "skip_reasons": dict(sorted(self.skip_reasons.items())),
            "cities": dict(sorted(self.cities.items())),
            "examples": dict(sorted(self.examples.items())),
        }

    def merge(self, other: ScanSummary) -> None:
        """Add the counts of another summary (of other scenarios)."""
        self.num_scenarios += other.num_scenarios
        self.num_kept += other.num_kept
        self.focal_types.update(other.focal_types)
        self.skip_reasons.update(other.skip_reasons)
        self.cities.update(other.cities)
        for reason, msg in other.examples.items():
            self.examples.setdefault(reason, msg)


def _summarize_chunk(task: tuple[Sequence[ScenarioFiles], bool]) -> ScanSummary:
    scenarios, load_vector_map = task
    summary = ScanSummary()
    for record in scan_scenarios(scenarios, load_vector_map):
        summary.add(record)
    return summary


def summarize(
    root: Path | str,
    load_vector_map: bool = True,
    workers: int = 1,
    chunk_size: int = SCAN_CHUNK,
) -> ScanSummary:
    """Scan every scenario under ``root`` and count types and skip reasons.

    Args:
        root: dataset root (see :func:`~trajset_ros.argoverse.scenarios.find_scenarios`).
        load_vector_map: also parse each map (catches bad maps; slower).
        workers: processes to scan with (1 scans in this process).
        chunk_size: scenarios per task of a parallel scan.

    Returns:
        The counts (the same for any number of workers, examples aside).

    Raises:
        ScenarioError: the path holds no scenario.
        ValueError: workers < 1.
    """
    if workers < 1:
        raise ArgumentError("workers", f"must be >= 1, got {workers}")
    found = find_scenarios(root)
    if workers == 1 or len(found) <= chunk_size:
        return _summarize_chunk((found, load_vector_map))
    step = max(chunk_size, 1)
    chunks = [(found[i : i + step], load_vector_map) for i in range(0, len(found), step)]
    summary = ScanSummary()
    with TaskRunner(workers) as runner:
        for part in runner.map_ordered(_summarize_chunk, chunks):
            summary.merge(part)
    return summary
