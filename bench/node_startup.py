"""trajset_node start-up to ready (sets loaded): a three-set manifest and an n-cluster one.

Two manifests of 5,000-anchor sets, in the same run: the two-cluster (``paper``) one of
three sets (the baseline) and a ``state`` one of one set per cluster of the default scheme
(scene type x speed bin: 13 sets, every one loaded and verified at start-up).

- in process: ``TrajsetNode(...)`` construction -> ready (parameters validated, manifest and
  sets loaded and verified, publishers and subscriptions made); and -> warm (the compiled
  numba kernels loaded in the background, which the first map waits for);
- as a process: ``python -m trajset_ros.node`` spawned -> its "ready" log line, beside the
  floor: a process that imports rclpy and makes an empty node (same-run baseline).

Run: ``.venv/bin/python bench/node_startup.py`` (``--runs``, ``--anchors``). Last line: JSON.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _figures import print_figures

sys.path.insert(0, str(Path(__file__).resolve().parent))

from trajset_ros.ros.env import ensure_local_dds

ensure_local_dds()

from node_bench_common import build_manifest, percentiles_ms  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from trajset_ros.ros.client import node_command  # noqa: E402
from trajset_ros.ros.harness import RosContext  # noqa: E402
from trajset_ros.ros.node import TrajsetNode  # noqa: E402
from trajset_ros.sets.clusters import ClusterScheme  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.sets import write_state_fixture_sets  # noqa: E402

FLOOR_CODE = """
import time, sys
t0 = time.perf_counter()
from trajset_ros.ros.env import ensure_local_dds
ensure_local_dds()
import rclpy
rclpy.init()
n = rclpy.create_node("startup_floor")
n.get_logger().info("ready")
sys.stdout.flush()
time.sleep(30)
"""


def time_process(cmd: list[str], marker: str, timeout: float = 60.0) -> float:
    """Seconds from spawning ``cmd`` to a log line containing ``marker``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ)
    )
    try:
        assert proc.stdout is not None
        while True:
            line = proc.stdout.readline()
            if not line:
                raise RuntimeError(f"process ended before '{marker}': {cmd}")
            if marker in line:
                return time.perf_counter() - t0
            if time.perf_counter() - t0 > timeout:
                raise RuntimeError(f"no '{marker}' within {timeout} s")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def in_process(manifest: Path, runs: int) -> tuple[list[float], list[float]]:
    """Seconds of ``TrajsetNode`` construction -> ready, and -> kernels warm, per run."""
    ready, warm = [], []
    for i in range(runs):
        with RosContext() as ros:  # the node is not spun: construction alone is timed
            t0 = time.perf_counter()
            node = TrajsetNode(
                f"trajset_node_{i}",
                context=ros.context,
                parameter_overrides=[Parameter("manifest_path", value=str(manifest))],
            )
            ready.append(time.perf_counter() - t0)
            node.wait_warm()
            warm.append(node.warm_seconds or 0.0)
            node.destroy_node()
    return ready, warm


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--anchors", type=int, default=5000)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="trajset_startup_"))
    manifest = build_manifest(tmp / "paper", args.anchors)
    state = write_state_fixture_sets(tmp / "state", ClusterScheme(), args.anchors)
    figures: dict[str, object] = {"anchors_per_set": args.anchors, "sets": 3}
    ready: list[float] = []
    for prefix, path in (("", manifest), ("state_", state)):
        ready, warm = in_process(path, args.runs)
        figures[f"{prefix}in_process_ready_ms"] = percentiles_ms(ready)
        figures[f"{prefix}in_process_warm_ms"] = percentiles_ms(warm)
        figures[f"{prefix}first_construction_ready_ms"] = round(ready[0] * 1e3, 1)
        what = "state manifest" if prefix else "three-set manifest"
        print(f"{what}, in process, construction -> ready (ms): {percentiles_ms(ready)}")
        print(f"{what}, in process, construction -> kernels warm (ms): {percentiles_ms(warm)}")
    figures["state_sets"] = len(ClusterScheme().clusters)
    proc_runs = max(1, min(3, args.runs))
    for prefix, path in (("", manifest), ("state_", state)):
        node_cmd = node_command(f"manifest_path:={path}")
        node_proc = [time_process(node_cmd, "ready in") for _ in range(proc_runs)]
        figures[f"{prefix}process_spawn_to_ready_ms"] = percentiles_ms(node_proc)
        print(f"{prefix or 'three-set '}process spawn -> ready (ms): {percentiles_ms(node_proc)}")
    floor = [time_process([sys.executable, "-c", FLOOR_CODE], "ready") for _ in range(proc_runs)]
    figures["floor_process_rclpy_node_ms"] = percentiles_ms(floor)
    print(f"floor: spawn -> rclpy node up (ms): {figures['floor_process_rclpy_node_ms']}")
    figures["target_ready_le_1s"] = bool(max(ready) <= 1.0)  # the state manifest's
    figures["note"] = "2 shared cores, other jobs running: noisy"
    print_figures(figures)


if __name__ == "__main__":
    main()
