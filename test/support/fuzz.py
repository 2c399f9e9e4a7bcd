"""Hypothesis strategies and checks for hostile input: map JSON, manifests, track states, MCAP.

Each target pairs a strategy (the hostile inputs) with a check that runs one case through the
real code and classifies it (:class:`Verdict`): ``ok`` (accepted and right, or refused with a
documented error), ``exception`` (an error type outside the documented ones) or ``wrong_valid``
(accepted although it must be refused, or a valid answer that is wrong). The test suite runs a
few examples per target (test/test_fuzz.py); bench/fuzz.py runs thousands and prints the counts.
The MCAP target's check reads bags, so it lives in the ROS layer
(:mod:`support.fuzz_targets`); its strategy is here.

Cases are built from small valid inputs by one or more mutations; a mutation that makes the
input invalid by the product's rules is marked ``must_refuse``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from trajset_ros.argoverse.vector_map import MAX_ABS_COORDINATE, MapFormatError, VectorMap
from trajset_ros.core.constants import SCENE_TYPES
from trajset_ros.core.geometry import yaw_from_quaternion
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.query import TrackQuery
from trajset_ros.sets.artifacts import ArtifactError, load_manifest

OK: Final[str] = "ok"
EXCEPTION: Final[str] = "exception"
WRONG_VALID: Final[str] = "wrong_valid"


@dataclass(frozen=True)
class Verdict:
    """The outcome of one case: :data:`OK`, :data:`EXCEPTION` or :data:`WRONG_VALID`."""

    kind: str
    detail: str = ""


@dataclass
class Case:
    """One hostile input: the data, and whether the product's rules say it must be refused."""

    data: Any
    must_refuse: bool
    mutations: list[str] = field(default_factory=list)


# --- map JSON --------------------------------------------------------------------------------

WEIRD_SCALARS: Final[tuple[Any, ...]] = (
    1.5,
    True,
    False,
    None,
    "7",
    "",
    [],
    {},
    [1],
    2**70,
    -(2**64),
    float("nan"),
    float("inf"),
    1e308,
    -1e308,
)


def base_map_doc(n_lanes: int = 2, half: float = 40.0) -> dict[str, Any]:
    """A small valid AV2 forecasting map: parallel straight lanes in a drivable square."""
    lanes = {}
    for i in range(n_lanes):
        y0 = 3.5 * i
        pts = [{"x": float(x), "y": y0, "z": 0.0} for x in range(-30, 31, 10)]
        lanes[str(100 + i)] = {
            "id": 100 + i,
            "is_intersection": i % 2 == 1,
            "lane_type": "VEHICLE",
            "centerline": pts,
            "left_lane_boundary": [{**p, "y": y0 + 1.75} for p in pts],
            "right_lane_boundary": [{**p, "y": y0 - 1.75} for p in pts],
            "left_lane_mark_type": "NONE",
            "right_lane_mark_type": "NONE",
            "successors": [100 + (i + 1) % n_lanes],
            "predecessors": [],
            "left_neighbor_id": None,
            "right_neighbor_id": None,
        }
    square = [
        {"x": -half, "y": -half, "z": 0.0},
        {"x": half, "y": -half, "z": 0.0},
        {"x": half, "y": half, "z": 0.0},
        {"x": -half, "y": half, "z": 0.0},
    ]
    return {
        "pedestrian_crossings": {},
        "lane_segments": lanes,
        "drivable_areas": {"0": {"area_boundary": square, "id": 0}},
    }


def _mutate_map(draw: Callable[..., Any], doc: dict[str, Any], case: Case) -> None:
    before = case.must_refuse
    try:
        _apply_map_mutation(draw, doc, case)
    except (KeyError, TypeError, IndexError, AttributeError):  # an earlier mutation broke it
        case.must_refuse = before
        case.mutations.append("skipped")


