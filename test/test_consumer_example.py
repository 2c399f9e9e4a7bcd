"""The example consumers (examples/), written from docs/node.md alone, against a node process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from conftest import REPO_ROOT
from support.fixture_map import FOCAL_XY, FOCAL_YAW
from support.sets import write_fixture_sets

from trajset_ros.ros.client import node_command, stop_process


def _run_example(script: str, manifest: Path, map_path: Path) -> dict[str, Any]:
    """Run an example consumer against a node process; its JSON line (exit 0 asserted)."""
    env = dict(os.environ)  # the test's localhost domain, inherited by both processes
    node = subprocess.Popen(
        node_command(f"manifest_path:={manifest}"),
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        consumer = subprocess.run(
            [
                sys.executable,
                str(REPO_ROOT / "examples" / script),
                "--map",
                str(map_path),
                "--x",
                str(FOCAL_XY[0]),
                "--y",
                str(FOCAL_XY[1]),
                "--yaw",
                str(FOCAL_YAW),
                "--timeout",
                "40",
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=90,
            check=False,
        )
    finally:
        stop_process(node)
    assert consumer.returncode == 0, consumer.stdout + consumer.stderr
    doc: dict[str, Any] = json.loads(consumer.stdout.strip().splitlines()[-1])
    return doc


def test_consumer_gets_the_same_anchors_by_topic_and_by_service(
    tmp_path: Path, fixture_map_path: Path
) -> None:
    manifest = write_fixture_sets(tmp_path / "sets")
    doc = _run_example("anchor_set_consumer.py", manifest, fixture_map_path)
    # the example publishes a standing track (zero twist): the reach bound (SPEC 3, 10 m when
    # standing) does not reach the intersection ~10 m ahead of the fixture pose
    assert doc["ok"] and doc["service_valid"] and doc["scene_type"] == "non_intersection"
    assert 0 < doc["kept"] < doc["k_total"] and len(doc["first_xy"]) == 2


def test_selection_consumer_rebuilds_the_anchor_set_bit_for_bit(
    tmp_path: Path, fixture_map_path: Path
) -> None:
    manifest = write_fixture_sets(tmp_path / "sets")
    doc = _run_example("anchor_selection_consumer.py", manifest, fixture_map_path)
    assert doc["ok"] and doc["bit_identical"] and doc["service_same"]
    assert 0 < doc["kept"] < doc["k_total"] and doc["dac_mode"] == "margin"
    assert doc["selection_bytes"] < 4 * doc["kept"] + 1024 < doc["anchor_set_bytes"]
