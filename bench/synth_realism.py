"""Realism of ``trajset synth``: synthetic focal futures against the fixture log's windows.

Usage: ``.venv/bin/python bench/synth_realism.py [--scenes 1500] [--seed 0] [--log DIR]``.

Real side: the fixture sensor log's 110-step vehicle windows at stride 5 (SPEC section 9),
split by track exactly as ``trajset av2 from-sensor-log --min-displacement 5
--split-by-track 0`` splits them (tracks that never move 5 m are dealt into the two halves by
the same seeded rule). The generator defaults are fit on the **tuning** half; the reporting
half's KS statistics are printed only as a check. Features (:mod:`trajset_ros.synth.realism`):
on the moving windows (displacement >= 5 m) the quantiles of speed at t=49, 6 s path length,
heading change and lateral offset at t=109 with a two-sample KS statistic; on all windows the
shares of the speed bins at t=49 (``trajset_ros.evaluate.stats``). The same-run baseline is
the generator of ``--baseline-path`` (the pre-change tree) when given. The last line is one
JSON object.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from _figures import print_figures
from scipy.stats import ks_2samp

from trajset_ros.argoverse.sensor_log import load_sensor_log
from trajset_ros.argoverse.sensor_windows import enumerate_windows, window_rows
from trajset_ros.argoverse.window_split import select_windows, split_tracks
from trajset_ros.core.resources import fixtures_root
from trajset_ros.core.summary import quantiles
from trajset_ros.sets.clusters import ClusterScheme
from trajset_ros.synth import generate_scene
from trajset_ros.synth.realism import (
    DISPLACEMENT_COLUMN,
    FEATURES,
    MOVING_MIN_DISPLACEMENT_M,
    focal_features,
    moving,
)

LOG_ID = "7fab2350-7eaf-3b7e-a39d-6937a4c1bede"
QUANTILES = (5, 10, 25, 50, 75, 90, 95)
STRIDE = 5
MIN_DISPLACEMENT_M = 5.0
SPLIT_SEED = 0


def real_rows(log_dir: Path) -> dict[str, np.ndarray]:
    """(N, 5) feature rows of every stride-5 window, per part (``tuning``, ``reporting``)."""
    log = load_sensor_log(log_dir)
    windows = enumerate_windows(log, STRIDE)
    movers = {w.track_id for w in select_windows(log, windows, MIN_DISPLACEMENT_M)}
    split = split_tracks(movers, SPLIT_SEED)  # the from-sensor-log split
    rest = split_tracks({w.track_id for w in windows} - movers, SPLIT_SEED)
    tuning = set(split.tuning) | set(rest.tuning)
    out: dict[str, list[np.ndarray]] = {"tuning": [], "reporting": []}
    for w in windows:
        f = window_rows(log, w).tracks[0]
        part = "tuning" if w.track_id in tuning else "reporting"
        out[part].append(focal_features(f.positions, f.headings, f.velocities))
    return {k: np.asarray(v) for k, v in out.items()}


def synth_rows(scenes: int, seed: int) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """(N, 5) feature rows and the sidecars of scenes 0..N-1 of ``seed`` (this tree)."""
    rows, metas, extents = [], [], []
    for i in range(scenes):
        sc = generate_scene(seed, i)
        st = sc.focal.states
        rows.append(focal_features(st.positions, st.headings, st.velocities))
        metas.append(sc.meta)
        pts = np.vstack([ln.centerline for ln in sc.vector_map.lanes.values()])
        extents.append(np.sort(pts.max(axis=0) - pts.min(axis=0)))
    ext = np.asarray(extents)
    for m, e in zip(metas, ext, strict=True):
        m["_extent"] = e.tolist()
    return np.asarray(rows), metas


def speed_bins(rows: np.ndarray) -> list[str | None]:
    """Each row's speed bin at t=49 (the default scheme's ``ClusterScheme.speed_bin``)."""
    scheme = ClusterScheme()
    return [scheme.speed_bin(float(v)) for v in rows[:, 0]]


def bin_shares(rows: np.ndarray) -> list[float]:
    """Share of rows per speed bin at t=49."""
    bins = speed_bins(rows)
    return [round(bins.count(b) / max(1, len(rows)), 3) for b in ClusterScheme().bin_labels]


def _ks_columns(
    real: np.ndarray, synth: np.ndarray, columns: dict[str, int]
) -> dict[str, dict[str, Any]]:
    """Quantiles of both sides and the two-sample KS statistic per named column."""
    out: dict[str, dict[str, Any]] = {}
    for name, j in columns.items():
        ks = ks_2samp(real[:, j], synth[:, j])
        out[name] = {
            "real_q": quantiles(real[:, j], QUANTILES).round(2).tolist(),
            "synth_q": quantiles(synth[:, j], QUANTILES).round(2).tolist(),
            "ks": round(float(ks.statistic), 3),
            "p": round(float(ks.pvalue), 4),
        }
    return out


def compare(real: np.ndarray, synth: np.ndarray) -> dict[str, dict[str, Any]]:
    """Quantiles and the KS statistic per feature on the moving rows."""
    return _ks_columns(moving(real), moving(synth), {n: j for j, n in enumerate(FEATURES)})


_BASELINE_CODE = """
import sys, numpy as np
from trajset_ros.synth import generate_scene
pos, hd, vel, ext = [], [], [], []
for i in range(int(sys.argv[2])):
    sc = generate_scene(int(sys.argv[3]), i)
    st = sc.focal.states
    pos.append(st.positions); hd.append(st.headings); vel.append(st.velocities)
    pts = np.vstack([ln.centerline for ln in sc.vector_map.lanes.values()])
    ext.append(np.sort(pts.max(axis=0) - pts.min(axis=0)))
