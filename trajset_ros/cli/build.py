"""``trajset build`` and ``trajset report``: the offline builder's command line."""

from __future__ import annotations

import argparse
import errno
import os
import sys
from pathlib import Path
from typing import Any, Final

from trajset_ros.build.builder import build, format_summary
from trajset_ros.build.config import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_DAC_SCENES,
    DEFAULT_HOLDOUT_SHARE,
    DEFAULT_RANDOM_SEEDS,
    DEFAULT_TAUS,
    BuildConfig,
    BuildConfigError,
)
from trajset_ros.build.outdir import OutputBusyError
from trajset_ros.cli.argtypes import flag_error
from trajset_ros.cli.classifier_args import add_classifier_args, classifier_settings
from trajset_ros.cli.main import describe_os_error
from trajset_ros.dac.raster import DEFAULT_RESOLUTION_M
from trajset_ros.sets.clusters import (
    DEFAULT_SCHEME,
    DEFAULT_SPEED_EDGES_MPS,
    SCHEMES,
    ClusterScheme,
    ClusterSchemeFieldError,
)
from trajset_ros.sets.registry import DEFAULT_SAMPLERS, SAMPLERS, SET_SIZES
from trajset_ros.sets.samplers import DEFAULT_COVER_EPS_M


def register(subparsers: Any) -> None:
    """Add ``build`` and ``report`` to the ``trajset`` command line.

    Args:
        subparsers: the ``add_subparsers`` object of the top-level parser.
    """
    p = subparsers.add_parser(
        "build",
        help="AV2 scenes -> scene-specific anchor set artifacts (resumable)",
        description=(
            "Scan and classify every scenario under DATA_ROOT, sample sets per cluster, "
            "sampler and size, evaluate them and write set artifacts and manifest.json to "
            "SETS_DIR. A killed run started again reuses its finished stages."
        ),
    )
    p.add_argument("data_root", type=Path, metavar="DATA_ROOT", help="AV2 forecasting root")
    p.add_argument("--out", type=Path, required=True, metavar="SETS_DIR", help="output folder")
    p.add_argument("--sizes", type=int, nargs="+", default=list(SET_SIZES), metavar="K")
    p.add_argument(
        "--samplers",
        nargs="+",
        default=list(DEFAULT_SAMPLERS),
        choices=list(SAMPLERS),
        metavar="NAME",
        help=f"of {', '.join(SAMPLERS)} (default: {' '.join(DEFAULT_SAMPLERS)})",
    )
    p.add_argument("--taus", type=float, nargs="+", default=list(DEFAULT_TAUS), metavar="M")
    p.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local processes (default: all cores; 1 = no pool)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--dac-scenes",
        type=int,
        default=DEFAULT_DAC_SCENES,
        metavar="N",
        help=f"scenes sampled per cluster for DAC (default {DEFAULT_DAC_SCENES})",
    )
    p.add_argument("--dac-resolution", type=float, default=DEFAULT_RESOLUTION_M, metavar="M")
    p.add_argument("--covernet-eps", type=float, default=DEFAULT_COVER_EPS_M, metavar="M")
    p.add_argument(
        "--kmeans-anchors",
        choices=("medoid", "centroid"),
        default="medoid",
        help="kmeans sets: each cluster's ADE-medoid, a real future (default), or its centroid",
    )
    p.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, metavar="N")
    p.add_argument(
        "--holdout-share",
        type=float,
        default=DEFAULT_HOLDOUT_SHARE,
        metavar="S",
        help=(
            "seeded share of each scene type's scenes kept out of sampling, scored as the "
            f"out-of-sample column (default {DEFAULT_HOLDOUT_SHARE}; 0 = the paper's "
            "all-in-sample build)"
        ),
    )
    p.add_argument(
        "--random-seeds",
        type=int,
        default=DEFAULT_RANDOM_SEEDS,
        metavar="N",
        help=(
            "Ran-Samp draws per cluster and size; the seed of lowest in-sample LB.minADE is "
            "kept, as in the paper, and shared by its random-threshold and rids sets "
            f"(default {DEFAULT_RANDOM_SEEDS})"
        ),
    )
    p.add_argument(
        "--clusters",
        choices=list(SCHEMES),
        default=DEFAULT_SCHEME,
        help=(
            "speed: speed bin at t=49 alone, every scene type (default: it serves real windows "
            "best, docs/evaluate.md); state: scene type x speed bin; paper: the paper's two "
            "clusters (M_0 non-intersection, M_1 intersection); maneuver: speed bin x the turns "
            "Algorithm 1's goal lanes allow (docs/scene_keys.md)"
        ),
    )
    p.add_argument(
        "--speed-bins",
        type=float,
        nargs="+",
        default=list(DEFAULT_SPEED_EDGES_MPS),
        metavar="MPS",
        help=(
            "inner speed bin edges of --clusters speed/state/maneuver, m/s (default "
            f"{' '.join(f'{e:g}' for e in DEFAULT_SPEED_EDGES_MPS)}: 0-1, 1-5, 5-10, 10-15, 15+)"
        ),
    )
    p.add_argument("--force", action="store_true", help="replace artifacts of another version")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="Dask distributed scheduler address (needs dask/distributed installed)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_classifier_args(p)
    p.set_defaults(func=run_build)

    r = subparsers.add_parser(
        "report",
        help="paper-style tables, figures and claims of a build",
        description="Tables 1-4 (Markdown, CSV), figures (PNG) and a claims table.",
    )
    r.add_argument("sets_dir", type=Path, metavar="SETS_DIR")
    r.add_argument("--out", type=Path, required=True, metavar="REPORT_DIR")
    r.set_defaults(func=run_report)