def _apply_map_mutation(draw: Callable[..., Any], doc: dict[str, Any], case: Case) -> None:
    lanes = doc["lane_segments"]
    key = draw(st.sampled_from(sorted(lanes)))
    lane = lanes[key]
    kind = draw(
        st.sampled_from(
            (
                "lane_id",
                "successor",
                "key",
                "repeat_id",
                "coordinate",
                "far_point",
                "flat_area",
                "missing_key",
                "not_a_list",
                "lane_type",
                "mark_type",
                "valid_id_change",
                "extra_field",
                "star",
                "squares",
            )
        )
    )
    case.mutations.append(kind)
    if kind == "lane_id":
        lane["id"] = draw(st.sampled_from(WEIRD_SCALARS))
        case.must_refuse = True
    elif kind == "successor":
        lane["successors"] = [draw(st.sampled_from(WEIRD_SCALARS))]
        case.must_refuse = True
    elif kind == "key":
        lanes[str(draw(st.integers(0, 99)))] = lanes.pop(key)
        case.must_refuse = True
    elif kind == "repeat_id":
        other = [k for k in lanes if k != key]
        if other:
            lanes[other[0]]["id"] = lane["id"]
            case.must_refuse = True
    elif kind == "coordinate":
        field_name = draw(st.sampled_from(("centerline", "left_lane_boundary")))
        pts = lane[field_name]
        pts[draw(st.integers(0, len(pts) - 1))][draw(st.sampled_from("xy"))] = draw(
            st.sampled_from(("1.0", True, None, [1.0], {"v": 1}, float("nan"), float("-inf")))
        )
        case.must_refuse = True
    elif kind == "far_point":
        v = draw(st.floats(MAX_ABS_COORDINATE * 1.01, 1e308)) * draw(st.sampled_from((1, -1)))
        lane["right_lane_boundary"][0]["x"] = v
        case.must_refuse = True
    elif kind == "flat_area":
        c = draw(st.floats(-10, 10))
        doc["drivable_areas"]["0"]["area_boundary"] = [
            {"x": c + t, "y": c + 2 * t, "z": 0.0} for t in (0.0, 1.0, 2.0, 3.0)
        ]
        case.must_refuse = True
    elif kind == "missing_key":
        del lane[draw(st.sampled_from(("id", "successors", "lane_type", "is_intersection")))]
        case.must_refuse = True
    elif kind == "not_a_list":
        lane[draw(st.sampled_from(("centerline", "successors", "left_lane_boundary")))] = draw(
            st.sampled_from(("abc", 5, {"x": 1}, None))
        )
        case.must_refuse = True
    elif kind == "lane_type":
        lane["lane_type"] = draw(st.sampled_from(("TRAIN", 3, None, ["VEHICLE"], "vehicle")))
        case.must_refuse = True
    elif kind == "mark_type":
        lane["left_lane_mark_type"] = draw(st.sampled_from((3, ["X"], {"a": 1})))
        case.must_refuse = True
    elif kind == "valid_id_change":  # a legal edit: id and key changed together
        if case.must_refuse:  # it could repair an earlier bad id or key: keep the case clear
            case.mutations.append("skipped")
            return
        new = draw(st.integers(1_000, 2**62))
        lane["id"] = new
        lanes[str(new)] = lanes.pop(key)
    elif kind in ("star", "squares") and case.must_refuse:  # it could repair a bad area
        case.mutations.append("skipped")
    elif kind == "star":  # a valid but costly drivable area (issue 27): built or refused
        spikes, box = draw(st.integers(3, 3000)), draw(st.floats(10.0, 1000.0))
        ang = np.arange(2 * spikes) * (np.pi / spikes)
        rad = np.where(np.arange(2 * spikes) % 2 == 0, box / 2.0, 1.0)
        doc["drivable_areas"]["0"]["area_boundary"] = [
            {"x": round(float(r * np.cos(a)), 2), "y": round(float(r * np.sin(a)), 2), "z": 0.0}
            for a, r in zip(ang, rad, strict=True)
        ]
    elif kind == "squares":  # many overlapping drivable squares (issue 27)
        count, half = draw(st.integers(2, 600)), draw(st.floats(5.0, 450.0))
        offsets = np.random.default_rng(draw(st.integers(0, 2**32 - 1))).uniform(
            -20, 20, (count, 2)
        )
        doc["drivable_areas"] = {
            str(k + 1): {
                "id": k + 1,
                "area_boundary": [
                    {
                        "x": round(float(ox + sx * half), 2),
                        "y": round(float(oy + sy * half), 2),
                        "z": 0.0,
                    }
                    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
                ],
            }
            for k, (ox, oy) in enumerate(offsets)
        }
    else:  # unknown extra fields are allowed
        lane[draw(st.text(min_size=1, max_size=8))] = draw(st.sampled_from(WEIRD_SCALARS))


