"""The MCAP fuzz target's check and seed bag (see :mod:`support.fuzz`).

Kept in the bag layer because it reads bags; the strategy of damaged bytes is in ``testing``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from hypothesis import strategies as st

from support.bombs import write_mcap_bomb
from support.fuzz import (
    EXCEPTION,
    OK,
    WRONG_VALID,
    Case,
    Verdict,
    base_map_doc,
    check_answer,
    check_load_map_json,
    check_manifest,
    check_renamed_copy,
    check_vector_map,
    manifest_cases,
    map_json_cases,
    mcap_cases,
    odometry_cases,
    renamed_copy_cases,
)
from support.sets import write_fixture_sets
from trajset_ros.bag.errors import BagError
from trajset_ros.bag.metadata import LATCHED_QOS, TopicSpec
from trajset_ros.bag.reader import open_bag
from trajset_ros.bag.writer import BagWriter
from trajset_ros.core.resources import fixtures_root
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.settings import ServiceSettings


def check_open_bag(folder: Path) -> Callable[[Case], Verdict]:
    """``open_bag(verify=True)`` and reading every message raise only BagError."""
    path = folder / "fuzz.mcap"

    def check(case: Case) -> Verdict:
        path.write_bytes(case.data)
        try:
            bag = open_bag(path, verify=True)
            for _ in bag.messages():
                pass
        except BagError:
            return Verdict(OK)
        except Exception as exc:  # what the fuzz counts
            return Verdict(EXCEPTION, f"{type(exc).__name__}: {str(exc)[:160]} {case.mutations}")
        if "bomb" in case.mutations:  # a compression bomb must never be read whole
            return Verdict(WRONG_VALID, f"a compression bomb was read {case.mutations}")
        return Verdict(OK)  # a damaged byte a CRC does not cover (e.g. padding) may be harmless

    return check


def small_bag_bytes(folder: Path) -> bytes:
    """A small valid rosbag2 MCAP file (two topics, a few CDR messages) as bytes."""
    path = folder / "valid.mcap"
    with BagWriter(path, compression="zstd", chunk_size=256, fsync=False) as writer:
        writer.add_topic(TopicSpec("/s", "std_msgs/msg/String", (LATCHED_QOS,)))
        writer.add_topic(TopicSpec("/t", "std_msgs/msg/String"))
        for k in range(12):
            text = f"message {k}".encode() + b"\x00"
            cdr = b"\x00\x01\x00\x00" + len(text).to_bytes(4, "little") + text
            writer.write("/s" if k == 0 else "/t", 1_000 + k * 100, cdr)
    data = path.read_bytes()
    path.unlink()
    return data


TARGETS: tuple[str, ...] = (
    "map_json",
    "load_map_json",
    "manifest",
    "track_query",
    "mcap",
    "renamed_copy",
)
"""Every fuzz target, in run order."""


def build_targets(
    folder: Path,
) -> dict[str, tuple[st.SearchStrategy[Case], Callable[[Case], Verdict]]]:
    """Each target's strategy and check, with their fixtures written under ``folder``.

    - ``map_json``: :meth:`VectorMap.from_json`;
    - ``load_map_json``: :meth:`AnchorService.load_map_json` (its own service);
    - ``manifest``: ``load_manifest(folder).load_served()`` over the fixture sets;
    - ``track_query``: :meth:`AnchorService.answer` on a small map with DAC on;
    - ``mcap``: :func:`open_bag` (verify) and every message, compression bombs among them;
    - ``renamed_copy``: a build scene copied under a new name is in sample by content.
    """
    sets_dir = folder / "sets"
    sets_dir.mkdir()
    manifest = write_fixture_sets(sets_dir, sizes=64)
    settings = ServiceSettings(raster_resolution_m=0.5)
    answering = AnchorService.from_manifest(manifest, settings)
    answering.load_map_json(json.dumps(base_map_doc(3)), source="fuzz base map")
    loading = AnchorService.from_manifest(manifest, settings)
    valid_manifest = json.loads(manifest.read_text())
    for entry in valid_manifest["sets"].values():  # what an escaping path would reach
        shutil.copyfile(sets_dir / entry["file"], folder / entry["file"])
    bag_dir = folder / "bag"
    bag_dir.mkdir()
    return {
        "map_json": (map_json_cases(), check_vector_map),
        "load_map_json": (map_json_cases(), check_load_map_json(loading)),
        "manifest": (manifest_cases(valid_manifest, folder), check_manifest(sets_dir)),
        "track_query": (odometry_cases(), check_answer(answering)),
        "mcap": (
            mcap_cases(small_bag_bytes(bag_dir), bomb_bytes(bag_dir)),
            check_open_bag(bag_dir),
        ),
        "renamed_copy": (
            renamed_copy_cases(),
            check_renamed_copy(fixtures_root() / "forecasting", folder),
        ),
    }


def bomb_bytes(folder: Path) -> tuple[bytes, ...]:
    """Compression bombs (:mod:`support.bombs`) of 80 MiB messages.

    Beyond the 64 MiB budget, in zstd and lz4, honest or declaring 1000 bytes or 1 TiB.
    """
    out = []
    for compression in ("zstd", "lz4"):
        for declared in (None, 1000, 1 << 40):
            path = folder / f"bomb_{compression}_{declared}.mcap"
            write_mcap_bomb(path, 80 * 2**20, compression=compression, declared=declared)
            out.append(path.read_bytes())
            path.unlink()
    return tuple(out)
