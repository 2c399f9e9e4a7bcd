"""``trajset evaluate --through-node``: the bags replayed into a live ``trajset_node``.

The node is started in this process as ``trajset demo`` starts it (its own rclpy context, a
multi-threaded executor, the manifest as the only parameter) and driven with
:class:`~trajset_ros.ros.client.NodeClient`: for each bag the map (``/av2/map``) is published
latched, then the bag's t=49 ``/av2/focal_track`` message is sent closed-loop (again, until the
answer's ``map_id`` is the bag's map). What comes back on ``~/output/anchors`` and
``~/output/anchor_ids`` is scored against ``/av2/focal_future`` and its ids are compared with
the in-process answer of the same scene.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.apps.bag_scenes import load_bag_inputs
from trajset_ros.evaluate.run import EvalResult
from trajset_ros.evaluate.scenes import SceneRef, SceneSkipError
from trajset_ros.ros.env import ensure_local_dds
from trajset_ros.sets.metrics import ade, fde

NODE_NAME: Final[str] = "trajset_evaluate_node"
ANSWER_TIMEOUT_S: Final[float] = 10.0
MAP_ATTEMPTS: Final[int] = 50
DIFFERENCES_SHOWN: Final[int] = 5


def compare_through_node(
    manifest: Path, result: EvalResult, refs: Sequence[SceneRef]
) -> dict[str, Any]:
    """Replay the scored bags into a live node; compare and score its answers.

    Args:
        manifest: the set folder's manifest.
        result: the in-process evaluation (records with ``anchor_ids``).
        refs: the scenes evaluated (bags).

    Returns:
        Counts (scenes sent, answered, ids equal, differing, unanswered), the node's mean
        minADE / minFDE of its kept anchors, and the first differences.
    """
    ensure_local_dds()
    # These import rclpy: only after the DDS environment is pinned (localhost, own domain).
    from trajset_ros.ros.anchor_msgs import anchors_from_msg
    from trajset_ros.ros.harness import in_process_node
    from trajset_ros.ros.topics import OUTPUT_ANCHORS, OUTPUT_IDS, OUTPUT_SCENE

    by_id = {r.scenario_id: r for r in result.records}
    todo = [ref for ref in refs if ref.scenario_id in by_id]
    out: dict[str, Any] = {"sent": 0, "answered": 0, "ids_equal": 0, "id_mismatches": 0}
    differences: list[dict[str, Any]] = []
    node_ade: list[float] = []
    node_fde: list[float] = []
    with in_process_node(
        manifest,
        NODE_NAME,
        "trajset_evaluate_client",
        (OUTPUT_SCENE, OUTPUT_ANCHORS, OUTPUT_IDS),
        depth=10,
    ) as session:
        node, client = session.node, session.client
        node.wait_warm(60.0)
        if not client.wait_connected(timeout=15.0):
            raise RuntimeError(f"/{NODE_NAME}: the node did not connect within 15 s")
        for ref in todo:
            record = by_id[ref.scenario_id]
            try:
                scene, odo, map_text = load_bag_inputs(ref)
            except SceneSkipError:
                continue
            out["sent"] += 1
            client.send_map(map_text)
            answer = None
            for _ in range(MAP_ATTEMPTS):
                before = (client.count(OUTPUT_ANCHORS), client.count(OUTPUT_IDS))
                if not client.request(odo, ANSWER_TIMEOUT_S):
                    break
                doc = client.scene(scene.track_id, scene.stamp_ns)
                if doc is not None and doc.get("map_id") == scene.vector_map.map_id:
                    answer = doc
                    if doc.get("valid"):
                        client.wait_count(OUTPUT_ANCHORS, before[0] + 1, ANSWER_TIMEOUT_S)
                        client.wait_count(OUTPUT_IDS, before[1] + 1, ANSWER_TIMEOUT_S)
                    break
                time.sleep(0.05)
            if answer is None or not answer.get("valid"):
                differences.append({"scenario_id": ref.scenario_id, "node": answer})
                continue
            out["answered"] += 1
            with client.lock:
                ids = np.asarray(client.got[OUTPUT_IDS][-1].data, dtype=np.int64)
                anchors = anchors_from_msg(client.got[OUTPUT_ANCHORS][-1])
            expected = record.anchor_ids.astype(np.int64) if record.anchor_ids is not None else None
            if expected is not None and np.array_equal(ids, expected):
                out["ids_equal"] += 1
            else:
                out["id_mismatches"] += 1
                if len(differences) < DIFFERENCES_SHOWN:
                    extra = np.setdiff1d(ids, expected) if expected is not None else ids
                    missing = np.setdiff1d(expected, ids) if expected is not None else ids[:0]
                    differences.append(
                        {
                            "scenario_id": ref.scenario_id,
                            "node_kept": int(ids.size),
                            "in_process_kept": None if expected is None else int(expected.size),
                            "only_node": extra[:10].tolist(),
                            "only_in_process": missing[:10].tolist(),
                        }
                    )
            if len(anchors):
                node_ade.append(float(ade(anchors, scene.future).min()))
                node_fde.append(float(fde(anchors, scene.future).min()))
    out["unanswered"] = out["sent"] - out["answered"]
    out["node_min_ade"] = float(np.mean(node_ade)) if node_ade else math.nan
    out["node_min_fde"] = float(np.mean(node_fde)) if node_fde else math.nan
    out["node_miss_2m"] = float(np.mean(np.asarray(node_fde) > 2.0)) if node_fde else math.nan
    out["differences"] = differences
    return out