def _text_mutation(draw: Callable[..., Any], text: bytes, case: Case) -> bytes:
    kind = draw(st.sampled_from(("repeat_key", "truncate", "nest", "garbage", "bytes_flip")))
    case.mutations.append(kind)
    if kind == "repeat_key":
        marker = b'"lane_segments": {'
        doc = json.loads(text)
        if not doc.get("lane_segments"):
            return text
        key, lane = next(iter(doc["lane_segments"].items()))
        dup = json.dumps({key: lane}).encode()[1:-1]
        case.must_refuse = True
        return text.replace(marker, marker + dup + b", ", 1)
    case.must_refuse = True
    if kind == "truncate":
        return text[: draw(st.integers(0, max(0, len(text) - 2)))]
    if kind == "nest":
        depth: int = draw(st.integers(500, 200_000))
        return b'{"lane_segments": ' + b"[" * depth + b"]" * depth + b', "drivable_areas": {}}'
    if kind == "garbage":
        garbage: bytes = draw(st.binary(max_size=64))
        return garbage
    pos = draw(st.integers(0, len(text) - 1))
    return text[:pos] + bytes([text[pos] ^ 0xFF]) + text[pos + 1 :]


@st.composite
def map_json_cases(draw: Callable[..., Any]) -> Case:
    """A map JSON text: a small valid map with 0-3 document mutations or one text mutation."""
    doc = base_map_doc(draw(st.integers(1, 4)))
    case = Case(data=b"", must_refuse=False)
    for _ in range(draw(st.integers(0, 3))):
        _mutate_map(draw, doc, case)
    text = json.dumps(doc).encode()  # NaN / Infinity literals, as Python writes them
    if draw(st.booleans()) and draw(st.booleans()):
        text = _text_mutation(draw, text, case)
    case.data = text
    return case


def refusal_verdict(case: Case, run: Callable[[], object], documented: type[Exception]) -> Verdict:
    """Classify one run of a case by what it raised.

    A documented error is a refusal (:data:`OK`), another error an :data:`EXCEPTION`, and the
    acceptance of a must-refuse case a :data:`WRONG_VALID`.
    """
    try:
        run()
    except documented:
        return Verdict(OK)
    except Exception as exc:  # what the fuzz counts
        return Verdict(EXCEPTION, f"{type(exc).__name__}: {str(exc)[:160]} {case.mutations}")
    if case.must_refuse:
        return Verdict(WRONG_VALID, f"accepted {case.mutations}")
    return Verdict(OK)


def check_vector_map(case: Case) -> Verdict:
    """``VectorMap.from_json`` raises only MapFormatError and accepts no must-refuse map."""
    return refusal_verdict(case, lambda: VectorMap.from_json(case.data, "fuzz"), MapFormatError)


def check_load_map_json(service: AnchorService) -> Callable[[Case], Verdict]:
    """``AnchorService.load_map_json`` raises only MapRejectedError, accepts no bad map."""
    from trajset_ros.serve.causes import MapRejectedError

    def check(case: Case) -> Verdict:
        return refusal_verdict(
            case, lambda: service.load_map_json(case.data, source="fuzz"), MapRejectedError
        )

    return check


# --- manifests -------------------------------------------------------------------------------


