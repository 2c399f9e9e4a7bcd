"""The picture of docs/pruning.md: a parked car off the drivable area, before and after.

Takes the first window of ``--windows`` (the tuning part: the picture is no reporting figure)
whose focal vehicle stands (future displacement under 1 m) and whose default answer is
``off_road_unpruned``, answers it with the serving core twice (issue 17's rule: margin 2 m,
``min_kept`` 100, off-road agents pruned like any other; and the node's default rule), and
draws both with ``report.scene_plot.plot_scene`` side by side: kept anchors blue, pruned red,
the observed track black, the true future green. Prints the two answers' figures and, last,
one JSON line.

Usage: .venv/bin/python bench/prune_picture.py --manifest SETS/manifest.json --windows OUT/tuning
       [--out docs/images/prune_parked.png]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from _figures import print_figures

ROOT = Path(__file__).resolve().parents[1]


def _answer(scene: Any, manifest: Path, settings: Any) -> tuple[Any, Any]:
    from trajset_ros.serve.anchor_service import AnchorService
    from trajset_ros.serve.query import TrackQuery

    svc = AnchorService.from_manifest(manifest, settings)
    svc.install_map(svc.build_map_state(scene.vector_map))
    q = TrackQuery(
        track_id=scene.track_id,
        frame_id=settings.map_frame,
        stamp_ns=scene.stamp_ns,
        x=float(scene.position[0]),
        y=float(scene.position[1]),
        yaw=float(scene.yaw),
        speed=scene.speed,
    )
    return svc, svc.answer(q)


def main() -> int:
    """Find the window, answer it both ways, draw the picture, print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manifest", type=Path, required=True)
    ap.add_argument("--windows", type=Path, required=True)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "prune_parked.png")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from trajset_ros.argoverse.scenarios import load_focal_track
    from trajset_ros.core.atomic_io import atomic_write_bytes
    from trajset_ros.dac.modes import DAC_MODE_OFF_ROAD_UNPRUNED
    from trajset_ros.dac.placement import place_set
    from trajset_ros.evaluate.scenes import av2_scene_refs
    from trajset_ros.report.scene_plot import plot_scene
    from trajset_ros.serve.settings import ServiceSettings

    old = ServiceSettings(dac_margin_m=2.0, dac_min_kept=100, dac_off_road_unpruned=False)
    new = ServiceSettings()
    for ref in av2_scene_refs([args.windows]):
        scene = ref.load()
        if float(np.hypot(*(scene.future[-1] - scene.position))) >= 1.0:
            continue
        _, after = _answer(scene, args.manifest, new)
        if after.dac_mode == DAC_MODE_OFF_ROAD_UNPRUNED:
            break
    else:
        print(f"prune_picture: error: {args.windows}: no standing off-road window", file=sys.stderr)
        return 1
    _, before = _answer(scene, args.manifest, old)
    history = load_focal_track(ref.path).positions[:50]
    figures: dict[str, Any] = {"bench": "prune_picture", "window": scene.scenario_id}
    with tempfile.TemporaryDirectory() as tmp:
        panels = []
        for name, res in (("before", before), ("after", after)):
            placed = place_set(res.local_set, *res.pose)
            kept = np.zeros(res.k_total, dtype=bool)
            kept[res.anchor_ids] = True
            d = np.linalg.norm(placed[res.anchor_ids] - scene.future[None], axis=2).mean(axis=1)
            figures[name] = {
                "dac_mode": res.dac_mode,
                "kept": res.k_kept,
                "k_total": res.k_total,
                "min_ade_m": round(float(d.min()), 3),
            }
            title = (
                f"{'issue 17 rule' if name == 'before' else 'default rule'}: {res.dac_mode}, "
                f"{res.k_kept} of {res.k_total} kept, minADE {d.min():.2f} m"
            )
            png = Path(tmp) / f"{name}.png"
            plot_scene(
                scene.vector_map,
                png,
                anchors_map=placed,
                kept=kept,
                history=history,
                future=scene.future,
                title=title,
                view_radius_m=40.0,
            )
            panels.append(plt.imread(png))
        fig, axes = plt.subplots(1, 2, figsize=(16, 8))
        for ax, img in zip(axes, panels, strict=True):
            ax.imshow(img)
            ax.axis("off")
        fig.suptitle(
            f"A parked car off the drivable area (sensor-log window {scene.scenario_id[:18]}...): "
            "kept anchors blue, pruned red, observed track black, true future green",
            fontsize=11,
        )
        fig.tight_layout()
        out = Path(tmp) / "both.png"
        fig.savefig(out, dpi=90, metadata={"Software": None})
        plt.close(fig)
        atomic_write_bytes(args.out, out.read_bytes())
    for name in ("before", "after"):
        f = figures[name]
        print(
            f"{name}: {f['dac_mode']}, {f['kept']} of {f['k_total']} kept, "
            f"minADE {f['min_ade_m']} m"
        )
    print(f"wrote {args.out}")
    print_figures(figures)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
