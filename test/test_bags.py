"""AV2 scenes as rosbag2 MCAP: every file read back by rosbags and equal to av2's own loader."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability

from trajset_ros.bag.errors import BagError
from trajset_ros.bag.metadata import (
    LATCHED_QOS,
    QosProfile,
    TopicSpec,
    dump_qos_profiles,
    parse_qos_profiles,
)
from trajset_ros.bag.reader import open_bag
from trajset_ros.bag.scene_topics import (
    TOPIC_AGENTS,
    TOPIC_FOCAL,
    TOPIC_FUTURE,
    TOPIC_MAP,
    TOPIC_SCENARIO,
)
from trajset_ros.bag.writer import BagWriter
from trajset_ros.bag.yaml_text import dump_yaml
from trajset_ros.cli.main import main as cli_main
from trajset_ros.core.geometry import wrap_angle, yaw_from_quaternion
from trajset_ros.ros.bag.convert import collect_scenarios, convert_many, convert_scene
from trajset_ros.ros.bag.installed import bag_info, check_playable

NS = 1_000_000_000
_PF_DTYPES = {1: "i1", 2: "u1", 3: "<i2", 4: "<u2", 5: "<i4", 6: "<u4", 7: "<f4", 8: "<f8"}


def _read_all(path: Path) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, Any]]:
    """Every message of a bag deserialized by rosbags, per topic, and its connections."""
    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path]) as reader:
        conns = {c.topic: c for c in reader.connections}
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return out, conns


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * NS + int(stamp.nanosec)


def _cloud_points(msg: Any) -> np.ndarray:  # type: ignore[type-arg]
    dtype = np.dtype(
        {
            "names": [f.name for f in msg.fields],
            "formats": [_PF_DTYPES[f.datatype] for f in msg.fields],
            "offsets": [f.offset for f in msg.fields],
            "itemsize": msg.point_step,
        }
    )
    return np.frombuffer(bytes(msg.data), dtype=dtype, count=msg.width * msg.height)


@pytest.fixture(scope="module")
def av2_scenario(fixture_scenario_dir: Path) -> Any:
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )

    return load_argoverse_scenario_parquet(next(fixture_scenario_dir.glob("scenario_*.parquet")))


@pytest.fixture(scope="module")
def fixture_bag(fixture_scenario_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bags")
    return convert_scene(collect_scenarios([fixture_scenario_dir])[0], out)


@pytest.mark.parametrize("bag_dir", [False, True])
def test_real_scenario_reads_back_equal_to_av2_loader(
    av2_scenario: Any,
    fixture_scenario_dir: Path,
    fixture_map_path: Path,
    tmp_path: Path,
    bag_dir: bool,
) -> None:
    files = collect_scenarios([fixture_scenario_dir])
    path = convert_scene(files[0], tmp_path, bag_dir=bag_dir)
    msgs, conns = _read_all(path)
    sc = av2_scenario
    ts = np.rint(np.asarray(sc.timestamps_ns, dtype=np.float64)).astype(np.int64)
    tracks = {t.track_id: t for t in sc.tracks}
    focal = tracks[sc.focal_track_id]
    states = {s.timestep: s for s in focal.object_states}

    assert set(msgs) == {TOPIC_MAP, TOPIC_SCENARIO, TOPIC_FOCAL, TOPIC_AGENTS, TOPIC_FUTURE}
    # Map: once, the file text verbatim, latched QoS recorded.
    assert len(msgs[TOPIC_MAP]) == 1
    assert msgs[TOPIC_MAP][0][1].data == fixture_map_path.read_text(encoding="utf-8")
    qos = conns[TOPIC_MAP].ext.offered_qos_profiles
    assert qos[0].durability == QosDurability.TRANSIENT_LOCAL
    assert qos[0].reliability == QosReliability.RELIABLE and qos[0].depth == 1
    assert conns[TOPIC_FOCAL].ext.offered_qos_profiles[0].durability == QosDurability.VOLATILE
    if bag_dir:  # metadata.yaml carries RIHS01 hashes; rosbags verified them on open
        assert all(c.digest.startswith("RIHS01_") for c in conns.values())

    scen = json.loads(msgs[TOPIC_SCENARIO][0][1].data)
    assert scen["scenario_id"] == sc.scenario_id == "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
    assert scen["focal_track_id"] == sc.focal_track_id == "138951"
    assert scen["city_name"] == sc.city_name == "austin"
    assert scen["timestamps_ns"] == ts.tolist()
    table = scen["tracks"]
    assert len(table) == 58
    for entry in table:
        t = tracks[entry["id"]]
        assert entry["object_type"] == t.object_type.value
        assert entry["category"] == t.category.value

    # Focal track: 50 Odometry at 10 Hz over the observed steps.
    focal_msgs = msgs[TOPIC_FOCAL]
    assert len(focal_msgs) == 50
    for step, (log_t, odo) in enumerate(focal_msgs):
        s = states[step]
        assert log_t == _stamp_ns(odo.header.stamp) == ts[step]
        assert odo.header.frame_id == "map" and odo.child_frame_id == "138951"
        assert (odo.pose.pose.position.x, odo.pose.pose.position.y) == s.position
        q = odo.pose.pose.orientation
        assert abs(wrap_angle(yaw_from_quaternion(q.x, q.y, q.z, q.w) - s.heading)) < 1e-12
        c, sn = np.cos(s.heading), np.sin(s.heading)
        vb = np.array([odo.twist.twist.linear.x, odo.twist.twist.linear.y])
        v_map = np.array([c * vb[0] - sn * vb[1], sn * vb[0] + c * vb[1]])
        np.testing.assert_allclose(v_map, s.velocity, atol=1e-12)
    assert np.all(np.diff([t for t, _ in focal_msgs]) > 0)
    np.testing.assert_allclose(np.diff([t for t, _ in focal_msgs]), 0.1 * NS, atol=200)

    # Other agents: one cloud per observed step, a point per other track observed then.
    clouds = msgs[TOPIC_AGENTS]
    assert len(clouds) == 50
    for step, (log_t, cloud) in enumerate(clouds):
        assert log_t == ts[step] and cloud.header.frame_id == "map"
        pts = _cloud_points(cloud)
        got = {
            table[int(p["track_index"])]["id"]: (
                p["position_x"],
                p["position_y"],
                p["heading"],
                p["velocity_x"],
            )
            for p in pts
        }
        np.testing.assert_allclose(pts["x"], pts["position_x"].astype(np.float32))
        np.testing.assert_allclose(pts["y"], pts["position_y"].astype(np.float32))
        want = {
            tid: (st.position[0], st.position[1], st.heading, st.velocity[0])
            for tid, t in tracks.items()
            if tid != sc.focal_track_id
            for st in t.object_states
            if st.timestep == step
        }
        assert got == want
        for p in pts:
            assert scen["object_types"][p["object_type"]] == table[p["track_index"]]["object_type"]

    # True future: one Path of the 60 future steps, stamped at t=49.
    ((log_t, path_msg),) = msgs[TOPIC_FUTURE]
    assert log_t == ts[49] == _stamp_ns(path_msg.header.stamp)
    assert len(path_msg.poses) == 60
    for k, ps in enumerate(path_msg.poses):
        s = states[50 + k]
        assert _stamp_ns(ps.header.stamp) == ts[50 + k]
        assert (ps.pose.position.x, ps.pose.position.y) == s.position

    info = bag_info(path)
    assert info["messages"] == 103
    assert {t["name"]: t["count"] for t in info["topics"]}[TOPIC_FOCAL] == 50


def test_mcap_layout_is_rosbag2s(fixture_bag: Path) -> None:
    with fixture_bag.open("rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {s.name for s in summary.schemas.values()} == {
        "std_msgs/msg/String",
        "nav_msgs/msg/Odometry",
        "sensor_msgs/msg/PointCloud2",
        "nav_msgs/msg/Path",
    }
    for ch in summary.channels.values():
        assert ch.message_encoding == "cdr"
        assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert parse_qos_profiles(ch.metadata["offered_qos_profiles"])
    assert summary.statistics.message_count == 103
    meta = metadata["rosbag2"]["serialized_metadata"]
    assert "version: 9" in meta and "storage_identifier: mcap" in meta


def test_cdr_bytes_are_rclpy_serialize_message(fixture_bag: Path) -> None:
    """rclpy reads back what it wrote; re-serializing gives the same message and size.

    (Bytes are not compared: rmw's CDR leaves the alignment padding uninitialized.)
    """
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message

    bag = open_bag(fixture_bag)
    n = 0
    for topic, _, data in bag.messages([TOPIC_FOCAL]):
        assert topic == TOPIC_FOCAL
        msg = deserialize_message(data, Odometry)
        again = serialize_message(msg)
        assert len(again) == len(data)
        assert deserialize_message(again, Odometry) == msg
        n += 1
    assert n == 50


def test_qos_yaml_round_trip_and_rosbag2_v8_integers() -> None:
    profiles = [LATCHED_QOS, QosProfile(history="unknown", depth=0, reliability="best_effort")]
    assert parse_qos_profiles(dump_qos_profiles(profiles)) == profiles
    v8 = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n  liveliness: 1\n"
    (p,) = parse_qos_profiles(v8)
    assert (p.history, p.depth, p.reliability, p.durability) == (
        "keep_last",
        5,
        "best_effort",
        "transient_local",
    )
    with pytest.raises(BagError, match="sequence"):
        parse_qos_profiles("{a: 1}")


def test_offered_qos_profiles_text_is_yaml_cpps() -> None:
    """The channel metadata text rosbag2 (yaml-cpp) writes: no final newline, ``[]`` if empty."""
    assert dump_qos_profiles([]) == "[]"
    assert dump_qos_profiles([LATCHED_QOS, QosProfile(reliability="best_effort")]) == (
        "- history: keep_last\n  depth: 1\n  reliability: reliable\n"
        "  durability: transient_local\n"
        "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  liveliness: automatic\n"
        "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  avoid_ros_namespace_conventions: false\n"
        "- history: keep_last\n  depth: 10\n  reliability: best_effort\n"
        "  durability: volatile\n"
        "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  liveliness: automatic\n"
        "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  avoid_ros_namespace_conventions: false"
    )


def test_cli_converts_root_with_pool(av2_root: Path, tmp_path: Path, capsys: Any) -> None:
    # Three scenario folders (the real one copied twice under other ids) through the pool.
    root = tmp_path / "root"
    src = next((av2_root / "forecasting").iterdir())
    for k in range(3):
        dst = root / f"s{k}"
        dst.mkdir(parents=True)
        for f in src.iterdir():
            shutil.copy(f, dst / f.name.replace(src.name, f"id{k}"))
    out = tmp_path / "out"
    assert cli_main(["bag", "from-av2", str(root), "--out", str(out), "--jobs", "2"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["id0.mcap", "id1.mcap", "id2.mcap"]
    for p in out.iterdir():
        msgs, _ = _read_all(p)
        assert len(msgs[TOPIC_FOCAL]) == 50
    assert "wrote 3 bag(s)" in capsys.readouterr().out


def test_bad_scenarios_reported_good_ones_still_written(
    fixture_scenario_dir: Path, tmp_path: Path, capsys: Any
) -> None:
    root = tmp_path / "root"
    shutil.copytree(fixture_scenario_dir, root / "good")
    (root / "nomap").mkdir()
    parquet = next(fixture_scenario_dir.glob("scenario_*.parquet"))
    shutil.copy(parquet, root / "nomap" / "scenario_nomap.parquet")
    (root / "broken").mkdir()
    (root / "broken" / "scenario_broken.parquet").write_bytes(parquet.read_bytes()[:5000])
    shutil.copy(
        next(fixture_scenario_dir.glob("log_map_archive_*.json")),
        root / "broken" / "log_map_archive_broken.json",
    )
    out = tmp_path / "out"
    code = cli_main(["bag", "from-av2", str(root), "--out", str(out), "--jobs", "1"])
    err = capsys.readouterr().err
    assert code == 1
    assert "scenario_nomap.parquet: no map file" in err
    assert "scenario_broken.parquet" in err
    assert [p.name for p in out.iterdir()] == [f"{fixture_scenario_dir.name}.mcap"]
    results = convert_many(collect_scenarios([root]), tmp_path / "out2", jobs=2)
    assert sum(r.path is not None for r in results) == 1


def test_no_scenario_is_a_usage_error(tmp_path: Path, capsys: Any) -> None:
    assert cli_main(["bag", "from-av2", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "no AV2 scenarios found" in capsys.readouterr().err


def test_truncated_mcap_is_refused_naming_the_file(
    fixture_bag: Path, tmp_path: Path, capsys: Any
) -> None:
    data = fixture_bag.read_bytes()
    rng = np.random.default_rng(7)
    cuts = sorted({0, 5, 8, 40, len(data) - 1, len(data) - 37, *rng.integers(1, len(data), 25)})
    for cut in cuts:
        bad = tmp_path / f"cut_{cut}.mcap"
        bad.write_bytes(data[:cut])
        with pytest.raises(BagError, match=f"cut_{cut}.mcap"):
            open_bag(bad)
        assert cli_main(["bag", "info", str(bad)]) == 2
        err = capsys.readouterr().err
        assert f"cut_{cut}.mcap" in err and ("truncated" in err or "MCAP" in err)


def test_corrupt_chunk_is_refused(fixture_bag: Path, tmp_path: Path) -> None:
    data = bytearray(fixture_bag.read_bytes())
    with fixture_bag.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    (chunk,) = summary.chunk_indexes
    rng = np.random.default_rng(3)
    lo = chunk.chunk_start_offset + 60
    hi = chunk.chunk_start_offset + chunk.chunk_length - 1
    for k, pos in enumerate(rng.integers(lo, hi, 8)):
        bad = bytearray(data)
        bad[pos] ^= 0x5A
        path = tmp_path / f"flip_{k}.mcap"
        path.write_bytes(bytes(bad))
        with pytest.raises(BagError, match=f"flip_{k}.mcap"):
            open_bag(path)


def _write_custom_bag(path: Path, specs: list[tuple[TopicSpec, str | None, list[bytes]]]) -> Path:
    with BagWriter(path) as writer:
        for spec, definition, payloads in specs:
            writer.add_topic(spec, definition)
            for k, data in enumerate(payloads):
                writer.write(spec.name, 1_000 + k, data)
    return path


def test_unknown_schema_is_refused_only_when_selected(tmp_path: Path, capsys: Any) -> None:
    cdr = b"\x00\x01\x00\x00\x07\x00\x00\x00"
    path = _write_custom_bag(
        tmp_path / "unknown.mcap",
        [
            (TopicSpec("/x", "foo_msgs/msg/Bar"), "int32 x\n", [cdr]),
            (
                TopicSpec("/s", "std_msgs/msg/String"),
                None,
                [b"\x00\x01\x00\x00\x01\x00\x00\x00\x00"],
            ),
        ],
    )
    bag = open_bag(path)
    assert bag.topics["/x"].type == "foo_msgs/msg/Bar"  # the file itself is fine
    with pytest.raises(BagError, match=r"unknown\.mcap: topic '/x': unknown schema 'foo_msgs"):
        check_playable(bag)
    check_playable(bag, topics={"/s"})  # a topic left out with --topics is not checked
    # info lists the topic and says it cannot be played, as `ros2 bag info` would list it.
    assert cli_main(["bag", "info", str(path), "--json"]) == 0
    desc = json.loads(capsys.readouterr().out)
    assert {t["name"]: t["playable"] for t in desc["topics"]} == {"/x": False, "/s": True}
    # A schema encoding other than ros2msg.
    other = tmp_path / "proto.mcap"
    with other.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("foo.Bar", "protobuf", b"")
        cid = w.register_channel("/p", "cdr", sid, {"offered_qos_profiles": ""})
        w.add_message(cid, log_time=1, data=b"", publish_time=1)
        w.finish()
    with pytest.raises(BagError, match=r"proto\.mcap.*unknown schema encoding 'protobuf'"):
        open_bag(other)


def test_scene_bag_without_map_is_refused(fixture_bag: Path, tmp_path: Path, capsys: Any) -> None:
    bag = open_bag(fixture_bag)
    focal = [d for _, _, d in bag.messages([TOPIC_FOCAL])]
    path = _write_custom_bag(
        tmp_path / "nomap.mcap",
        [(TopicSpec(TOPIC_FOCAL, "nav_msgs/msg/Odometry"), None, focal)],
    )
    with pytest.raises(BagError, match=r"nomap\.mcap: scene bag has no map"):
        check_playable(open_bag(path))
    # info describes any recording (issue 24): one of the node's inputs, without a map, is a
    # recording, not a broken scene; it says the summary was all it read.
    assert cli_main(["bag", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Kind:        recording" in out and "summary only: chunks not read" in out
    assert TOPIC_FOCAL in out
    # A scene bag (it has /av2/scenario) without its map is still refused.
    scen = [d for _, _, d in bag.messages([TOPIC_SCENARIO])]
    path = _write_custom_bag(
        tmp_path / "scene_nomap.mcap",
        [
            (TopicSpec(TOPIC_SCENARIO, "std_msgs/msg/String", (LATCHED_QOS,)), None, scen),
            (TopicSpec(TOPIC_FOCAL, "nav_msgs/msg/Odometry"), None, focal),
        ],
    )
    assert cli_main(["bag", "info", str(path)]) == 2
    assert "has no map" in capsys.readouterr().err


def test_info_of_a_scene_bag_names_its_scene(fixture_bag: Path, capsys: Any) -> None:
    assert cli_main(["bag", "info", str(fixture_bag), "--json"]) == 0
    desc = json.loads(capsys.readouterr().out)
    assert desc["kind"] == "scene" and desc["verified"] is False
    assert desc["scene"]["scenario_id"] == fixture_bag.stem
    assert desc["scene"]["focal_track_id"]
    assert cli_main(["bag", "info", str(fixture_bag), "--verify"]) == 0
    assert "every chunk read, CRCs and message counts checked" in capsys.readouterr().out


def test_failed_write_leaves_nothing_behind(tmp_path: Path) -> None:
    for bag_dir in (False, True):
        out = tmp_path / f"d{bag_dir}"
        with pytest.raises(RuntimeError), BagWriter(out / "x.mcap", bag_dir=bag_dir) as w:
            w.add_topic(TopicSpec("/m", "std_msgs/msg/String", (LATCHED_QOS,)))
            w.write("/m", 1, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00")
            raise RuntimeError("boom")
        assert list(out.iterdir()) == []


def _text(max_size: int, min_size: int = 0) -> st.SearchStrategy[str]:
    return st.text(st.characters(exclude_categories=("Cs",)), min_size=min_size, max_size=max_size)


_yaml_scalars = st.none() | st.booleans() | st.integers(-(2**63), 2**63) | _text(12)
_yaml_docs = st.recursive(
    _yaml_scalars,
    lambda kids: (
        st.lists(kids, max_size=4)
        | st.dictionaries(
            _text(8, 1),
            kids,
            max_size=4,
        )
    ),
    max_leaves=20,
)


@settings(max_examples=150, deadline=None)
@given(
    doc=st.dictionaries(
        _text(8, 1),
        _yaml_docs,
        max_size=5,
    )
)
def test_metadata_yaml_emitter_round_trips_through_pyyaml(doc: dict[str, Any]) -> None:
    assert yaml.safe_load(dump_yaml(doc)) == (doc or None)


def test_play_refuses_bad_bags_before_publishing(
    fixture_bag: Path, tmp_path: Path, capsys: Any
) -> None:
    """``trajset bag play`` validates every bag first: exit 2 naming the file, nothing sent."""
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(fixture_bag.read_bytes()[:-100])
    bag = open_bag(fixture_bag)
    focal = [d for _, _, d in bag.messages([TOPIC_FOCAL])]
    nomap = _write_custom_bag(
        tmp_path / "nomap.mcap", [(TopicSpec(TOPIC_FOCAL, "nav_msgs/msg/Odometry"), None, focal)]
    )
    for bad, what in ((cut, "truncated"), (nomap, "has no map")):
        assert cli_main(["bag", "play", str(fixture_bag), str(bad), "--rate", "0"]) == 2
        err = capsys.readouterr().err
        assert bad.name in err and what in err
    assert cli_main(["bag", "play", str(fixture_bag), "--remap", "nonsense"]) == 2
    assert "FROM:=TO" in capsys.readouterr().err


def test_partial_focal_track_and_av2_serializer_scene(tmp_path: Path) -> None:
    """A scene written by av2's own serializer whose focal track misses steps 0-9 and 100-109."""
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from support.av2_scenes import write_scenario

    parquet = write_scenario(tmp_path / "in" / "s", "partial", seed=4, focal_steps=range(10, 100))
    bag = convert_scene(collect_scenarios([parquet])[0], tmp_path / "out")
    msgs, _ = _read_all(bag)
    sc = load_argoverse_scenario_parquet(parquet)
    focal = {t.track_id: t for t in sc.tracks}[sc.focal_track_id]
    states = {s.timestep: s for s in focal.object_states}
    ts = np.rint(np.asarray(sc.timestamps_ns, dtype=np.float64)).astype(np.int64)
    odos = msgs[TOPIC_FOCAL]
    assert [t for t, _ in odos] == [int(ts[k]) for k in range(10, 50)]
    for (_, odo), k in zip(odos, range(10, 50), strict=True):
        assert (odo.pose.pose.position.x, odo.pose.pose.position.y) == states[k].position
    assert len(msgs[TOPIC_AGENTS]) == 50  # the other tracks are observed at every step
    assert all(c.width == 4 for _, c in msgs[TOPIC_AGENTS])  # 3 pedestrians + the AV
    ((_, path_msg),) = msgs[TOPIC_FUTURE]
    assert [_stamp_ns(p.header.stamp) for p in path_msg.poses] == [
        int(ts[k]) for k in range(50, 100)
    ]


def test_written_bags_get_the_umask_mode_not_the_temp_files(tmp_path: Path) -> None:
    import os

    umask = os.umask(0)
    os.umask(umask)
    for bag_dir in (False, True):
        with BagWriter(tmp_path / f"m{bag_dir}.mcap", bag_dir=bag_dir) as w:
            w.add_topic(TopicSpec("/m", "std_msgs/msg/String", (LATCHED_QOS,)))
        path = w.path
        assert path.stat().st_mode & 0o777 == (0o777 if bag_dir else 0o666) & ~umask
        if bag_dir:
            for f in path.iterdir():
                assert f.stat().st_mode & 0o777 == 0o666 & ~umask


def test_mcap_ros2_support_decodes_every_message_too(fixture_bag: Path) -> None:
    """A second independent decoder (mcap-ros2-support) parses our schemas and CDR."""
    from mcap_ros2.decoder import DecoderFactory

    rosbags_msgs, _ = _read_all(fixture_bag)
    with fixture_bag.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        decoded: dict[str, list[Any]] = {}
        for _, channel, _, msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append(msg)
    assert {k: len(v) for k, v in decoded.items()} == {k: len(v) for k, v in rosbags_msgs.items()}
    for a, (_, b) in zip(decoded[TOPIC_FOCAL], rosbags_msgs[TOPIC_FOCAL], strict=True):
        assert a.child_frame_id == b.child_frame_id
        assert a.pose.pose.position.x == b.pose.pose.position.x
        assert a.twist.twist.linear.y == b.twist.twist.linear.y
    assert bytes(decoded[TOPIC_AGENTS][7].data) == bytes(rosbags_msgs[TOPIC_AGENTS][7][1].data)


def test_agents_cloud_is_rviz_ready(fixture_bag: Path) -> None:
    """RViz's XYZ transformer: float32 x, y, z; every float64 value 8-byte aligned in a point."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2, PointField

    bag = open_bag(fixture_bag)
    cloud = deserialize_message(next(d for _, _, d in bag.messages([TOPIC_AGENTS])), PointCloud2)
    fields = {f.name: (f.offset, f.datatype, f.count) for f in cloud.fields}
    assert [fields[a] for a in "xyz"] == [
        (0, PointField.FLOAT32, 1),
        (4, PointField.FLOAT32, 1),
        (8, PointField.FLOAT32, 1),
    ]
    for name in ("position_x", "position_y", "position_z", "heading", "velocity_x", "velocity_y"):
        offset, datatype, _ = fields[name]
        assert datatype == PointField.FLOAT64 and offset % 8 == 0
    assert cloud.point_step % 8 == 0 and cloud.row_step == cloud.point_step * cloud.width
    assert not any(name.startswith("_") for name in fields)
