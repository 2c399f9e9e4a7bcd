"""Launch-free ROS 2 test harness and shared fixtures.

DDS stays on this host: the discovery range and a per-run domain id are set here, before any
test module imports rclpy, and Fast DDS gets the package's profile (as ``trajset_ros.ros.env``
gives every entry point).
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ.setdefault("ROS_DOMAIN_ID", str(20 + os.getpid() % 80))
os.environ.setdefault(
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "config", "fastdds_profiles.xml"
    ),
)
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

REPO_ROOT = Path(__file__).resolve().parents[1]
AV2_FIXTURES = Path(
    os.environ.get("TRAJSET_AV2_FIXTURES", REPO_ROOT.parent / "shared" / "fixtures" / "av2")
)
FORECASTING_SCENARIO_ID = "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
SENSOR_LOG_ID = "7fab2350-7eaf-3b7e-a39d-6937a4c1bede"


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

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
        """Poll ``predicate`` until it holds or ``timeout`` seconds pass."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.01)
        return predicate()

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
    if not (AV2_FIXTURES / "forecasting").is_dir():
        pytest.skip(f"AV2 fixtures not found at {AV2_FIXTURES} (set TRAJSET_AV2_FIXTURES)")
    return AV2_FIXTURES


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
