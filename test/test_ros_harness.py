"""The launch-free harness exchanges real messages and isolates tests from each other."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import pytest
import rclpy
from conftest import RosHarness
from std_msgs.msg import String

from trajset_ros.core.resources import config_path
from trajset_ros.ros.env import DDS_PROFILE_NAME, ensure_dds_profile
from trajset_ros.ros.harness import RosContext

TOPIC = "/trajset_test/harness_chatter"


def test_dds_is_restricted_to_localhost() -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 0 <= int(os.environ["ROS_DOMAIN_ID"]) <= 101


def test_publisher_and_subscriber_exchange_a_message(ros: RosHarness) -> None:
    received: list[str] = []
    sub_node = ros.node("harness_listener")
    sub_node.create_subscription(String, TOPIC, lambda m: received.append(m.data), 10)
    pub_node = ros.node("harness_talker")
    pub = pub_node.create_publisher(String, TOPIC, 10)
    assert _heard(ros, pub, received, "first test")
    assert received[0] == "first test"


def _heard(ros: RosContext, pub: Any, received: list[str], text: str) -> bool:
    """Publish ``text`` until it is received (after the subscription matched)."""
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0)

    def publish_until_heard() -> bool:
        pub.publish(String(data=text))
        time.sleep(0.05)
        return bool(received)

    return ros.wait_for(publish_until_heard, timeout=5.0)


def test_a_node_spun_apart_exchanges_messages_and_close_ends_everything() -> None:
    """ros/harness.RosContext: a second executor thread, then nodes, executors, context gone."""
    with RosContext() as ros:
        received: list[str] = []
        listener = rclpy.create_node("harness_apart_listener", context=ros.context)
        listener.create_subscription(
            String, TOPIC + "_apart", lambda m: received.append(m.data), 10
        )
        ros.spin_apart(listener)
        pub = ros.node("harness_apart_talker").create_publisher(String, TOPIC + "_apart", 10)
        assert _heard(ros, pub, received, "apart")
        threads = list(ros._threads)
    assert not ros.context.ok()
    assert not any(t.is_alive() for t in threads)
    assert ros._nodes == []  # every node destroyed with the harness


def test_next_test_does_not_see_previous_messages(ros: RosHarness) -> None:
    # Same topic as the test before: its publisher and context are gone, so nothing arrives.
    received: list[str] = []
    node = ros.node("harness_listener_2")
    node.create_subscription(String, TOPIC, lambda m: received.append(m.data), 10)
    time.sleep(0.5)
    assert received == []
    assert node.count_publishers(TOPIC) == 0


def test_fast_dds_profile_is_in_force_and_sets_the_writer_heartbeat() -> None:
    path = Path(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
    assert path.read_bytes() == config_path(DDS_PROFILE_NAME).read_bytes()
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ElementTree.parse(path).getroot()
    (writer,) = root.findall("f:data_writer[@is_default_profile='true']", ns)
    period = writer.find("f:times/f:heartbeatPeriod", ns)
    assert period is not None
    seconds = (
        int(period.findtext("f:sec", "0", ns)) + int(period.findtext("f:nanosec", "0", ns)) / 1e9
    )
    assert seconds == 0.01


_PROBE = (
    "import rclpy; from std_msgs.msg import String; rclpy.init(); "
    "n = rclpy.create_node('trajset_profile_probe'); "
    "n.create_publisher(String, 'trajset_probe', 10).publish(String(data='a')); "
    "n.destroy_node(); rclpy.shutdown(); print('published')"
)


def _fast_dds_output(profile: Path) -> str:
    env = {**os.environ, "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile)}
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(profile)
    out = subprocess.run(
        [sys.executable, "-c", _PROBE],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,  # Fast DDS logs its errors on stdout
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and "published" in out.stdout, out.stdout
    return out.stdout


def test_fast_dds_loads_the_profile_without_errors(tmp_path: Path) -> None:
    assert "XMLPARSER" not in _fast_dds_output(config_path(DDS_PROFILE_NAME))
    # The check can fail: a profile Fast DDS cannot parse is reported on stderr.
    bad = tmp_path / "bad.xml"
    bad.write_text(
        '<profiles><data_writer profile_name="x" is_default_profile="true"><times>'
        "<heartbeatPeriod><sec>abc</sec></heartbeatPeriod></times></data_writer></profiles>"
    )
    assert "XMLPARSER" in _fast_dds_output(bad)


def test_a_profile_named_by_the_user_is_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/opt/site/fastdds.xml")
    assert ensure_dds_profile() == "/opt/site/fastdds.xml"
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/opt/site/fastdds.xml"


def test_entry_points_keep_the_users_dds_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    from trajset_ros.ros.env import use_user_dds

    monkeypatch.setenv("ROS_DOMAIN_ID", "57")
    monkeypatch.setenv("ROS_STATIC_PEERS", "192.168.1.7")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    assert use_user_dds() == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "ROS_DOMAIN_ID": "57",
        "ROS_STATIC_PEERS": "192.168.1.7",
    }
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE")
    monkeypatch.delenv("ROS_DOMAIN_ID")
    got = use_user_dds()  # nothing defaulted, no domain picked: rcl's defaults apply
    assert got["ROS_AUTOMATIC_DISCOVERY_RANGE"] is None and got["ROS_DOMAIN_ID"] is None
    assert os.environ["ROS_STATIC_PEERS"] == "192.168.1.7"


_DDS_KEYS = (
    "ROS_AUTOMATIC_DISCOVERY_RANGE",
    "ROS_DOMAIN_ID",
    "ROS_STATIC_PEERS",
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    "FASTDDS_DEFAULT_PROFILES_FILE",
)


def _env_handed_to_rclpy(monkeypatch: pytest.MonkeyPatch) -> dict[str, str | None]:
    """Run the ``trajset_node`` entry point with the node replaced: the env rclpy would get.

    Nothing starts DDS here (the node's ``main`` is replaced before rclpy.init could run).
    """
    import trajset_ros.node as entry
    import trajset_ros.ros.node_process as ros_node

    seen: dict[str, str | None] = {}

    def fake_main(args: object = None, **kw: object) -> int:
        seen.update({k: os.environ.get(k) for k in _DDS_KEYS})
        return 0

    monkeypatch.setattr(ros_node, "main", fake_main)
    assert entry.main([]) == 0
    return seen


def test_node_entry_point_leaves_an_unset_discovery_range_unset(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    for key in _DDS_KEYS:
        monkeypatch.delenv(key, raising=False)
    monkeypatch.delenv("TRAJSET_DDS_PROFILE", raising=False)
    assert _env_handed_to_rclpy(monkeypatch) == dict.fromkeys(_DDS_KEYS)


def test_node_entry_point_keeps_the_users_values(monkeypatch: pytest.MonkeyPatch) -> None:
    given = {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "ROS_DOMAIN_ID": "42",
        "ROS_STATIC_PEERS": "10.0.0.2",
        "FASTRTPS_DEFAULT_PROFILES_FILE": "/opt/site/fastdds.xml",
    }
    for key in _DDS_KEYS:
        monkeypatch.delenv(key, raising=False)
    for key, value in given.items():
        monkeypatch.setenv(key, value)
    monkeypatch.setenv("TRAJSET_DDS_PROFILE", "1")  # asked for, but the user's file wins
    assert _env_handed_to_rclpy(monkeypatch) == {**dict.fromkeys(_DDS_KEYS), **given}


def test_the_package_profile_only_when_asked_for(monkeypatch: pytest.MonkeyPatch) -> None:
    for key in _DDS_KEYS:
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("TRAJSET_DDS_PROFILE", "0")
    assert _env_handed_to_rclpy(monkeypatch)["FASTDDS_DEFAULT_PROFILES_FILE"] is None
    monkeypatch.setenv("TRAJSET_DDS_PROFILE", "1")
    seen = _env_handed_to_rclpy(monkeypatch)
    profile = str(config_path(DDS_PROFILE_NAME))
    assert (
        seen["FASTDDS_DEFAULT_PROFILES_FILE"] == seen["FASTRTPS_DEFAULT_PROFILES_FILE"] == profile
    )
    assert seen["ROS_AUTOMATIC_DISCOVERY_RANGE"] is None


def test_test_domains_are_reserved_by_the_domain_coordinator() -> None:
    code = (
        "import os; os.environ.pop('ROS_DOMAIN_ID', None); "
        "import socket; from trajset_ros.ros.env import ensure_local_dds; d = ensure_local_dds(); "
        "import domain_coordinator.impl as i; b = socket.socket(); "
        "busy = False\n"
        "try:\n    b.bind(('', i.PORT_BASE + d))\nexcept OSError:\n    busy = True\n"
        "print(d, os.environ['ROS_DOMAIN_ID'], busy, 'ROS_STATIC_PEERS' in os.environ)"
    )
    env = {**os.environ, "ROS_STATIC_PEERS": "10.0.0.2"}
    env.pop("ROS_DOMAIN_ID", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    dom, env_dom, busy, peers = out.stdout.split()
    assert 1 <= int(dom) <= 100 and dom == env_dom, out.stderr
    assert busy == "True" and peers == "False"  # the port is held while the process runs