@st.composite
def manifest_cases(draw: Callable[..., Any], valid_doc: dict[str, Any], outside: Path) -> Case:
    """A ``manifest.json`` text from a valid manifest (its set files are beside it).

    Args:
        draw: hypothesis's draw.
        valid_doc: the valid manifest.
        outside: the set folder's parent, holding copies of the set files: an escaping path
            (``../<file>`` or the absolute path of a copy) finds a real set there.
    """
    doc = json.loads(json.dumps(valid_doc))
    case = Case(data=b"", must_refuse=False)
    name = draw(st.sampled_from(sorted(doc["sets"])))
    entry = doc["sets"][name]
    kind = draw(
        st.sampled_from(
            (
                "none",
                "escape",
                "absolute",
                "sha",
                "file_type",
                "serve_type",
                "drop",
                "version",
                "entry_type",
                "garbage",
                "nest",
                "size",
            )
        )
    )
    case.mutations.append(kind)
    case.must_refuse = kind not in ("none", "size")
    if kind == "escape":
        entry["file"] = "../" + entry["file"]
    elif kind == "absolute":
        entry["file"] = str(outside / entry["file"])
    elif kind == "sha":
        entry["sha256"] = draw(st.sampled_from(("0" * 64, "", None, 5)))
    elif kind == "file_type":
        entry["file"] = draw(st.sampled_from((None, 5, ["a"], {"a": 1}, "", ".")))
    elif kind == "serve_type":
        doc["serve"][draw(st.sampled_from(SCENE_TYPES))] = draw(
            st.sampled_from((None, 5, ["a"], {"a": 1}))
        )
    elif kind == "drop":
        del entry[draw(st.sampled_from(sorted(entry)))]
        case.must_refuse = False  # only 'file' and 'sha256' matter; decided by the outcome
        case.mutations.append("dropped")
    elif kind == "version":
        doc["format_version"] = draw(st.sampled_from((None, "1", 99, 1.5)))
    elif kind == "entry_type":
        doc["sets"][name] = draw(st.sampled_from((None, 5, "x", [])))
    elif kind == "size":
        entry["size"] = draw(st.sampled_from((-1, "big", None)))
    text = json.dumps(doc).encode()
    if kind == "garbage":
        text = draw(st.binary(max_size=64))
    elif kind == "nest":
        depth: int = draw(st.integers(500, 100_000))
        text = b'{"format_version": 1, "sets": ' + b"[" * depth + b"]" * depth + b"}"
    case.data = text
    return case


def check_manifest(folder: Path) -> Callable[[Case], Verdict]:
    """``load_manifest(folder).load_served()`` raises only ArtifactError; no escaping path."""

    def check(case: Case) -> Verdict:
        (folder / "manifest.json").write_bytes(case.data)
        return refusal_verdict(case, lambda: load_manifest(folder).load_served(), ArtifactError)

    return check


# --- Odometry-shaped track states ------------------------------------------------------------

