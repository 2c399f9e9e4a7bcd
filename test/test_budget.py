"""The resource budget (issue 27): bombs refused from the sizes they declare, before the work.

Small bombs against a lowered budget (``TRAJSET_BUDGET``) keep these tests fast; the 1 GB
MCAP and 20M-row parquet of the issue are measured as processes by ``bench/input_probes.py``.
"""

from __future__ import annotations

import resource
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader
from support.bombs import BOMB_TOPIC, SMALL_TOPIC, write_mcap_bomb, write_parquet_bomb
from support.fixture_map import fixture_map_path, fixtures_root

from trajset_ros.argoverse.scenarios import ScenarioError, find_scenarios, read_scenario_table
from trajset_ros.argoverse.vector_map import MapFormatError, VectorMap
from trajset_ros.bag.errors import BagError
from trajset_ros.bag.reader import open_bag
from trajset_ros.cli.main import main as cli_main
from trajset_ros.core.budget import ENV_VAR, Budget, BudgetError, current_budget, parse_size

MIB = 2**20


@pytest.fixture(autouse=True)
def _default_budget(monkeypatch: Any) -> None:
    monkeypatch.delenv(ENV_VAR, raising=False)  # restored after each test (the CLI sets it)


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def test_budget_items_and_sizes() -> None:
    assert parse_size("64M", "x") == 64 * MIB
    assert parse_size("1.5G", "x") == int(1.5 * 2**30)
    assert parse_size("2GiB", "x") == 2 * 2**30
    assert parse_size("5000000", "x") == 5_000_000
    b = Budget().with_items(["mcap-chunk=1G", "parquet_rows=10,map_json=1K"])
    assert (b.mcap_chunk, b.parquet_rows, b.map_json) == (2**30, 10, 1024)
    assert Budget().with_items(["mcap_chunk=1G"]).to_items() == f"mcap_chunk={2**30}"
    for bad in ("nope=1", "mcap_chunk", "mcap_chunk=-1", "mcap_chunk=0", "mcap_chunk=lots"):
        with pytest.raises(BudgetError, match="--budget"):
            Budget().with_items([bad], "--budget")
        with pytest.raises(BudgetError, match=r"^budget "):  # a lower layer names no flag
            Budget().with_items([bad])


def test_budget_from_environment(monkeypatch: Any) -> None:
    assert current_budget() == Budget()
    monkeypatch.setenv(ENV_VAR, "mcap_message=2M")
    assert current_budget().mcap_message == 2 * MIB
    monkeypatch.setenv(ENV_VAR, "bogus=1")
    with pytest.raises(BudgetError, match=r"TRAJSET_BUDGET .bogus=1.: expected KIND=SIZE"):
        current_budget()


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_mcap_bomb_refused_from_its_chunk_index(
    tmp_path: Path, monkeypatch: Any, compression: str
) -> None:
    bomb = write_mcap_bomb(tmp_path / "bomb.mcap", 8 * MIB, compression=compression)
    assert bomb.stat().st_size < 64_000
    monkeypatch.setenv(ENV_VAR, "mcap_chunk=1M")
    before = _peak_mb()
    for verify in (False, True):
        with pytest.raises(
            BagError,
            match=r"bomb\.mcap: chunk at offset \d+ decompresses to .*"
            r"mcap_chunk budget .*--budget mcap_chunk=",
        ):
            open_bag(bomb, verify=verify)
    assert _peak_mb() - before < 8  # nothing near the 8 MiB message was allocated
    # Raised, the same file is read whole, and rosbags agrees byte for byte.
    monkeypatch.setenv(ENV_VAR, "mcap_chunk=16M,mcap_message=16M")
    bag = open_bag(bomb, verify=True)
    ours = {t: d for t, _, d in bag.messages()}
    with AnyReader([bomb]) as reader:
        theirs = {c.topic: bytes(raw) for c, _, raw in reader.messages()}
    assert ours == theirs and len(ours[BOMB_TOPIC]) == 8 * MIB + 9


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_a_chunk_that_lies_about_its_length_is_refused_without_inflating(
    tmp_path: Path, compression: str
) -> None:
    bomb = write_mcap_bomb(tmp_path / "lie.mcap", 32 * MIB, compression=compression, declared=999)
    bag = open_bag(bomb, verify=False)  # the summary declares a small chunk
    before = _peak_mb()
    with pytest.raises(BagError, match="decompresses to more than its declared 999 bytes"):
        list(bag.messages())
    assert _peak_mb() - before < 16


def test_message_budget(tmp_path: Path, monkeypatch: Any) -> None:
    bomb = write_mcap_bomb(tmp_path / "m.mcap", 3 * MIB)
    monkeypatch.setenv(ENV_VAR, "mcap_message=1M")
    bag = open_bag(bomb, verify=False)
    got = []
    with pytest.raises(BagError, match=r"a message on channel 2 holds .*mcap_message budget"):
        for topic, _, _ in bag.messages([SMALL_TOPIC, BOMB_TOPIC]):
            got.append(topic)
    # Only the small topic selected: the same chunk is read, the bomb message still refused.
    assert got == []


def test_parquet_bomb_refused_from_its_footer(tmp_path: Path, monkeypatch: Any) -> None:
    source = next((fixtures_root() / "forecasting").glob("*/scenario_*.parquet"))
    pq_path = write_parquet_bomb(tmp_path / "root" / "scene", source, 50_000)
    monkeypatch.setenv(ENV_VAR, "parquet_rows=10000")
    with pytest.raises(
        ScenarioError,
        match=r"declares 50000 rows, beyond the parquet_rows "
        r"budget of 10000 .*--budget parquet_rows=",
    ):
        read_scenario_table(pq_path)
    monkeypatch.setenv(ENV_VAR, "parquet_bytes=1K")
    with pytest.raises(ScenarioError, match="parquet_bytes budget"):
        read_scenario_table(pq_path)
    monkeypatch.delenv(ENV_VAR)
    assert read_scenario_table(pq_path, ["track_id"]).num_rows == 50_000
    assert len(find_scenarios(tmp_path / "root")) == 1


def test_map_json_budget(monkeypatch: Any) -> None:
    path = fixture_map_path()
    monkeypatch.setenv(ENV_VAR, "map_json=1K")
    with pytest.raises(MapFormatError, match=r"map file holds .*map_json budget"):
        VectorMap.from_file(path)
    with pytest.raises(MapFormatError, match=r"map JSON holds .*map_json budget"):
        VectorMap.from_json(path.read_bytes(), source="/av2/map")
    monkeypatch.delenv(ENV_VAR)
    assert VectorMap.from_file(path).lanes


def test_cli_budget_flag_anywhere(tmp_path: Path, capsys: Any) -> None:
    bomb = write_mcap_bomb(tmp_path / "bomb.mcap", 2 * MIB)
    assert cli_main(["--budget", "mcap_chunk=1M", "bag", "info", str(bomb)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bomb) in err[0] and "--budget mcap_chunk=" in err[0]
    assert cli_main(["bag", "info", str(bomb), "--budget", "mcap_chunk=4M"]) == 0
    assert "/bomb" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        cli_main(["bag", "info", str(bomb), "--budget", "chunks=4M"])
    assert exc.value.code == 2
    assert "--budget 'chunks=4M'" in capsys.readouterr().err
