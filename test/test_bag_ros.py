"""Bags through live rclpy topics: play with recorded QoS (latched map), record, read back."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import pytest
from conftest import RosHarness
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from std_msgs.msg import String

from trajset_ros.bag.errors import BagError
from trajset_ros.bag.reader import open_bag
from trajset_ros.bag.scene_topics import TOPIC_AGENTS, TOPIC_FOCAL, TOPIC_MAP
from trajset_ros.ros.bag.convert import collect_scenarios, convert_scene
from trajset_ros.ros.bag.play import BagPlayer
from trajset_ros.ros.bag.record import BagRecorder

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope="module")
def scene_bag(fixture_scenario_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return convert_scene(
        collect_scenarios([fixture_scenario_dir])[0], tmp_path_factory.mktemp("rosbags")
    )


def test_play_publishes_every_message_and_latches_the_map(
    ros: RosHarness, scene_bag: Path, fixture_map_path: Path
) -> None:
    sub_node = ros.node("bag_test_sub")
    got: list[Odometry] = []
    sub_node.create_subscription(Odometry, "/replay/focal", got.append, RELIABLE)
    player = BagPlayer(
        ros.node("bag_test_player"),
        [scene_bag],
        rate=0.0,
        topics=[TOPIC_MAP, TOPIC_FOCAL],
        remap={TOPIC_FOCAL: "/replay/focal"},
        wait_for_subscribers=0.0,
    )
    assert set(player.publishers) == {TOPIC_MAP, "/replay/focal"}
    assert player.publishers[TOPIC_MAP].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert ros.wait_for(lambda: player.publishers["/replay/focal"].get_subscription_count() > 0)
    stats = player.play()
    assert stats.published == {TOPIC_MAP: 1, "/replay/focal": 50}
    assert ros.wait_for(lambda: len(got) == 50, timeout=5.0)
    assert [o.child_frame_id for o in got] == ["138951"] * 50
    # A subscriber that joins after the replay still gets the map (transient local).
    maps: list[String] = []
    late = ros.node("bag_test_late")
    late.create_subscription(String, TOPIC_MAP, maps.append, LATCHED)
    assert ros.wait_for(lambda: len(maps) == 1, timeout=5.0)
    assert maps[0].data == fixture_map_path.read_text(encoding="utf-8")


def test_play_paces_by_rate(ros: RosHarness, scene_bag: Path) -> None:
    player = BagPlayer(ros.node("bag_test_rate"), [scene_bag], rate=10.0, topics=[TOPIC_FOCAL])
    stats = player.play()
    # 4.9 s of bag at 10x: at least 0.49 s of wall time.
    assert stats.published[TOPIC_FOCAL] == 50
    assert stats.wall_s >= 0.45
    assert stats.bag_s == pytest.approx(4.9, abs=1e-6)


def test_play_refuses_missing_topic(ros: RosHarness, scene_bag: Path) -> None:
    with pytest.raises(BagError, match="no topic '/nope'"):
        BagPlayer(ros.node("bag_test_bad"), [scene_bag], topics=["/nope"])


def test_record_live_topics_reads_back_equal(
    ros: RosHarness, scene_bag: Path, tmp_path: Path
) -> None:
    play_node = ros.node("bag_test_src")
    player = BagPlayer(
        play_node, [scene_bag], rate=0.0, topics=[TOPIC_MAP, TOPIC_FOCAL, TOPIC_AGENTS]
    )
    rec_node = ros.node("bag_test_rec")
    out = tmp_path / "rec.mcap"
    recorder = BagRecorder(rec_node, [TOPIC_MAP, TOPIC_FOCAL, TOPIC_AGENTS], out)
    assert recorder.wait_for_topics(5.0), recorder.missing
    assert ros.wait_for(
        lambda: all(p.get_subscription_count() > 0 for p in player.publishers.values())
    )
    player.play()
    want = {TOPIC_MAP: 1, TOPIC_FOCAL: 50, TOPIC_AGENTS: 50}
    assert ros.wait_for(lambda: recorder.counts == want, timeout=10.0), recorder.counts
    assert not out.exists()  # only the temporary file exists until stop()
    assert recorder.stop() == out

    source = open_bag(scene_bag)
    original: dict[str, list[bytes]] = {}
    for topic, _, data in source.messages(list(want)):
        original.setdefault(topic, []).append(data)
    recorded: dict[str, list[bytes]] = {}
    with AnyReader([out]) as reader:
        conns = {c.topic: c for c in reader.connections}
        for conn, _, raw in reader.messages():
            msg: Any = reader.deserialize(raw, conn.msgtype)
            assert msg is not None
            recorded.setdefault(conn.topic, []).append(bytes(raw))
    assert recorded == original  # byte-identical CDR, in order
    assert conns[TOPIC_MAP].ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
    assert conns[TOPIC_FOCAL].ext.offered_qos_profiles[0].durability == QosDurability.VOLATILE
    assert open_bag(out).message_count == 101


def test_recorder_abort_leaves_no_file(ros: RosHarness, tmp_path: Path) -> None:
    node = ros.node("bag_test_abort")
    recorder = BagRecorder(node, ["/never_published"], tmp_path / "x.mcap")
    assert recorder.missing == ["/never_published"]
    recorder.abort()
    assert list(tmp_path.iterdir()) == []


def test_loop_until_stopped(ros: RosHarness, scene_bag: Path) -> None:
    player = BagPlayer(
        ros.node("bag_test_loop"), [scene_bag], rate=0.0, loop=True, topics=[TOPIC_FOCAL]
    )
    timer = threading.Timer(0.3, player.stop)
    timer.start()
    stats = player.play()
    timer.join()
    assert stats.published[TOPIC_FOCAL] > 50


def test_cli_play_into_cli_record(scene_bag: Path, tmp_path: Path) -> None:
    """``trajset bag record`` and ``trajset bag play`` as processes on this test's domain."""
    import json
    import os
    import subprocess
    import sys

    out = tmp_path / "cli.mcap"
    trajset = [sys.executable, "-m", "trajset_ros.cli"]
    env = dict(os.environ)
    limits = ["--max-messages", "51", "--duration", "30"]
    play_args = ["--rate", "0", "--topics", TOPIC_MAP, TOPIC_FOCAL, "--wait-for-subscribers", "20"]
    rec = subprocess.Popen(
        [*trajset, "bag", "record", TOPIC_MAP, TOPIC_FOCAL, "--out", str(out), *limits],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        play = subprocess.run(
            [*trajset, "bag", "play", str(scene_bag), *play_args],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert play.returncode == 0, play.stderr
        assert json.loads(play.stdout.strip().splitlines()[-1])["published"] == {
            TOPIC_MAP: 1,
            TOPIC_FOCAL: 50,
        }
        stdout, stderr = rec.communicate(timeout=40)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, stderr
    assert json.loads(stdout.strip().splitlines()[-1])["counts"] == {TOPIC_MAP: 1, TOPIC_FOCAL: 50}
    with AnyReader([out]) as reader:
        n = sum(1 for conn, _, raw in reader.messages() if reader.deserialize(raw, conn.msgtype))
    assert n == 51


def test_play_clock_publishes_bag_time(ros: RosHarness, scene_bag: Path) -> None:
    """``--clock``: /clock follows the bag's time, so a use_sim_time node stamps with it."""
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    clocks: list[int] = []
    sub = ros.node("bag_test_clock_sub")
    sub.create_subscription(
        Clock,
        "/clock",
        lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        qos_profile_sensor_data,
    )
    player = BagPlayer(
        ros.node("bag_test_clock"), [scene_bag], rate=10.0, topics=[TOPIC_FOCAL], clock_hz=1000.0
    )
    assert ros.wait_for(
        lambda: player._clock is not None and player._clock.get_subscription_count() > 0
    )
    player.play()
    bag = open_bag(scene_bag, verify=False)
    assert ros.wait_for(lambda: len(clocks) >= 50, timeout=5.0)
    assert all(bag.start_ns <= t <= bag.end_ns for t in clocks)
    focal_times = [t for _, t, _ in bag.messages([TOPIC_FOCAL])]
    assert ros.wait_for(lambda: max(clocks) == focal_times[-1], timeout=5.0)  # reached the end
    assert len(set(clocks)) > len(focal_times)  # every message's time, and ticks in between


def test_play_starts_without_reading_the_whole_bag(
    ros: RosHarness, scene_bag: Path, tmp_path: Path
) -> None:
    """A damaged chunk: play reads only the summary before starting; --verify reads it all."""
    from mcap.reader import make_reader

    data = bytearray(scene_bag.read_bytes())
    with scene_bag.open("rb") as fh:
        chunk = make_reader(fh).get_summary().chunk_indexes[-1]
    data[chunk.chunk_start_offset + chunk.chunk_length - 10] ^= 0xFF
    bad = tmp_path / "late_damage.mcap"
    bad.write_bytes(bytes(data))
    player = BagPlayer(ros.node("bag_test_lazy"), [bad], rate=0.0, topics=[TOPIC_FOCAL])
    with pytest.raises(BagError, match=r"late_damage\.mcap"):
        player.play()  # found when the reader reaches the chunk, as a BagError
    with pytest.raises(BagError, match=r"late_damage\.mcap"):
        BagPlayer(ros.node("bag_test_verify"), [bad], topics=[TOPIC_FOCAL], verify=True)


def test_sigkilled_recording_keeps_everything_older_than_the_flush_interval(
    ros: RosHarness, tmp_path: Path
) -> None:
    """Issue 27: `kill -9` of `bag record` at 10 Hz input; rosbags reads back every message
    older than the flush interval (the next writer keeps the file under a visible name)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from std_msgs.msg import String

    from trajset_ros.bag.writer import clear_stale_temp_files

    topic, interval = "/kill_probe", 0.5
    node = ros.node("kill_probe_pub")
    pub = node.create_publisher(String, topic, 10)
    sent: list[tuple[int, float]] = []

    def tick() -> None:
        sent.append((len(sent), time.monotonic()))
        pub.publish(String(data=f"m{len(sent) - 1}"))

    out = tmp_path / "kill.mcap"
    repo = str(Path(__file__).resolve().parents[1])
    rec = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "trajset_ros.cli",
            "bag",
            "record",
            topic,
            "--out",
            str(out),
            "--flush-interval",
            str(interval),
        ],
        env={**os.environ, "PYTHONPATH": repo},
    )
    try:
        assert ros.wait_for(lambda: pub.get_subscription_count() > 0, timeout=30.0)
        node.create_timer(0.1, tick)
        assert ros.wait_for(lambda: len(sent) >= 30, timeout=10.0)
        t_kill = time.monotonic()
        rec.send_signal(signal.SIGKILL)
    finally:
        rec.kill()
        rec.wait()
    (kept,) = clear_stale_temp_files(tmp_path, out.name)
    assert kept.name == f"kill.interrupted-{rec.pid}.mcap"
    with AnyReader([kept]) as reader:
        got = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    old = [f"m{k}" for k, t in sent if t < t_kill - interval - 0.2]  # 0.2 s: timer slack
    assert len(old) >= 20
    assert got[: len(old)] == old  # nothing older than the interval is lost, in order


def test_record_with_sim_time_stamps_with_the_ros_clock(ros: RosHarness, tmp_path: Path) -> None:
    """Issue 24: `bag record --use-sim-time` stamps with /clock, not the wall clock."""
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from trajset_ros.ros.bag.play import CLOCK_QOS

    src = ros.node("sim_src")
    clock_pub = src.create_publisher(Clock, "/clock", CLOCK_QOS)
    pub = src.create_publisher(String, "/sim_probe", 10)
    rec_node = ros.node("sim_rec", parameter_overrides=[Parameter("use_sim_time", value=True)])
    out = tmp_path / "sim.mcap"
    recorder = BagRecorder(rec_node, ["/sim_probe"], out, use_sim_time=True)
    assert recorder.wait_for_topics(5.0)
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0)
    sim_ns = 42_000_000_000
    clock = Clock()
    clock.clock.sec = 42

    def clock_seen() -> bool:
        clock_pub.publish(clock)
        return int(rec_node.get_clock().now().nanoseconds) == sim_ns

    assert ros.wait_for(clock_seen, timeout=5.0)
    pub.publish(String(data="x"))
    assert ros.wait_for(lambda: recorder.counts["/sim_probe"] == 1)
    recorder.stop()
    with AnyReader([out]) as reader:
        stamps = [t for _, t, _ in reader.messages()]
    assert stamps == [sim_ns]


def test_play_without_latch_delay_gets_the_first_state_answered(
    ros: RosHarness, scene_bag: Path, tmp_path: Path
) -> None:
    """Issue 24: the first state after `bag play` was rejected `no_map` without --latch-delay.
    The auto latch delay (None, the CLI's default) waits for the map's subscriber and its
    acknowledgement, then lets the node build it: the first state is answered."""
    from rclpy.parameter import Parameter
    from support.sets import write_fixture_sets

    from trajset_ros.ros.client import NodeClient
    from trajset_ros.ros.node import TrajsetNode
    from trajset_ros.ros.topics import OUTPUT_SCENE

    manifest = write_fixture_sets(tmp_path / "sets")
    node = TrajsetNode(
        context=ros.context, parameter_overrides=[Parameter("manifest_path", value=str(manifest))]
    )
    ros.add(node)
    client = NodeClient(ros.node("auto_latch_client"), outputs=(OUTPUT_SCENE,), inputs=False)
    player = BagPlayer(
        ros.node("auto_latch_player"),
        [scene_bag],
        rate=10.0,
        topics=[TOPIC_MAP, TOPIC_FOCAL],
        remap={
            TOPIC_MAP: "/trajset_node/input/vector_map",
            TOPIC_FOCAL: "/trajset_node/input/focal_track",
        },
        wait_for_subscribers=10.0,
        latch_delay=None,
    )
    assert ros.wait_for(lambda: client.count(OUTPUT_SCENE) == 0)
    stats = player.play()
    assert stats.paused_s >= 0.5
    scenes = client.wait_scenes(1, timeout=10.0)
    assert scenes and scenes[0]["valid"], scenes[:1]
