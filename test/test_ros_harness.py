"""The launch-free harness exchanges real messages and isolates tests from each other."""

from __future__ import annotations

import os
import time

from conftest import RosHarness
from std_msgs.msg import String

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
