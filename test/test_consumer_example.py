"""examples/anchor_set_consumer.py, written from docs/node.md alone, against a node process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from conftest import REPO_ROOT

from trajset_ros.ros.client import stop_process
from trajset_ros.testing.fixture_map import FOCAL_XY, FOCAL_YAW
from trajset_ros.testing.sets import write_fixture_sets


def test_consumer_gets_the_same_anchors_by_topic_and_by_service(
    tmp_path: Path, fixture_map_path: Path
) -> None:
    manifest = write_fixture_sets(tmp_path / "sets")
    env = dict(os.environ)  # the test's localhost domain, inherited by both processes
    node = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "trajset_ros.node",
            "--ros-args",
            "-p",
            f"manifest_path:={manifest}",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        consumer = subprocess.run(
            [
                sys.executable,
                str(REPO_ROOT / "examples" / "anchor_set_consumer.py"),
                "--map",
                str(fixture_map_path),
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
    doc = json.loads(consumer.stdout.strip().splitlines()[-1])
    # the example publishes a standing track (zero twist): the reach bound (SPEC 3, 10 m when
    # standing) does not reach the intersection ~10 m ahead of the fixture pose
    assert doc["ok"] and doc["service_valid"] and doc["scene_type"] == "non_intersection"
    assert 0 < doc["kept"] < doc["k_total"] and len(doc["first_xy"]) == 2
