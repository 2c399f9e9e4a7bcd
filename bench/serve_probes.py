"""Hostile-input probes of the serving core (issue 16, items 6-10), runnable before and after.

Each probe feeds the service (``AnchorService``, no ROS) what a hostile or careless publisher
would, and counts per probe: cases tried, crashes (an exception other than the documented
``MapRejectedError``), hangs (a case over ``--hang-s``), wrong outputs (an answer marked valid
that is wrong: wrong heading, a pose far off the map, a zero-area map, a bad track id) and
inputs lost without being counted.

- ``map_fuzz``: random corruptions of the real fixture map's JSON (``testing.hostile_maps``),
  through ``load_map_json``; an accepted map is then asked for a pose at x = 1e300;
- ``map_memory``: distinct large maps loaded in a row; the figure is the memory growth;
- ``quaternion``: orientations scaled by 1e-200 .. 1e300 through ``track_query`` and
  ``answer``: the answer must keep the unscaled heading (or be rejected);
- ``track_ids``: blank, control-character, 257-character and 1 MB ids must be rejected, good
  ones answered;
- ``track_queue``: bursts into the per-track input queue; every state must be accounted for.

Run it against another checkout with ``PYTHONPATH=<checkout> python bench/serve_probes.py``
(probes that need an API the checkout lacks are reported as such). Same-run baseline: the
unmodified fixture map and unscaled poses answered valid. Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import importlib.util
import math
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from _figures import print_figures

sys.path.insert(0, str(Path(__file__).resolve().parent))

from trajset_ros.ros.env import ensure_local_dds

ensure_local_dds()

import numpy as np  # noqa: E402

from trajset_ros.argoverse.vector_map import VectorMap  # noqa: E402
from trajset_ros.ros.track_msgs import odometry_msg, track_query  # noqa: E402
from trajset_ros.serve.anchor_service import AnchorService  # noqa: E402
from trajset_ros.serve.causes import MapRejectedError  # noqa: E402
from trajset_ros.serve.query import TrackQuery  # noqa: E402
from trajset_ros.serve.settings import ServiceSettings  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.fixture_map import POSES, fixture_map_path  # noqa: E402
from support.sets import write_fixture_sets  # noqa: E402


def _hostile_maps() -> ModuleType:
    """``support.hostile_maps``, from this bench's checkout if the path lacks it."""
    try:
        return importlib.import_module("support.hostile_maps")
    except ImportError:
        path = Path(__file__).resolve().parents[1] / "test/support/hostile_maps.py"
        spec = importlib.util.spec_from_file_location("hostile_maps", path)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod


def fixture_service(anchors: int) -> tuple[AnchorService, VectorMap]:
    """A warmed-up service with three ``anchors``-sets and the fixture map installed."""
    if not fixture_map_path().is_file():
        sys.exit(f"fixture map not found: {fixture_map_path()} (set TRAJSET_AV2_FIXTURES)")
    vm = VectorMap.from_file(fixture_map_path())
    with tempfile.TemporaryDirectory() as tmp:
        manifest = write_fixture_sets(Path(tmp), anchors, seed=0, label="bench")
        svc = AnchorService.from_manifest(manifest, ServiceSettings())
    svc.warm_up()
    svc.install_map(svc.build_map_state(vm))
    return svc, vm


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


def _row(
    cases: int, crashes: int = 0, hangs: int = 0, wrong: int = 0, lost: int = 0
) -> dict[str, int]:
    return {"cases": cases, "crashes": crashes, "hangs": hangs, "wrong": wrong, "lost": lost}


def probe_map_fuzz(
    svc: AnchorService, vm: VectorMap, n: int, seed: int, hang_s: float
) -> dict[str, Any]:
    hm = _hostile_maps()
    doc = hm.fixture_doc(vm)
    rng = np.random.default_rng(seed)
    crashes, hangs, wrong, accepted = 0, 0, 0, 0
    kinds: dict[str, int] = {}
    far = TrackQuery("probe", "map", 1, 1e300, POSES[0][1], 0.0)
    for _ in range(n):
        data = hm.mutated_map_json(doc, rng)
        t0 = time.perf_counter()
        try:
            state = svc.load_map_json(data, source="fuzz")
        except MapRejectedError:
            state = None
        except Exception as exc:
            crashes += 1
            kinds[type(exc).__name__] = kinds.get(type(exc).__name__, 0) + 1
            state = None
        if time.perf_counter() - t0 > hang_s:
            hangs += 1
        if state is None:
            continue
        accepted += 1
        areas = [
            0.5
            * abs(
                float(np.dot(r[:, 0], np.roll(r[:, 1], -1)) - np.dot(r[:, 1], np.roll(r[:, 0], -1)))
            )
            for r in state.vector_map.drivable_areas
        ]
        if svc.answer(far).valid or sum(areas) < 1.0:
            wrong += 1
    return {**_row(n, crashes, hangs, wrong), "accepted": accepted, "exceptions": kinds}


