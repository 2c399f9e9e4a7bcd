"""The main job on the embedded default (``trajset demo`` / ``make demo``), end to end.

1. Data: synthetic AV2 scenes (``trajset synth``), plus the real fixture scenario and the
   forecasting windows converted from the real fixture sensor log when ``../shared/fixtures/av2``
   is present (linked file by file, never copied into the repository).
2. Build: classify every scene (Algorithm 1), collect the focal futures, sample sets with every
   sampler, measure LB.minADE and DAC, write the set artifacts and ``manifest.json``.
3. Report: the paper's tables and figures (Markdown, CSV, PNG).
4. Replay: convert one real scene (the fixture scenario, else a synthetic one) to a rosbag2 MCAP
   file and play it into a live ``trajset_node``; print what the node answered.
5. Pictures: the served set placed at the focal pose and pruned for DAC, as PNG.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.argoverse.scenarios import find_scenarios, load_focal_track
from trajset_ros.argoverse.sensor_convert import convert_sensor_log
from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.bag.scene_topics import TOPIC_FOCAL, TOPIC_MAP
from trajset_ros.build.builder import build, format_summary
from trajset_ros.build.config import BuildConfig
from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.core.resources import fixtures_root
from trajset_ros.evaluate.demo_step import evaluate_for_demo
from trajset_ros.report.scene_plot import plot_scene
from trajset_ros.report.writer import write_report
from trajset_ros.ros.bag.convert import collect_scenarios, convert_scene
from trajset_ros.ros.env import ensure_local_dds
from trajset_ros.sets.artifacts import load_manifest
from trajset_ros.synth.dataset import generate_dataset

NODE_NAME: Final[str] = "trajset_demo_node"
REPLAY_TIMEOUT_S: Final[float] = 20.0


@dataclass(frozen=True)
class DemoConfig:
    """Options of the demo.

    Attributes:
        out: output folder (data, sets, report, bags, pictures, summary.json).
        scenes: synthetic scenes to generate.
        sizes: set sizes to build.
        seed: seed of the synthetic data and the samplers.
        workers: worker processes.
        fixtures: the real AV2 fixture folder (skipped when absent; default
            ``$TRAJSET_AV2_FIXTURES``, else ``../shared/fixtures/av2``).
        dac_scenes: scenes per cluster for the DAC estimate.
    """

    out: Path
    scenes: int = 3000
    sizes: tuple[int, ...] = (100, 250)
    seed: int = 0
    workers: int = 2
    fixtures: Path = field(default_factory=fixtures_root)
    dac_scenes: int = 100


def _log(msg: str) -> None:
    print(f"[demo] {msg}", flush=True)


def _link_tree(src: Path, dst: Path) -> int:
    """Mirror ``src``'s files into ``dst`` as symlinks (so dataset globs find them)."""
    n = 0
    for f in sorted(src.rglob("*")):
        if f.is_file():
            target = dst / f.relative_to(src)
            target.parent.mkdir(parents=True, exist_ok=True)
            if not target.exists():
                target.symlink_to(f.resolve())
            n += 1
    return n


def eval_windows_dir(cfg: DemoConfig) -> Path:
    """Where the demo converts the fixture sensor log: evaluation scenes, outside the build."""
    return cfg.out / "evaluation_scenes" / "real_sensor_windows"


