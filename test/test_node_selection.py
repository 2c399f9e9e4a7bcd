"""The node's compact output, the latched sets, dac_mode, losses and diagnostics (issue 24)."""

from __future__ import annotations

import importlib.util
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import REPO_ROOT, RosHarness
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message
from support.fixture_map import FOCAL_XY, FOCAL_YAW, STRAIGHT_XY, STRAIGHT_YAW
from support.sets import write_fixture_sets, write_state_fixture_sets
from trajset_msgs.msg import AnchorSelection, AnchorSet, ServedSets

from trajset_ros.dac.modes import DAC_MODES
from trajset_ros.ros.client import NodeClient, node_command, stop_process, wait_until
from trajset_ros.ros.node import TrajsetNode
from trajset_ros.ros.qos import SETS_QOS
from trajset_ros.ros.selection_msgs import (
    SCENE_TYPE_IDS,
    STEP_PERIOD_NS,
    anchor_selection_msg,
)
from trajset_ros.ros.topics import (
    INPUT_TRACK,
    OUTPUT_ANCHOR_SET,
    OUTPUT_SCENE,
    OUTPUT_SELECTION,
    absolute,
    output_topic,
)
from trajset_ros.ros.track_msgs import odometry_msg, track_query
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.sets.artifacts import load_manifest
from trajset_ros.sets.clusters import ClusterScheme

SPEED = 1.85


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_fixture_sets(tmp_path_factory.mktemp("selection_sets"))


def start_node(
    ros: RosHarness, manifest: Path, outputs: tuple[str, ...], **params: Any
) -> tuple[TrajsetNode, NodeClient]:
    """A TrajsetNode (parameter overrides, diagnostics at 5 Hz) and a client of ``outputs``."""
    overrides = [Parameter("manifest_path", value=str(manifest))]
    overrides += [Parameter(k, value=v) for k, v in {"diagnostics_period_s": 0.2, **params}.items()]
    node = TrajsetNode(context=ros.context, parameter_overrides=overrides)
    ros.add(node)
    client = NodeClient(ros.node("selection_client"), outputs=outputs, diagnostics=True)
    assert client.wait_connected()
    return node, client


def _with_map(ros: RosHarness, node: TrajsetNode, client: NodeClient, map_path: Path) -> None:
    client.send_map(map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 20.0)


