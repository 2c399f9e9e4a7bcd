"""The stall probe: answers keep flowing from the old map while a huge map is refused or built.

Set-up: the service (no ROS) with the real fixture map installed and three served sets;
the answering thread answers the fixture poses in a loop. While it does, map messages are
submitted to the background builder (``serve.map_builder.MapBuilder``):

1. ``refused``: the fixture's lanes with a ``--side-m`` (2 km) drivable square: its raster
   is beyond ``MAX_MAP_RASTER_BYTES``, so it must be refused at once, the old map answering;
2. ``built``: the same lanes with the largest square within the bound (``--built-side-m``),
   built in the background and installed while the old map answers;
3. ``superseded``: three distinct maps submitted in a row: only the last is installed;
4. ``star`` and ``squares`` (issue 27): a 2,000-spike star in an 880 m box and 500
   overlapping 800 m squares, which pass the raster bound: refused by the map cost bound
   (or, on a checkout without it, built while the old map answers). ``--skip-costly`` leaves
   them out; ``--only-costly`` runs the baseline and these two alone.

Figures per phase: answers, answer latency p50/p99/max and the longest gap between two
answers (the stall), peak memory over the process's resident size before the phase (sampled
every 5 ms), the process's peak resident size so far (``ru_maxrss``) and the build outcome.
Same-run baseline: the same loop with no map submitted. On a checkout without the builder
(``--sync`` or no ``serve.map_builder``), a plain thread runs ``load_map_json`` (what the
node's map callback group did). Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import resource
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from _figures import print_figures

from trajset_ros.ros.env import ensure_local_dds

ensure_local_dds()

import numpy as np  # noqa: E402

from trajset_ros.core.summary import latency_summary_ms  # noqa: E402
from trajset_ros.serve.anchor_service import AnchorService  # noqa: E402
from trajset_ros.serve.causes import MapRejectedError  # noqa: E402
from trajset_ros.serve.query import TrackQuery  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from serve_probes import _hostile_maps, _rss_mb, fixture_service  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.fixture_map import POSES  # noqa: E402


def _own_hostile_maps() -> Any:
    """``testing/hostile_maps.py`` of this bench's checkout (a before-checkout lacks the star)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "test/support/hostile_maps.py"
    spec = importlib.util.spec_from_file_location("own_hostile_maps", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class Sampler:
    """Peak resident memory (MiB) on a background thread, every ``period_s``."""

    def __init__(self, period_s: float = 0.005) -> None:
        self.peak = _rss_mb()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period_s,), daemon=True)
        self._thread.start()

    def _run(self, period_s: float) -> None:
        while not self._stop.wait(period_s):
            self.peak = max(self.peak, _rss_mb())

    def stop(self) -> float:
        self._stop.set()
        self._thread.join()
        return max(self.peak, _rss_mb())


def answer_while(svc: AnchorService, busy: Callable[[], bool], min_s: float) -> dict[str, Any]:
    """Answer the fixture poses until ``busy()`` is False (and ``min_s`` passed)."""
    lat: list[float] = []
    ends: list[float] = []
    maps: set[str | None] = set()
    invalid = 0
    t_start = time.perf_counter()
    i = 0
    while busy() or time.perf_counter() - t_start < min_s:
        x, y, yaw, _ = POSES[i % len(POSES)]
        t0 = time.perf_counter()
        r = svc.answer(TrackQuery(f"t{i % 10}", "map", i + 1, x, y, yaw))
        t1 = time.perf_counter()
        lat.append(t1 - t0)
        ends.append(t1)
        maps.add(r.map_id)
        invalid += not r.valid
        i += 1
    summary = latency_summary_ms(lat)
    gaps = np.diff(np.asarray([t_start, *ends])) * 1e3
    return {
        "answers": len(lat),
        "invalid": invalid,
        "seconds": round(time.perf_counter() - t_start, 3),
        "p50_ms": round(summary["p50"], 3),
        "p99_ms": round(summary["p99"], 3),
        "max_ms": round(summary["max"], 3),
        "max_gap_ms": round(float(gaps.max()), 3),
        "maps_answered": len(maps),
    }


