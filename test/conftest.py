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

from collections.abc import Iterator  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from support.fixture_map import (  # noqa: E402
    FORECASTING_SCENARIO_ID,
    SENSOR_LOG_ID,
    fixtures_root,
)

from trajset_ros.ros.harness import RosContext  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]


RosHarness = RosContext  # the name the tests annotate their ``ros`` fixture with


@pytest.fixture
def ros() -> Iterator[RosContext]:
    """A spinning executor in an isolated rclpy context (``ros/harness.RosContext``)."""
    with RosContext() as harness:
        yield harness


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
