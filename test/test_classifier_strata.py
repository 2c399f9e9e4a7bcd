"""The classifier evaluation per stratum: unknown tags counted by reason code (issue 23)."""

from __future__ import annotations

from trajset_ros.classify.evaluation import (
    Confusion,
    ScenarioClassification,
    evaluate,
    reason_code,
)
from trajset_ros.classify.scene_type import (
    REASON_NO_LANE_NEAR,
    REASON_NO_PARALLEL_LANE,
    SceneResult,
)
from trajset_ros.classify.settings import ClassifierSettings


def _rec(
    sid: str, truth: int, tag: int | None, moved: float, reason: str | None
) -> ScenarioClassification:
    res = SceneResult(
        tag=tag,
        scene_type={None: "unknown", 0: "non_intersection", 1: "intersection"}[tag],
        source_lane=None if tag is None else 1,
        goal_lanes=() if tag is None else (1,),
        candidates=(),
        reason=reason,
    )
    return ScenarioClassification(
        sid, f"{sid}.parquet", truth=truth, displacement_m=moved, results={"paper": res}
    )


def test_reason_code_reads_the_code_before_the_colon() -> None:
    assert (
        reason_code(f"{REASON_NO_LANE_NEAR}: no lane centerline within 5.0 m")
        == REASON_NO_LANE_NEAR
    )
    assert reason_code("something else") == "other" and reason_code(None) == "other"


def test_unknowns_are_counted_by_reason_in_each_stratum() -> None:
    records = [
        _rec("a", 1, None, 7.0, f"{REASON_NO_LANE_NEAR}: far"),
        _rec("b", 0, 0, 9.0, None),
        _rec("c", 0, None, 0.1, f"{REASON_NO_PARALLEL_LANE}: 2 lane(s)"),
        _rec("d", 0, None, 0.2, f"{REASON_NO_LANE_NEAR}: far"),
        _rec("e", 1, 1, 0.3, None),
    ]
    settings = {"paper": ClassifierSettings()}
    every = evaluate(records, settings).confusion["paper"]
    moving = evaluate(records, settings, min_displacement_m=5.0).confusion["paper"]
    standing = evaluate(records, settings, min_displacement_m=5.0, below=True).confusion["paper"]
    assert (every.total, moving.total, standing.total) == (5, 2, 3)
    assert every.reasons == {REASON_NO_LANE_NEAR: 2, REASON_NO_PARALLEL_LANE: 1}
    assert moving.reasons == {REASON_NO_LANE_NEAR: 1} and moving.agreement == 0.5
    assert standing.reasons == {REASON_NO_LANE_NEAR: 1, REASON_NO_PARALLEL_LANE: 1}
    assert standing.unknown_share == 2 / 3
    assert every.to_dict()["unknown_reasons"] == every.reasons
    c = Confusion()
    c.add(0, 0, "ignored: a tagged scene has no reason")
    assert c.reasons == {}