def test_selection_and_anchor_set_agree_and_carry_the_services_dac_mode(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = start_node(ros, manifest, (OUTPUT_SELECTION, OUTPUT_ANCHOR_SET, OUTPUT_SCENE))
    _with_map(ros, node, client, fixture_map_path)
    poses = [(FOCAL_XY, FOCAL_YAW), (STRAIGHT_XY, STRAIGHT_YAW)]
    for i, (xy, yaw) in enumerate(poses):
        client.send_track(f"t{i}", 100 + i, *xy, yaw, vx=SPEED)
    client.wait_scenes(2)
    assert ros.wait_for(lambda: client.count(OUTPUT_SELECTION) == 2 == client.count("anchor_set"))
    # the serving core's answers to the same states, in process (same settings, same map)
    for sel, aset, (xy, yaw) in zip(
        client.got[OUTPUT_SELECTION], client.got[OUTPUT_ANCHOR_SET], poses, strict=True
    ):
        query = track_query(odometry_msg(sel.track_id, 0, *xy, yaw, vx=SPEED))
        expected = node.service.answer(query)
        assert expected.dac_mode and aset.dac_mode == sel.dac_mode == expected.dac_mode
        assert sel.valid and aset.valid and sel.reason == aset.reason == ""
        assert sel.header.stamp == aset.header.stamp and sel.header.frame_id == "map"
        assert list(sel.anchor_ids) == list(aset.anchor_ids) == expected.anchor_ids.tolist()
        assert sel.set_name == aset.set_name and sel.scene_type == aset.scene_type
        assert sel.scene_type_id == aset.scene_type_id == SCENE_TYPE_IDS[sel.scene_type]
        assert (sel.pose.x, sel.pose.y, sel.pose.theta) == expected.pose
        assert aset.xy_unit == AnchorSet.XY_UNIT == "m"
        step = aset.step_period.sec * 1_000_000_000 + aset.step_period.nanosec
        assert step == STEP_PERIOD_NS == 100_000_000 and aset.num_steps == 60
    scenes = client.scenes()
    assert [s["dac_mode"] for s in scenes] == [s.dac_mode for s in client.got[OUTPUT_SELECTION]]
    diag = client.diagnostic_values()
    modes = {k: int(v) for k, v in diag.items() if k.startswith("dac_mode.")}
    assert sum(modes.values()) == 2 == int(diag["answered"])
    assert set(modes) == {f"dac_mode.{m}" for m in DAC_MODES}


def test_a_rejected_state_gets_an_invalid_selection_with_its_reason(
    ros: RosHarness, manifest: Path
) -> None:
    _, client = start_node(ros, manifest, (OUTPUT_SELECTION,))
    client.send_track("t", 5, *FOCAL_XY, FOCAL_YAW)  # no map yet
    assert ros.wait_for(lambda: client.count(OUTPUT_SELECTION) == 1)
    (sel,) = client.got[OUTPUT_SELECTION]
    assert not sel.valid and sel.reason == "no_map" and len(sel.anchor_ids) == 0
    assert sel.dac_mode == "" and sel.set_sha256 == "" and sel.k_total == 0
    assert client.count(OUTPUT_ANCHOR_SET) == 0  # not subscribed: not built


def test_latched_sets_list_every_served_set_and_rebuild_the_anchor_set(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = start_node(ros, manifest, (OUTPUT_SELECTION, OUTPUT_ANCHOR_SET))
    _with_map(ros, node, client, fixture_map_path)
    late: list[ServedSets] = []  # a subscriber joining after the node published them
    ros.node("late_sets").create_subscription(
        ServedSets, absolute("/trajset_node", output_topic("sets")), late.append, SETS_QOS
    )
    assert ros.wait_for(lambda: len(late) == 1, 10.0)
    served = load_manifest(manifest).load_served()
    listed = {s.name: s for s in late[0].sets}
    assert set(listed) == {s.name for s in served.values()}
    for key, s in served.items():
        entry = listed[s.name]
        assert key in entry.serve_keys and entry.sha256 == s.metadata["sha256"]
        xy = np.asarray(entry.xy, dtype=np.float32).reshape(entry.k, entry.num_steps, 2)
        assert xy.tobytes() == np.ascontiguousarray(s.trajectories).tobytes()
    client.send_track("t", 9, *FOCAL_XY, FOCAL_YAW, vx=SPEED)
    assert ros.wait_for(lambda: client.count(OUTPUT_ANCHOR_SET) == 1)
    sel, aset = client.got[OUTPUT_SELECTION][-1], client.got[OUTPUT_ANCHOR_SET][-1]
    assert sel.set_sha256 == listed[sel.set_name].sha256 and len(sel.anchor_ids) > 0
    # the example consumer's rebuild (examples/anchor_selection_consumer.py), bit for bit
    rebuilt = _example().placed_anchors(sel, _example().sets_by_name(late[0]))
    assert rebuilt.dtype == np.float32 and rebuilt.tobytes() == aset.xy.tobytes()


def _example() -> Any:
    spec = importlib.util.spec_from_file_location(
        "anchor_selection_consumer", REPO_ROOT / "examples" / "anchor_selection_consumer.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_selection_message_at_k5000_is_at_most_20_kb(
    tmp_path: Path, fixture_map_path: Path
) -> None:
    from trajset_ros.serve.settings import ServiceSettings

    big = write_fixture_sets(tmp_path / "big", 5000, label="big")
    svc = AnchorService.from_manifest(big, ServiceSettings(dac_enabled=False))
    svc.load_map_json(fixture_map_path.read_text())
    result = svc.answer(track_query(odometry_msg("138951", 1, *FOCAL_XY, FOCAL_YAW, vx=SPEED)))
    assert result.k_kept == result.k_total == 5000  # the worst case: every anchor kept
    header = AnchorSelection().header
    header.frame_id = "map"
    msg = anchor_selection_msg(result, header, {})
    size = len(serialize_message(msg))
    assert size <= 20 * 1024, size
    svc.close()


def test_a_burst_of_601_best_effort_states_is_counted_in_full(
    ros: RosHarness, manifest: Path, fixture_map_path: Path, tmp_path: Path
) -> None:
    """The node in its own process; 601 states as fast as one publisher sends them."""
    log = tmp_path / "node.log"
    with log.open("w") as err:
        proc = subprocess.Popen(
            node_command(f"manifest_path:={manifest}", "diagnostics_period_s:=0.2"),
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
    try:
        client = NodeClient(ros.node("burst_client"), outputs=(), diagnostics=True)
        burst = ros.node("burst_publisher").create_publisher(
            type(odometry_msg("t", 0, 0.0, 0.0, 0.0)),
            absolute("/trajset_node", INPUT_TRACK),
            qos_profile_sensor_data,
        )
        assert client.wait_connected(60.0), log.read_text()[-2000:]
        assert wait_until(lambda: burst.get_subscription_count() > 0, 30.0)
        client.send_map(fixture_map_path.read_text())
        loaded = lambda: client.diagnostic_values(10.0)["map_loaded"] == "true"  # noqa: E731
        assert wait_until(loaded, 60.0, poll=0.2)
        for i in range(601):
            burst.publish(odometry_msg(f"t{i % 7}", i + 1, *FOCAL_XY, FOCAL_YAW, vx=SPEED))

        def counted() -> int:
            d = client.diagnostic_values()
            keys = ("answered", "rejected", "dropped.superseded", "dropped.overflow", "lost")
            return sum(int(d[k]) for k in keys)

        keys = ("answered", "rejected", "dropped.superseded", "dropped.overflow", "lost")
        ok = wait_until(lambda: counted() == 601, 20.0, poll=0.3)
        assert ok, {k: v for k, v in client.diagnostic_values().items() if k in keys}
        time.sleep(0.5)
        assert counted() == 601
    finally:
        stop_process(proc)


def test_diagnostics_list_every_served_set_and_warn_after_a_refused_map(
    ros: RosHarness, tmp_path: Path, fixture_map_path: Path
) -> None:
    state = write_state_fixture_sets(tmp_path / "state", ClusterScheme(), k=100)
    node, client = start_node(ros, state, (OUTPUT_SELECTION,))
    diag = client.diagnostic_values()
    listed = {k.removeprefix("set."): v for k, v in diag.items() if k.startswith("set.")}
    assert set(listed) == set(node.service.sets) and len(listed) > 3  # speed clusters too
    status = lambda: client.got["diag"][-1].status[0]  # noqa: E731
    client.send_map("{not json")  # refused, no map in force: ERROR
    assert ros.wait_for(lambda: node.counters.last_map_rejected == "malformed_json", 10.0)
    client.diagnostic_values()
    assert status().level == status().ERROR and "malformed_json" in status().message
    _with_map(ros, node, client, fixture_map_path)
    client.diagnostic_values()
    assert status().level == status().OK
    client.send_map("[]")  # refused, the fixture map kept: WARN
    assert ros.wait_for(lambda: node.counters.last_map_rejected is not None, 10.0)
    client.diagnostic_values()
    assert status().level == status().WARN and "answering on map" in status().message


@pytest.mark.parametrize("params", [{}, {"dac.margin_m": 0.0, "dac.min_kept": 4000}])
def test_the_ids_only_answer_keeps_the_same_anchors(
    manifest: Path, fixture_map_path: Path, params: dict[str, Any]
) -> None:
    """``answer(xy=False)`` (the selection alone) runs the same rule: the same ids, no xy."""
    from trajset_ros.serve.settings import ServiceSettings

    settings = ServiceSettings(
        dac_margin_m=params.get("dac.margin_m", 2.0), dac_min_kept=params.get("dac.min_kept", 100)
    )
    svc = AnchorService.from_manifest(manifest, settings)
    svc.load_map_json(fixture_map_path.read_text())
    modes = set()
    for xy, yaw in ((FOCAL_XY, FOCAL_YAW), (STRAIGHT_XY, STRAIGHT_YAW)):
        query = track_query(odometry_msg("t", 1, *xy, yaw, vx=SPEED))
        full, ids_only = svc.answer(query), svc.answer(query, xy=False)
        assert ids_only.anchor_ids.tolist() == full.anchor_ids.tolist() and len(ids_only.xy) == 0
        assert (ids_only.dac, ids_only.dac_mode) == (full.dac, full.dac_mode)
        modes.add(full.dac_mode)
    assert modes == ({"fallback"} if params else {"margin"})
    svc.close()
