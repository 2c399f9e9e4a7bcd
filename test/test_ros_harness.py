"""The launch-free harness exchanges real messages and isolates tests from each other."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest
from conftest import RosHarness
from std_msgs.msg import String

from trajset_ros.core.resources import config_path
from trajset_ros.ros.env import DDS_PROFILE_NAME, ensure_dds_profile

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
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0)

    def publish_until_heard() -> bool:
        pub.publish(String(data="first test"))
        time.sleep(0.05)
        return bool(received)

    assert ros.wait_for(publish_until_heard, timeout=5.0)
    assert received[0] == "first test"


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