_COORD: Final[st.SearchStrategy[float]] = st.one_of(
    st.floats(-60.0, 60.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from((1e300, -1e300, 1e7, 5e6)),
)
_QUAT: Final[st.SearchStrategy[float]] = st.one_of(
    st.floats(-1.0, 1.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from((0.0, 1e-300, 1e200, -1e200, 1e308)),
    st.sampled_from((5e-324, -5e-324, 2.2e-308, 1e-310, 4.9e-7)),  # denormals (issue 27)
    st.floats(-1e-300, 1e-300, allow_subnormal=True),
)


@st.composite
def odometry_cases(draw: Callable[..., Any]) -> Case:
    """An Odometry's fields: frame ids, stamp, position, orientation quaternion, velocity."""
    q = [draw(_QUAT) for _ in range(4)]
    if draw(st.booleans()):  # a plausible heading, scaled by a power of ten
        yaw = draw(st.floats(-math.pi, math.pi))
        scale = 10.0 ** draw(st.integers(-300, 300))
        q = [0.0, 0.0, math.sin(yaw / 2) * scale, math.cos(yaw / 2) * scale]
    fields = {
        "track_id": draw(st.one_of(st.text(max_size=12), st.sampled_from(("", " ", "\t")))),
        "frame_id": draw(st.sampled_from(("map", "map", "map", "", "odom", "map "))),
        "stamp_ns": draw(st.integers(0, 2**63 - 1)),
        "x": draw(_COORD),
        "y": draw(_COORD),
        "q": q,
        "speed": draw(st.one_of(st.floats(0, 40), st.floats(allow_nan=True))),
    }
    return Case(data=fields, must_refuse=False)


YAW_CONDITION_MIN: Final[float] = 1e-9
"""Below this length of atan2's argument vector the heading is undefined (a pure roll or pitch
of 180 degrees): any yaw is as right as another there, so the yaw check skips the case."""


def reference_yaw(q: list[float]) -> float | None:
    """Yaw of a quaternion normalised with ``math.hypot`` (no overflow).

    Returns:
        The yaw; NaN for an unusable quaternion (non-finite or zero); None when the heading
        is undefined (see :data:`YAW_CONDITION_MIN`).
    """
    if not all(math.isfinite(v) for v in q):
        return math.nan
    peak = max(abs(v) for v in q)
    if peak == 0.0:
        return math.nan
    qx, qy, qz, qw = (v / peak for v in q)
    n = math.hypot(qx, qy, qz, qw)
    qx, qy, qz, qw = (v / n for v in (qx, qy, qz, qw))
    num, den = 2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)
    if math.hypot(num, den) < YAW_CONDITION_MIN:
        return None
    return math.atan2(num, den)


def check_answer(service: AnchorService) -> Callable[[Case], Verdict]:
    """``AnchorService.answer`` never raises; a valid answer is right (see the module doc).

    Right means: a finite pose inside the map's extent, the heading of the normalised
    quaternion, a non-blank track id, a known scene type, and with DAC every kept anchor
    inside the drivable area.
    """

    def check(case: Case) -> Verdict:
        f = case.data
        try:  # the node's Odometry -> query conversion, then the answer
            query = TrackQuery(
                track_id=f["track_id"],
                frame_id=f["frame_id"],
                stamp_ns=f["stamp_ns"],
                x=f["x"],
                y=f["y"],
                yaw=yaw_from_quaternion(*f["q"]),
                speed=f["speed"],
            )
            result = service.answer(query)
        except Exception as exc:  # what the fuzz counts
            return Verdict(EXCEPTION, f"{type(exc).__name__}: {str(exc)[:120]} q={f['q']}")
        if not result.valid:
            return Verdict(OK)
        state = service.map_state
        x, y, yaw = result.pose
        wrong: list[str] = []
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            wrong.append("non-finite pose")
        elif state is None or not state.contains_pose(
            x, y, service.settings.classifier.search_radius_m
        ):
            wrong.append("pose off the map")
        ref = reference_yaw(f["q"])
        if ref is not None and (
            not math.isfinite(ref) or abs(math.remainder(yaw - ref, 2 * math.pi)) > 1e-6
        ):
            wrong.append(f"yaw {yaw} for quaternion {f['q']} (expected {ref})")
        if not f["track_id"].strip():
            wrong.append(f"blank track id {f['track_id']!r}")
        if result.scene_type not in SCENE_TYPES:
            wrong.append(f"scene type {result.scene_type!r}")
        if (
            state is not None
            and state.area is not None
            and result.k_kept
            and not result.dac_fallback
        ):
            inside = state.area.contains(result.anchors.reshape(-1, 2).astype(np.float64))
            if not bool(np.all(inside)):
                wrong.append("an anchor outside the drivable area")
        return Verdict(WRONG_VALID, "; ".join(wrong)) if wrong else Verdict(OK)

    return check


# --- MCAP bytes ------------------------------------------------------------------------------


@st.composite
def mcap_cases(draw: Callable[..., Any], valid: bytes, bombs: tuple[bytes, ...] = ()) -> Case:
    """A damaged copy of a valid bag: flips, truncation, splices, zeroed or repeated runs.

    Or (issue 27) a compression bomb of ``bombs``, damaged or not (every one must be refused).
    """
    use_bomb = bool(bombs) and draw(st.integers(0, 4)) == 0
    data = bytearray(draw(st.sampled_from(bombs)) if use_bomb else valid)
    case = Case(data=b"", must_refuse=True, mutations=["bomb"] if use_bomb else [])
    if use_bomb and draw(st.booleans()):
        case.data = bytes(data)
        return case
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(("flip", "truncate", "splice", "zero", "repeat", "garbage")))
        case.mutations.append(kind)
        n = len(data)
        if n == 0:
            break
        pos = draw(st.integers(0, n - 1))
        if kind == "flip":
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif kind == "truncate":
            del data[pos:]
        elif kind == "splice":
            data[pos:pos] = draw(st.binary(min_size=1, max_size=32))
        elif kind == "zero":
            length = draw(st.integers(1, 64))
            data[pos : pos + length] = bytes(len(data[pos : pos + length]))
        elif kind == "repeat":
            data[pos:pos] = data[pos : pos + draw(st.integers(1, 256))]
        else:
            data = bytearray(draw(st.binary(max_size=256)))
    case.data = bytes(data)
    case.must_refuse = use_bomb or case.data != valid
    return case


# --- renamed copies of a build scene (provenance by content) ---------------------------------

