"""Where one answer's time goes, in process (no DDS): the stages of ``AnchorService.answer``.

Set-up: three 5,000-anchor sets (motion_profiles futures), the real fixture map, DAC on with the
shipped margin, track states cycling over the three poses (each answer reads another set, as in
``bench/node_latency.py``). Each stage is timed twice: back to back ("hot"), and after the
thread slept ``--idle-ms`` (a node between track states: its caches and core gone cold, which is
what the running node sees; see docs/node.md "Performance").

- ``classify``: Algorithm 1 on the cached lane graph;
- ``one_pass``: ``dac.prune.prune_place``, the DAC test writing the kept anchors' buffer;
- same-run baseline ``two_pass``: ``dac.prune.prune`` then ``dac.pose_kernel.place_kept`` of the
  kept ids (what the serving core did before the pass was fused; the buffers are equal);
- ``one_pass_cloud`` / ``two_pass_cloud``: the same with the cloud's points written too;
- ``answer``: the whole ``AnchorService.answer``.

Run: ``.venv/bin/python bench/answer_stages.py`` (``--repeats``, ``--kernel-threads``). The
last line printed is one JSON object with every figure (medians in ms).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from _figures import print_figures

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from node_bench_common import POSES, build_manifest, require_fixture_map

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.classify.scene_type import classify_scene
from trajset_ros.dac.pose_kernel import place_kept
from trajset_ros.dac.prune import prune, prune_place
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.settings import ServiceSettings


def timed(fn: Callable[[int], Any], repeats: int, idle_s: float) -> float:
    """Median ms of ``fn(i)`` over ``repeats`` calls, i cycling over the poses."""
    fn(0)
    out = []
    for n in range(repeats):
        if idle_s:
            time.sleep(idle_s)
        t0 = time.perf_counter()
        fn(n % len(POSES))
        out.append(time.perf_counter() - t0)
    return round(float(np.median(out)) * 1e3, 3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--anchors", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=600)
    ap.add_argument("--idle-ms", type=float, default=3.0)
    ap.add_argument("--kernel-threads", type=int, default=2, help="the node's default: 2")
    args = ap.parse_args()
    manifest = build_manifest(Path(tempfile.mkdtemp(prefix="trajset_stages_")), args.anchors)
    settings = ServiceSettings(kernel_threads=args.kernel_threads)
    svc = AnchorService.from_manifest(manifest, settings)
    svc.install_map(svc.build_map_state(VectorMap.from_file(require_fixture_map())))
    svc.warm_up()
    state = svc.map_state
    assert state is not None and state.area is not None
    area = state.area
    queries = [
        TrackQuery(f"t{i}", "map", 1, x, y, yaw, speed=5.0)
        for i, (x, y, yaw, _) in enumerate(POSES)
    ]
    keys = [svc.scheme.serve_key(svc.answer(q).scene_type, 5.0) for q in queries]
    local = [svc.sets[k].trajectories for k in keys]
    arcs = [svc.arcs[k] for k in keys]
    reach = [svc.reach[k] for k in keys]
    rule, pool, parts = settings.prune_rule, svc.pool, settings.kernel_threads

    def one_pass(i: int, cloud: bool = False) -> Any:
        x, y, yaw, _ = POSES[i]
        return prune_place(
            area, local[i], x, y, yaw, arcs[i], rule, reach[i], cloud=cloud, pool=pool, parts=parts
        )

    def two_pass(i: int, cloud: bool = False) -> Any:
        x, y, yaw, _ = POSES[i]
        pruned = prune(area, local[i], x, y, yaw, arcs[i], rule, reach[i], pool=pool, parts=parts)
        return place_kept(
            local[i], pruned.ids, (x, y, yaw), True, cloud=cloud, pool=pool, parts=parts
        )

    for i in range(len(POSES)):  # the two paths give the same buffers
        a, b = one_pass(i, True)[1], two_pass(i, True)
        assert a.ids.tolist() == b.ids.tolist() and a.xy == b.xy and a.cloud == b.cloud

    def classify(i: int) -> Any:
        x, y, yaw, _ = POSES[i]
        return classify_scene(
            state.lane_graph, np.array([x, y]), yaw, settings.classifier, speed=5.0
        )

    stages: dict[str, Callable[[int], Any]] = {
        "classify": classify,
        "one_pass": one_pass,
        "two_pass": two_pass,
        "one_pass_cloud": lambda i: one_pass(i, True),
        "two_pass_cloud": lambda i: two_pass(i, True),
        "answer": lambda i: svc.answer(queries[i]),
    }
    figures: dict[str, Any] = {
        "anchors_per_set": args.anchors,
        "kernel_threads": args.kernel_threads,
        "idle_ms": args.idle_ms,
        "kept_per_pose": {p[3]: int(one_pass(i)[0].ids.size) for i, p in enumerate(POSES)},
    }
    for mode, idle in (("hot", 0.0), ("after_idle", args.idle_ms / 1e3)):
        figures[mode] = {name: timed(fn, args.repeats, idle) for name, fn in stages.items()}
        print(f"{mode}: {figures[mode]}")
    for mode in ("hot", "after_idle"):
        f = figures[mode]
        figures[f"{mode}_one_pass_vs_two_pass"] = round(f["one_pass"] / f["two_pass"], 2)
        figures[f"{mode}_cloud_one_pass_vs_two_pass"] = round(
            f["one_pass_cloud"] / f["two_pass_cloud"], 2
        )
    svc.close()
    print_figures(figures)


if __name__ == "__main__":
    main()
