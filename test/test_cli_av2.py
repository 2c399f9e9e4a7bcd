from __future__ import annotations

import json
from pathlib import Path

import pytest

from trajset_ros.cli.main import main


def test_info_on_fixture(av2_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["av2", "info", str(av2_root), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["num_scenarios"] == 1 and doc["num_kept"] == 1
    assert doc["focal_types"] == {"vehicle": 1} and doc["cities"] == {"austin": 1}


def test_info_without_scenarios_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["av2", "info", str(tmp_path)]) == 2
    assert "no AV2 scenarios found" in capsys.readouterr().err


def test_from_sensor_log_then_info(
    fixture_sensor_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "scenarios"
    assert main(["av2", "from-sensor-log", str(fixture_sensor_log), str(out), "--stride", "1",
                 "--count-only"]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert (doc["num_windows"], doc["num_vehicle_tracks"]) == (1562, 40)
    assert not out.exists()
    args = ["av2", "from-sensor-log", str(fixture_sensor_log.parent), str(out), "--stride", "50"]
    assert main([*args, "--limit", "4", "--map-radius", "40"]) == 0
    doc = json.loads(capsys.readouterr().out.splitlines()[0])
    assert doc["num_written"] == 4 and doc["stride"] == 50
    assert main(["av2", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["num_scenarios"] == 4 and info["num_kept"] == 4
    assert info["cities"] == {"pittsburgh": 4}
    assert main(["av2", "from-sensor-log", str(tmp_path), str(out)]) == 2
    assert "no AV2 sensor log here" in capsys.readouterr().err