BUILD_FLAGS: Final[dict[str, str]] = {
    "sizes": "--sizes",
    "samplers": "--samplers",
    "taus": "--taus",
    "workers": "--workers",
    "dac_scenes": "--dac-scenes",
    "dac_resolution_m": "--dac-resolution",
    "covernet_eps_m": "--covernet-eps",
    "chunk_size": "--chunk-size",
    "holdout_share": "--holdout-share",
    "random_seeds": "--random-seeds",
    "kmeans_anchors": "--kmeans-anchors",
    "scheme": "--clusters",
    "speed_edges_mps": "--speed-bins",
}
"""``BuildConfig`` / ``ClusterScheme`` field -> the ``trajset build`` flag that sets it."""


def run_build(args: argparse.Namespace) -> int:
    """Run ``trajset build``."""
    try:
        config = BuildConfig(
            data_root=args.data_root,
            out=args.out,
            sizes=tuple(args.sizes),
            samplers=tuple(dict.fromkeys(args.samplers)),
            taus=tuple(dict.fromkeys(args.taus)),
            seed=args.seed,
            workers=args.workers,
            dac_scenes=args.dac_scenes,
            dac_resolution_m=args.dac_resolution,
            covernet_eps_m=args.covernet_eps,
            kmeans_anchors=args.kmeans_anchors,
            chunk_size=args.chunk_size,
            classifier=classifier_settings(args),
            holdout_share=args.holdout_share,
            random_seeds=args.random_seeds,
            clusters=ClusterScheme.named(args.clusters, tuple(args.speed_bins)),
            scheduler=args.scheduler,
            force=args.force,
            progress=not args.no_progress,
        )
    except (BuildConfigError, ClusterSchemeFieldError) as exc:  # name the flag, not the field
        raise flag_error(exc, BUILD_FLAGS) from None
    try:
        result = build(config)
    except OutputBusyError as exc:
        print(f"trajset build: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # nothing half-written is left as good
        print(f"trajset build: error: {describe_build_os_error(exc)}", file=sys.stderr)
        return 1 if exc.errno in _RESUMABLE_ERRNOS else 2
    print(format_summary(result))
    return 0


_RESUMABLE_ERRNOS: Final[frozenset[int]] = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EINTR}
)
"""OSError numbers a rerun can get past once the cause is gone (space, a file-size limit)."""


def describe_build_os_error(exc: OSError) -> str:
    """One honest line: what failed, and a resume hint only where a rerun can help.

    A full disk or a file-size limit: finished stages are cached, so free space (raise the
    limit) and run again. A permission, an ``--out`` that is a file, a read-only file system:
    a rerun meets the same fault, so the line names the path and no hint.
    """
    what = describe_os_error(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return f"{what}; free some space and run again: finished stages are cached"
    if exc.errno == errno.EFBIG:
        return f"{what}; raise the file-size limit and run again: finished stages are cached"
    if exc.errno in _RESUMABLE_ERRNOS:
        return f"{what}; finished stages are cached, run again to resume"
    return what


def run_report(args: argparse.Namespace) -> int:
    """Run ``trajset report``."""
    from trajset_ros.report.writer import write_report

    written = write_report(args.sets_dir, args.out)
    for path in written:
        print(path)
    print(f"report: {len(written)} files in {args.out}", file=sys.stderr)
    return 0