def run_phase(svc: AnchorService, datas: list[bytes], sync: bool, min_s: float) -> dict[str, Any]:
    """Submit ``datas`` (in a row) and answer until the builder is idle."""
    before = _rss_mb()
    sampler = Sampler()
    outcome: dict[str, Any] = {}
    if not sync:
        from trajset_ros.serve.map_builder import MapBuilder

        builder = MapBuilder(svc)
        t0 = time.perf_counter()
        for d in datas:
            builder.submit(d, source="bench")
        figures = answer_while(svc, lambda: builder.busy, min_s)
        builder.close()
        outs = builder.poll()
        c = builder.counts
        outcome = {
            "installed": c.installed,
            "superseded": c.superseded,
            "rejected": {k: v for k, v in c.rejected.items() if v},
            "last_seconds": round(outs[-1].seconds, 3) if outs else None,
            "refusal": str(outs[-1].error)[-160:] if outs and outs[-1].error else None,
        }
    else:
        errors: list[str] = []

        def load() -> None:
            for d in datas:
                try:
                    svc.load_map_json(d, source="bench")
                except (MapRejectedError, Exception) as exc:
                    errors.append(f"{type(exc).__name__}: {str(exc)[-120:]}")

        t0 = time.perf_counter()
        th = threading.Thread(target=load)
        th.start()
        figures = answer_while(svc, th.is_alive, min_s)
        th.join()
        outcome = {"errors": errors, "last_seconds": round(time.perf_counter() - t0, 3)}
    peak = sampler.stop()
    return {
        **figures,
        **outcome,
        "rss_before_mb": round(before),
        "peak_over_before_mb": round(peak - before),
        # The kernel's record: a GIL-holding build also stalls the sampler thread.
        "process_peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side-m", type=float, default=2000.0, help="side of the refused square")
    ap.add_argument("--built-side-m", type=float, default=900.0, help="side of the built square")
    ap.add_argument("--anchors", type=int, default=2000, help="anchors per served set")
    ap.add_argument("--baseline-s", type=float, default=3.0)
    ap.add_argument("--sync", action="store_true", help="a thread running load_map_json")
    ap.add_argument("--skip-built", action="store_true")
    ap.add_argument("--skip-costly", action="store_true", help="leave out star and squares")
    ap.add_argument("--only-costly", action="store_true", help="baseline, star, squares only")
    args = ap.parse_args()
    sync = args.sync
    try:
        from trajset_ros.serve import map_builder  # noqa: F401
    except ImportError:
        sync = True
    hm = _hostile_maps()
    svc, vm = fixture_service(args.anchors)
    answer_while(svc, lambda: False, 0.5)  # warm
    figures: dict[str, Any] = {"mode": "thread+load_map_json" if sync else "MapBuilder"}
    try:
        from trajset_ros.serve.map_state import MAX_MAP_RASTER_BYTES

        figures["bound_mb"] = MAX_MAP_RASTER_BYTES / 2**20
    except ImportError:
        figures["bound_mb"] = None
    figures["baseline"] = answer_while(svc, lambda: False, args.baseline_s)
    if not args.only_costly:
        figures["refused"] = run_phase(svc, [hm.square_map_json(vm, args.side_m)], sync, 0.5)
        if not args.skip_built:
            side = args.built_side_m
            figures["built"] = run_phase(svc, [hm.square_map_json(vm, side)], sync, 0.5)
        many = [hm.square_map_json(vm, 300.0 + 10 * k) for k in range(3)]
        figures["superseded"] = run_phase(svc, many, sync, 0.5)
    if not args.skip_costly:
        own = _own_hostile_maps()  # this checkout's generators, whatever the path holds
        figures["star"] = run_phase(svc, [own.star_map_json(vm)], sync, 0.5)
        figures["squares"] = run_phase(svc, [own.overlapping_squares_map_json(vm)], sync, 0.5)
    for name in ("baseline", "refused", "built", "superseded", "star", "squares"):
        if name in figures:
            print(f"{name:10s} " + ", ".join(f"{k} {v}" for k, v in figures[name].items()))
    print_figures(figures)


if __name__ == "__main__":
    main()
