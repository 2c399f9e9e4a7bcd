"""Launch-free ROS 2 test harness and shared fixtures.

DDS stays on this host: the discovery range is pinned to LOCALHOST and the run gets a domain of
its own (the one ``ROS_DOMAIN_ID`` names, else one reserved by ``domain_coordinator`` for the
whole session), before any test module imports rclpy; Fast DDS gets the package's profile.
"""

from __future__ import annotations

import os

from trajset_ros.ros.env import ensure_local_dds

# Before rclpy is imported: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and this run's own
# ROS_DOMAIN_ID (ensure_local_dds sets both; checked here so a change there cannot loosen it).
ensure_local_dds()
assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
assert os.environ["ROS_DOMAIN_ID"].isdigit()

import threading  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from support.fixture_map import (  # noqa: E402
    FORECASTING_SCENARIO_ID,
    SENSOR_LOG_ID,
    fixtures_root,
)

from trajset_ros.ros.client import wait_until  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]


class RosHarness:
    """One isolated rclpy context with an executor spinning in a background thread.

    Nodes made with :meth:`node` or handed to :meth:`add` are spun until the test ends, then
    destroyed with the executor and the context, so tests do not leak into each other.
    """

    def __init__(self, context: Context) -> None:
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self._nodes: list[Node] = []
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down while spinning
                if not self.context.ok():
                    return
                raise

    def node(self, name: str, **kwargs: object) -> Node:
        """Create a node in this context and spin it."""
        n = rclpy.create_node(name, context=self.context, **kwargs)  # type: ignore[arg-type]
        return self.add(n)

    def add(self, node: Node) -> Node:
        """Spin a node made elsewhere (it must belong to this context)."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    wait_for = staticmethod(wait_until)

    def close(self) -> None:
        """Stop spinning, destroy the nodes, shut the context down."""
        for n in self._nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self._nodes.clear()
        self.executor.shutdown(timeout_sec=1.0)
        if self.context.ok():
            rclpy.shutdown(context=self.context)
        self._thread.join(timeout=2.0)


@pytest.fixture
def ros_context() -> Iterator[Context]:
    """A fresh rclpy context, initialised for one test and shut down after it."""
    ctx = Context()
    rclpy.init(args=[], context=ctx)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)


@pytest.fixture
def ros(ros_context: Context) -> Iterator[RosHarness]:
    """A spinning executor in an isolated context (see :class:`RosHarness`)."""
    harness = RosHarness(ros_context)
    try:
        yield harness
    finally:
        harness.close()


@pytest.fixture(scope="session")
def av2_root() -> Path:
    """The real AV2 fixture folder (``../shared/fixtures/av2``); skips when it is absent."""
    root = fixtures_root()
    if not (root / "forecasting").is_dir():
        pytest.skip(f"AV2 fixtures not found at {root} (set TRAJSET_AV2_FIXTURES)")
    return root


@pytest.fixture(scope="session")
def fixture_scenario_dir(av2_root: Path) -> Path:
    """Folder of the real forecasting scenario."""
    return av2_root / "forecasting" / FORECASTING_SCENARIO_ID


@pytest.fixture(scope="session")
def fixture_map_path(fixture_scenario_dir: Path) -> Path:
    """The real scenario's ``log_map_archive_*.json``."""
    return fixture_scenario_dir / f"log_map_archive_{FORECASTING_SCENARIO_ID}.json"


@pytest.fixture(scope="session")
def fixture_sensor_log(av2_root: Path) -> Path:
    """Folder of the real sensor-dataset log."""
    return av2_root / "sensor" / SENSOR_LOG_ID