def probe_map_memory(svc: AnchorService, vm: VectorMap, maps: int, copies: int) -> dict[str, Any]:
    hm = _hostile_maps()
    gc.collect()
    rss = [_rss_mb()]
    sizes = []
    for tag in range(maps):
        data = hm.many_lanes_map_json(vm, copies, tag + 1)
        sizes.append(len(data))
        svc.load_map_json(data, source=f"big{tag}")
        del data
        gc.collect()
        rss.append(_rss_mb())
    return {
        **_row(maps),
        "map_mb": round(sum(sizes) / len(sizes) / 2**20, 1),
        "rss_mb": [round(r) for r in rss],
        "growth_mb_from_second": round(rss[-1] - rss[2]) if maps >= 2 else 0,
    }


def probe_quaternion(svc: AnchorService) -> dict[str, Any]:
    wrong, cases, valid = 0, 0, 0
    for x, y, yaw, _ in POSES:
        want = svc.answer(track_query(odometry_msg("q", 1, x, y, yaw)))
        q = odometry_msg("q", 1, x, y, yaw).pose.pose.orientation
        base = (q.x, q.y, q.z, q.w)
        for scale in (1e-200, 1e-10, 1.0, 1e10, 1e200, 1e300):
            cases += 1
            got = svc.answer(
                track_query(
                    odometry_msg("q", 1, x, y, yaw, orientation=tuple(scale * v for v in base))
                )
            )
            if got.valid:
                valid += 1
                same = abs(math.remainder(got.pose[2] - yaw, 2 * math.pi)) < 1e-9
                if (
                    not same
                    or got.scene_type != want.scene_type
                    or not np.array_equal(got.anchor_ids, want.anchor_ids)
                ):
                    wrong += 1
    return {**_row(cases, wrong=wrong), "valid": valid}


def probe_track_ids(svc: AnchorService) -> dict[str, Any]:
    x, y, yaw, _ = POSES[0]
    bad = ["", " ", "\t", "   ", "a\nb", "\x00", "id\x1b[31m", "a" * 257, "a" * 2**20]
    good = ["138951", "a" * 256, "track/7", "Fußgänger-3"]
    wrong = 0
    for tid in bad:
        wrong += svc.answer(TrackQuery(tid, "map", 1, x, y, yaw)).valid
    for tid in good:
        wrong += not svc.answer(TrackQuery(tid, "map", 1, x, y, yaw)).valid
    return _row(len(bad) + len(good), wrong=wrong)


def probe_track_queue(svc: AnchorService, states: int, tracks: int) -> dict[str, Any]:
    try:
        from trajset_ros.serve.track_queue import LatestPerTrack
    except ImportError:
        return {"cases": 0, "note": "no per-track input queue in this checkout"}
    import threading

    queue: Any = LatestPerTrack(max_tracks=tracks)
    x, y, yaw, _ = POSES[0]
    answered: list[tuple[str, int]] = []
    done = threading.Event()

    def consume() -> None:
        while not (done.is_set() and len(queue) == 0):
            item = queue.get(timeout=0.05)
            if item is not None:
                answered.append((item[0], svc.answer(item[1]).stamp_ns))

    worker = threading.Thread(target=consume)
    worker.start()
    latest: dict[str, int] = {}
    for i in range(states):
        tid = f"t{i % tracks}"
        latest[tid] = i
        queue.put(tid, TrackQuery(tid, "map", i, x, y, yaw))
    done.set()
    worker.join()
    c = queue.counts
    lost = c.received - (c.taken + c.superseded + c.overflowed + c.waiting)
    # Wrong: a track whose latest state was not the last one answered (none is pushed out).
    last_answered = {}
    for tid, stamp in answered:
        last_answered[tid] = stamp
    stale = sum(1 for t, s in latest.items() if last_answered.get(t) != s)
    return {
        **_row(states, wrong=stale, lost=lost),
        "answered": c.taken,
        "superseded": c.superseded,
        "overflowed": c.overflowed,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fuzz", type=int, default=2000, help="map fuzz cases (issue: >= 10,000)")
    ap.add_argument("--maps", type=int, default=8, help="large maps loaded in a row")
    ap.add_argument("--copies", type=int, default=100, help="fixture lane copies per large map")
    ap.add_argument("--anchors", type=int, default=1000, help="anchors per served set")
    ap.add_argument("--hang-s", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    svc, vm = fixture_service(args.anchors)
    baseline = sum(svc.answer(TrackQuery("b", "map", 1, x, y, yaw)).valid for x, y, yaw, _ in POSES)
    figures: dict[str, Any] = {"baseline_valid_poses": f"{baseline}/{len(POSES)}"}
    figures["quaternion"] = probe_quaternion(svc)
    figures["track_ids"] = probe_track_ids(svc)
    figures["track_queue"] = probe_track_queue(svc, 10_000, 50)
    t0 = time.perf_counter()
    figures["map_fuzz"] = probe_map_fuzz(svc, vm, args.fuzz, args.seed, args.hang_s)
    figures["map_fuzz"]["seconds"] = round(time.perf_counter() - t0, 1)
    figures["map_memory"] = probe_map_memory(svc, vm, args.maps, args.copies)
    for name, row in figures.items():
        if isinstance(row, dict):
            cells = ", ".join(f"{k} {v}" for k, v in row.items())
            print(f"{name:12s} {cells}")
    print(f"baseline: {figures['baseline_valid_poses']} fixture poses answered valid")
    print_figures(figures)


if __name__ == "__main__":
    main()