np.savez(sys.argv[1], positions=pos, headings=hd, velocities=vel, extent=ext)
"""


def _baseline(path: str, scenes: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Feature rows and map extents of the generator in another tree (the pre-change one)."""
    with tempfile.TemporaryDirectory(prefix="synth_realism_") as tmp:
        out = Path(tmp) / "base.npz"
        subprocess.run(
            [sys.executable, "-c", _BASELINE_CODE, str(out), str(scenes), str(seed)],
            env=dict(os.environ, PYTHONPATH=path),
            cwd=path,
            check=True,
        )
        z = np.load(out)
        rows = np.asarray(
            [
                focal_features(*a)
                for a in zip(z["positions"], z["headings"], z["velocities"], strict=True)
            ]
        )
        return rows, z["extent"]


def compare_standing(real: np.ndarray, synth: np.ndarray) -> dict[str, dict[str, Any]]:
    """Path length and displacement of the non-moving rows (displacement < 5 m)."""
    rs = real[real[:, DISPLACEMENT_COLUMN] < MOVING_MIN_DISPLACEMENT_M]
    ss = synth[synth[:, DISPLACEMENT_COLUMN] < MOVING_MIN_DISPLACEMENT_M]
    return _ks_columns(rs, ss, {"path_6s_m": 1, "displacement_6s_m": DISPLACEMENT_COLUMN})