def prepare_data(cfg: DemoConfig) -> dict[str, Any]:
    """Synthetic scenes plus the real forecasting fixture under ``out/data`` (the build root).

    The fixture sensor log is converted into forecasting-style windows beside it
    (:func:`eval_windows_dir`), never into the build root.
    """
    root = cfg.out / "data"
    synth_dir = root / "synth"
    have = len(list(synth_dir.glob("*/scenario_*.parquet"))) if synth_dir.exists() else 0
    if have != cfg.scenes:
        _log(f"generating {cfg.scenes} synthetic AV2 scenes (seed {cfg.seed}) in {synth_dir}")
        t0 = time.perf_counter()
        generate_dataset(synth_dir, cfg.scenes, cfg.seed, workers=cfg.workers, writer="fast")
        _log(f"  {cfg.scenes / (time.perf_counter() - t0):.0f} scenes/s")
    info: dict[str, Any] = {"synthetic_scenes": cfg.scenes, "real_scenario": None}
    fc = cfg.fixtures / "forecasting"
    if fc.is_dir():
        _link_tree(fc, root / "real_forecasting")
        real = find_scenarios(root / "real_forecasting")
        info["real_scenario"] = str(real[0].parquet_path) if real else None
        _log(f"linked {len(real)} real AV2 forecasting scenario(s) from {fc}")
    sensor = cfg.fixtures / "sensor"
    if sensor.is_dir():
        # Outside the build root: the sets never see these windows, so the evaluation on them
        # is out of sample (SPEC 9).
        out = eval_windows_dir(cfg)
        if not out.exists():
            for log_dir in sorted(p for p in sensor.iterdir() if p.is_dir()):
                summary = convert_sensor_log(log_dir, out, stride=10, map_radius_m=80.0)
                _log(f"converted sensor log {log_dir.name}: {summary}")
        info["sensor_windows"] = len(list(out.glob("*/scenario_*.parquet")))
    if not fc.is_dir():
        _log(f"no AV2 fixtures at {cfg.fixtures}: synthetic scenes only")
    return info


def replay_through_node(
    manifest: Path, bag: Path, rate: float = 20.0
) -> tuple[list[dict[str, Any]], Any, Any, int]:
    """Play a scene bag into a live ``trajset_node`` and collect its answers.

    Args:
        manifest: the set folder's manifest.
        bag: a bag written by ``trajset bag from-av2``.
        rate: replay rate factor.

    Returns:
        The scene JSON answers, the last anchors (K, 60, 2), the last anchor ids (K,) and the
        track states the node dropped (counted; the latest state per track wins).
    """
    ensure_local_dds()
    # These modules import rclpy, which must come after the DDS environment is pinned
    # (localhost discovery, the demo's own domain): the only lazy imports of the demo.
    from trajset_ros.ros.anchor_msgs import anchors_from_msg
    from trajset_ros.ros.bag.play import BagPlayer
    from trajset_ros.ros.client import wait_until
    from trajset_ros.ros.harness import in_process_node
    from trajset_ros.ros.topics import (
        INPUT_MAP,
        INPUT_TRACK,
        OUTPUT_ANCHORS,
        OUTPUT_IDS,
        OUTPUT_SCENE,
        absolute,
    )

    target = f"/{NODE_NAME}"
    with in_process_node(
        manifest,
        NODE_NAME,
        "trajset_demo_client",
        (OUTPUT_SCENE, OUTPUT_ANCHORS, OUTPUT_IDS),
        depth=100,
        inputs=False,
        extra_nodes=("trajset_demo_player",),
    ) as session:
        node, client = session.node, session.client
        track_topic = absolute(target, INPUT_TRACK)
        player = BagPlayer(
            session.extra[0],
            [bag],
            rate=rate,
            topics=[TOPIC_MAP, TOPIC_FOCAL],
            remap={TOPIC_MAP: absolute(target, INPUT_MAP), TOPIC_FOCAL: track_topic},
            wait_for_subscribers=10.0,
            latch_delay=1.0,
        )
        stats = player.play()
        sent = stats.published.get(track_topic, 0)  # answered or dropped (latest state wins)
        wait_until(
            lambda: client.count(OUTPUT_SCENE) + node.inbox.counts.dropped >= sent,
            REPLAY_TIMEOUT_S,
        )
        dropped = node.inbox.counts.dropped
        time.sleep(0.3)  # the last anchors / ids follow the scene message
    with client.lock:
        anchors = client.got[OUTPUT_ANCHORS]
        ids = client.got[OUTPUT_IDS]
        last_anchors = anchors_from_msg(anchors[-1]) if anchors else None
        last_ids = np.asarray(ids[-1].data, dtype=np.int64) if ids else None
    return client.scenes(), last_anchors, last_ids, dropped