_NAME_CHARS: Final[str] = "abcdefghijklmnopqrstuvwxyz0123456789-_."


@st.composite
def renamed_copy_cases(draw: Callable[..., Any]) -> Case:
    """A new scenario id for a copy of a build scene, and whether the copy is damaged."""
    new_id = draw(
        st.text(_NAME_CHARS, min_size=1, max_size=40).filter(lambda s: s not in {".", ".."})
    )
    damage = draw(st.sampled_from(("none", "none", "none", "truncate", "garbage")))
    return Case(data={"id": new_id, "damage": damage}, must_refuse=damage == "none")


def check_renamed_copy(source: Path, folder: Path) -> Callable[[Case], Verdict]:
    """A copy of ``source``'s scene under a new folder and file name is in sample by content.

    ``must_refuse`` here means "must be found in sample": an intact copy must overlap the build
    (:meth:`BuildScenes.overlap_ids` on the table's own ids); a damaged one may only raise
    :class:`ScenarioError` when read.
    """
    from trajset_ros.argoverse.scenarios import ScenarioError, find_scenarios, scenario_ids_of
    from trajset_ros.sets.provenance import BuildScenes

    files = find_scenarios(source)[0]
    data = files.parquet_path.read_bytes()
    used = BuildScenes.of([files.scenario_id])

    def check(case: Case) -> Verdict:
        new_id, damage = case.data["id"], case.data["damage"]
        scene = folder / "copy" / new_id
        scene.mkdir(parents=True, exist_ok=True)
        copy = scene / f"scenario_{new_id}.parquet"
        body = data[: len(data) // 2] if damage == "truncate" else data
        copy.write_bytes(b"garbage" if damage == "garbage" else body)
        try:
            (ref,) = [f for f in find_scenarios(scene) if f.parquet_path == copy]
            ids = scenario_ids_of(ref.parquet_path, ref.scenario_id)
            found = used.overlap_ids(ids, None) is not None
        except ScenarioError:
            return Verdict(OK)
        except Exception as exc:  # what the fuzz counts
            return Verdict(EXCEPTION, f"{type(exc).__name__}: {str(exc)[:160]} {case.data}")
        finally:
            copy.unlink(missing_ok=True)
        if case.must_refuse and not found:
            return Verdict(WRONG_VALID, f"a renamed copy {new_id!r} was taken out of sample")
        return Verdict(OK)

    return check


@dataclass
class TargetReport:
    """Counts of one target's run: cases, verdicts, and a few examples of each failure."""

    target: str
    cases: int = 0
    counts: Counter[str] = field(default_factory=Counter)
    examples: dict[str, list[str]] = field(default_factory=dict)

    @property
    def exceptions(self) -> int:
        """Cases that raised an error outside the documented types."""
        return self.counts[EXCEPTION]

    @property
    def wrong_valid(self) -> int:
        """Cases accepted although they must be refused, or valid answers that are wrong."""
        return self.counts[WRONG_VALID]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready counts and examples."""
        return {
            "cases": self.cases,
            "exceptions": self.exceptions,
            "wrong_valid": self.wrong_valid,
            "examples": self.examples,
        }


def run_target(
    name: str,
    strategy: st.SearchStrategy[Case],
    check: Callable[[Case], Verdict],
    examples: int,
    seed: int = 0,
    keep_examples: int = 3,
) -> TargetReport:
    """Run ``examples`` hypothesis cases of one target (no shrinking: every case is counted).

    Args:
        name: the target's name.
        strategy: the cases.
        check: classifies one case.
        examples: how many cases.
        seed: hypothesis seed (the same seed and code give the same cases).
        keep_examples: failure details kept per verdict kind.

    Returns:
        The counts.
    """
    report = TargetReport(name)

    @hypothesis_seed(seed)
    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def body(case: Case) -> None:
        verdict = check(case)
        report.cases += 1
        report.counts[verdict.kind] += 1
        if verdict.kind != OK:
            kept = report.examples.setdefault(verdict.kind, [])
            if len(kept) < keep_examples:
                kept.append(verdict.detail)

    body()
    return report


def scratch_dir() -> Path:
    """A fresh folder for a fuzz run's files (the caller removes it)."""
    return Path(tempfile.mkdtemp(prefix=f"trajset_fuzz_{os.getpid()}_"))
