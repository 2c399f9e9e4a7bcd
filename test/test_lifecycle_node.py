"""trajset_node as an rclpy lifecycle node, driven through its lifecycle services."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import pytest
from conftest import RosHarness
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.parameter import Parameter
from support.fixture_map import FOCAL_XY, FOCAL_YAW
from support.sets import write_fixture_sets

from trajset_ros.ros.client import NodeClient, wait_until
from trajset_ros.ros.lifecycle_node import TrajsetLifecycleNode
from trajset_ros.ros.topics import OUTPUT_SCENE, OUTPUT_SELECTION
from trajset_ros.ros.track_msgs import odometry_msg

NODE = "/trajset_node"


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_fixture_sets(tmp_path_factory.mktemp("lifecycle_sets"))


def _call(client: Any, request: Any, timeout: float = 20.0) -> Any:
    assert client.wait_for_service(timeout_sec=timeout)
    future = client.call_async(request)
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    assert done.wait(timeout), f"no {client.srv_name} response"
    return future.result()


class Manager:
    """What a lifecycle manager does: ChangeState / GetState calls on the node's services."""

    def __init__(self, ros: RosHarness) -> None:
        node = ros.node("lifecycle_manager")
        self.change = node.create_client(ChangeState, f"{NODE}/change_state")
        self.get = node.create_client(GetState, f"{NODE}/get_state")

    def state(self) -> int:
        return int(_call(self.get, GetState.Request()).current_state.id)

    def transition(self, transition_id: int) -> bool:
        req = ChangeState.Request()
        req.transition.id = transition_id
        return bool(_call(self.change, req).success)


def test_configure_activate_deactivate_activate_cleanup_answers_only_while_active(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node = TrajsetLifecycleNode(
        context=ros.context,
        parameter_overrides=[
            Parameter("manifest_path", value=str(manifest)),
            Parameter("diagnostics_period_s", value=0.2),
        ],
    )
    ros.add(node)
    manager = Manager(ros)
    assert manager.state() == State.PRIMARY_STATE_UNCONFIGURED
    assert not hasattr(node, "service")  # nothing loaded before configure
    stamps = iter(range(1, 1000))

    def configure_and_connect() -> NodeClient:
        assert manager.transition(Transition.TRANSITION_CONFIGURE)
        assert manager.state() == State.PRIMARY_STATE_INACTIVE
        client = NodeClient(ros.node(f"lc_client_{next(stamps)}"), outputs=(OUTPUT_SCENE,))
        assert client.wait_connected()
        client.send_map(fixture_map_path.read_text())
        assert wait_until(lambda: node.service.map_state is not None, 20.0)
        return client

    def answers(client: NodeClient) -> int:
        """States sent, and how many were answered (scene) once the node took them."""
        before = client.count(OUTPUT_SCENE)
        seen = node.counters.answered + node.counters.rejected.get("inactive", 0)
        client.send_track("t", next(stamps), *FOCAL_XY, FOCAL_YAW, vx=2.0)
        taken = node.counters
        assert wait_until(lambda: taken.answered + taken.rejected.get("inactive", 0) > seen, 10.0)
        wait_until(lambda: client.count(OUTPUT_SCENE) > before, 1.0)
        return client.count(OUTPUT_SCENE) - before

    client = configure_and_connect()
    assert answers(client) == 0  # configured, inactive: counted, not answered
    assert manager.transition(Transition.TRANSITION_ACTIVATE)
    assert manager.state() == State.PRIMARY_STATE_ACTIVE
    assert answers(client) == 1
    service = client.call_selection(odometry_msg("s", 5, *FOCAL_XY, FOCAL_YAW))
    assert service.selection.valid
    assert manager.transition(Transition.TRANSITION_DEACTIVATE)
    assert answers(client) == 0
    service = client.call_selection(odometry_msg("s", 6, *FOCAL_XY, FOCAL_YAW))
    assert not service.selection.valid and service.selection.reason == "inactive"
    assert manager.transition(Transition.TRANSITION_ACTIVATE)
    assert answers(client) == 1
    assert manager.transition(Transition.TRANSITION_DEACTIVATE)
    assert manager.transition(Transition.TRANSITION_CLEANUP)
    assert manager.state() == State.PRIMARY_STATE_UNCONFIGURED
    assert node.count_subscribers(f"{NODE}/input/focal_track") == 0  # released
    assert node.count_publishers(f"{NODE}/output/{OUTPUT_SELECTION}") == 0
    # configure again after cleanup: the same node comes back up and answers
    client = configure_and_connect()
    assert manager.transition(Transition.TRANSITION_ACTIVATE)
    assert answers(client) == 1


def test_configure_with_a_bad_manifest_fails_and_stays_unconfigured(
    ros: RosHarness, tmp_path: Path
) -> None:
    node = TrajsetLifecycleNode(
        context=ros.context,
        parameter_overrides=[Parameter("manifest_path", value=str(tmp_path / "missing"))],
    )
    ros.add(node)
    manager = Manager(ros)
    assert not manager.transition(Transition.TRANSITION_CONFIGURE)
    assert manager.state() == State.PRIMARY_STATE_UNCONFIGURED
    node.set_parameters([Parameter("manifest_path", value=str(write_fixture_sets(tmp_path / "s")))])
    assert manager.transition(Transition.TRANSITION_CONFIGURE)
    assert manager.state() == State.PRIMARY_STATE_INACTIVE