def run_demo(cfg: DemoConfig) -> dict[str, Any]:
    """Run the whole demo; returns (and writes) the summary.

    Args:
        cfg: the options.

    Returns:
        The summary written to ``out/summary.json``.
    """
    t_start = time.perf_counter()
    cfg.out.mkdir(parents=True, exist_ok=True)
    data = prepare_data(cfg)

    _log("building scene-specific sets (classify, sample, evaluate, write artifacts)")
    result = build(
        BuildConfig(
            data_root=cfg.out / "data",
            out=cfg.out / "sets",
            sizes=cfg.sizes,
            seed=cfg.seed,
            workers=cfg.workers,
            dac_scenes=cfg.dac_scenes,
            progress=False,
        )
    )
    print(format_summary(result), flush=True)
    manifest_path = cfg.out / "sets" / "manifest.json"
    manifest = load_manifest(manifest_path)

    _log("writing the report (tables 1-4, claims, figures)")
    report_files = write_report(cfg.out / "sets", cfg.out / "report")

    # Replay one real scene (the fixture) through the node; else the first synthetic scene.
    real = data.get("real_scenario")
    scene_dir = (
        Path(real).parent
        if real
        else find_scenarios(cfg.out / "data" / "synth")[0].parquet_path.parent
    )
    files = collect_scenarios([scene_dir])[0]
    bag = convert_scene(files, cfg.out / "bags")
    _log(f"replaying {bag.name} into trajset_node")
    answers, _, ids, dropped = replay_through_node(manifest_path, bag)
    final = answers[-1] if answers else {}
    _log(
        "node answered {} messages; last: scene_type={} set={} kept {}/{} DAC={:.3f} "
        "latency={:.2f} ms".format(
            len(answers),
            final.get("scene_type"),
            final.get("set_name"),
            final.get("k_kept"),
            final.get("k_total"),
            float(final.get("dac") or 0.0),
            float(final.get("latency_ms") or 0.0),
        )
    )

    pictures: list[str] = []
    served = {s.name: s for s in manifest.load_served().values()}  # the node names its set
    vm = VectorMap.from_file(files.map_path)
    track = load_focal_track(files)
    if ids is not None and final.get("set_name") in served:
        ts = served[final["set_name"]]
        placed = to_map_frame(ts.trajectories, track.position_at_current, track.heading_at_current)
        kept = np.zeros(ts.size, dtype=bool)
        kept[ids] = True
        title = (
            f"{files.scenario_id[:8]}: {final['scene_type']}, set {ts.name}, "
            f"kept {int(kept.sum())}/{ts.size} (DAC {kept.mean():.2f})"
        )
        pictures.append(
            str(
                plot_scene(
                    vm,
                    cfg.out / "scene_replayed.png",
                    anchors_map=placed,
                    kept=kept,
                    history=track.positions[:50],
                    future=track.future_map(),
                    title=title,
                )
            )
        )
    evaluation = evaluate_for_demo(
        manifest_path, eval_windows_dir(cfg), cfg.out / "evaluate", cfg.workers
    )
    summary = {
        "evaluate": evaluation,
        "data": data,
        "build": {"sets": len(manifest.sets), "serve": manifest.serve},
        "report": [str(p) for p in report_files],
        "bag": str(bag),
        "node": {"answers": len(answers), "dropped": dropped, "last": final},
        "pictures": pictures,
        "seconds": round(time.perf_counter() - t_start, 1),
    }
    summary_text = json.dumps(summary, indent=2, default=str) + "\n"
    atomic_write_bytes(cfg.out / "summary.json", summary_text.encode())
    _log(f"done in {summary['seconds']} s; summary in {cfg.out / 'summary.json'}")
    return summary