def _print_table(title: str, cmp: dict[str, dict[str, Any]]) -> None:
    print(f"\n{title}  (quantiles {', '.join(f'p{q}' for q in QUANTILES)})")
    for name, d in cmp.items():
        print(f"  {name:22s} real  {d['real_q']}")
        print(f"  {'':22s} synth {d['synth_q']}   KS {d['ks']:.3f} (p {d['p']:.3g})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenes", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--log", type=Path, default=None, help="sensor log folder")
    ap.add_argument("--baseline-path", default=None, help="tree of the pre-change generator")
    args = ap.parse_args()
    log_dir = args.log or fixtures_root() / "sensor" / LOG_ID
    real = real_rows(log_dir)
    synth, metas = synth_rows(args.scenes, args.seed)
    labels = list(ClusterScheme().bin_labels)
    tun = compare(real["tuning"], synth)
    rep = compare(real["reporting"], synth)
    n_mov = {k: len(moving(v)) for k, v in real.items()}
    print(f"real: tuning {len(real['tuning'])} windows ({n_mov['tuning']} moving), reporting")
    print(f"      {len(real['reporting'])} ({n_mov['reporting']} moving); synth: {len(synth)}")
    print(f"      scenes ({len(moving(synth))} moving), seed {args.seed}")
    _print_table("moving windows, tuning half (fit here)", tun)
    standing = compare_standing(real["tuning"], synth)
    _print_table("non-moving windows (displacement < 5 m), tuning half", standing)
    print("\nKS against the reporting half (check only, not tuned on):")
    print("  " + ", ".join(f"{k} {v['ks']:.3f}" for k, v in rep.items()))
    shares = {
        "real_tuning": bin_shares(real["tuning"]),
        "real_reporting": bin_shares(real["reporting"]),
        "synth": bin_shares(synth),
    }
    print(f"\nspeed-bin shares at t=49, all windows ({', '.join(labels)}):")
    for k, v in shares.items():
        print(f"  {k:15s} {v}")
    enters = np.array([bool(m["enters_intersection"]) for m in metas])
    bins = np.asarray(speed_bins(synth), dtype=object)
    per_bin = {
        lab: {
            "intersection": int((enters & (bins == lab)).sum()),
            "other": int((~enters & (bins == lab)).sum()),
        }
        for lab in labels
    }
    print(f"\nsynthetic scenes per speed bin (enters intersection / not): {per_bin}")
    maneuvers: dict[str, int] = {}
    for m in metas:
        maneuvers[m["maneuver"]] = maneuvers.get(m["maneuver"], 0) + 1
    print(f"maneuvers: {dict(sorted(maneuvers.items()))}")
    ext = np.asarray([m["_extent"] for m in metas])
    extent = {
        "median_short_m": round(float(np.median(ext[:, 0])), 1),
        "median_long_m": round(float(np.median(ext[:, 1])), 1),
    }
    print(f"map centerline extent (short x long side), median: {extent}")
    result: dict[str, Any] = {
        "bench": "synth_realism",
        "scenes": args.scenes,
        "seed": args.seed,
        "real_windows": {k: len(v) for k, v in real.items()},
        "real_moving": n_mov,
        "synth_moving": len(moving(synth)),
        "tuning": tun,
        "standing": standing,
        "reporting_ks": {k: v["ks"] for k, v in rep.items()},
        "speed_bin_labels": labels,
        "speed_bin_shares": shares,
        "synth_per_bin": per_bin,
        "maneuvers": maneuvers,
        "map_extent": extent,
    }
    if args.baseline_path:
        brows, bext = _baseline(args.baseline_path, args.scenes, args.seed)
        bcmp = compare(real["tuning"], brows)
        print("\nbaseline generator (same run), moving windows, tuning half:")
        print("  " + ", ".join(f"{k} KS {v['ks']:.3f}" for k, v in bcmp.items()))
        brep = compare(real["reporting"], brows)
        print(
            "  reporting half (check): " + ", ".join(f"{k} {v['ks']:.3f}" for k, v in brep.items())
        )
        print(f"  speed-bin shares {bin_shares(brows)}")
        print(f"  map extent median {np.median(bext, axis=0).round(1).tolist()}")
        result["baseline"] = {
            "name": f"generator at {args.baseline_path}",
            "tuning_ks": {k: v["ks"] for k, v in bcmp.items()},
            "tuning_q": {k: v["synth_q"] for k, v in bcmp.items()},
            "reporting_ks": {k: v["ks"] for k, v in brep.items()},
            "speed_bin_shares": bin_shares(brows),
            "map_extent": np.median(bext, axis=0).round(1).tolist(),
        }
    print_figures(result)


if __name__ == "__main__":
    main()
