"""The hostile-input fuzz in the suite: a few deterministic cases per target (bench/fuzz.py: many).

Every target must show no exception outside its documented error types and no wrong valid
answer.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from typing import Any

import pytest
from support.fuzz import EXCEPTION, WRONG_VALID, Verdict, run_target, scratch_dir
from support.fuzz_targets import build_targets

EXAMPLES = 60


@pytest.fixture(scope="module")
def targets() -> Iterator[dict[str, Any]]:
    folder = scratch_dir()
    try:
        yield build_targets(folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _run(targets: dict[str, Any], name: str) -> Any:
    strategy, check = targets[name]
    return run_target(name, strategy, check, EXAMPLES, seed=16)


@pytest.mark.parametrize("name", ["map_json", "load_map_json", "mcap", "renamed_copy"])
def test_no_undocumented_exception_and_no_wrong_valid(targets: dict[str, Any], name: str) -> None:
    report = _run(targets, name)
    assert report.cases == EXAMPLES
    assert (report.exceptions, report.wrong_valid) == (0, 0), report.examples


def test_track_queries_raise_nothing(targets: dict[str, Any]) -> None:
    report = _run(targets, "track_query")
    assert report.cases == EXAMPLES
    assert report.exceptions == 0, report.examples
    assert report.wrong_valid == 0, report.examples


def test_manifests_raise_only_artifact_error(targets: dict[str, Any]) -> None:
    report = _run(targets, "manifest")
    assert report.cases == EXAMPLES
    assert (report.exceptions, report.wrong_valid) == (0, 0), report.examples


@pytest.mark.parametrize("kind", [EXCEPTION, WRONG_VALID])
def test_the_fuzz_counts_every_case_and_every_failure(targets: dict[str, Any], kind: str) -> None:
    """The counts the tests above assert on can move: a check that fails every case is seen."""
    strategy, _ = targets["track_query"]
    report = run_target("always_failing", strategy, lambda case: Verdict(kind, "x"), 7, seed=3)
    assert report.cases == 7 and report.counts[kind] == 7
    assert report.exceptions + report.wrong_valid == 7 and report.examples[kind]
