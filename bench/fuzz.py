"""Hypothesis fuzz of hostile input over every target (issue 16): exceptions and wrong answers.

Targets (:mod:`support.fuzz_targets`): map JSON through ``VectorMap.from_json`` and
``AnchorService.load_map_json`` (star and overlapping-squares drivable areas among them),
manifests through ``load_manifest(folder).load_served()``, Odometry-shaped track states through
``AnchorService.answer`` (denormal quaternions among them), damaged MCAP bytes and compression
bombs through ``open_bag``, renamed copies of a build scene through the provenance check. A
case counts as an exception when it raises an error outside the target's
documented type, and as a wrong valid answer when it is accepted although it must be refused
or a valid answer is wrong (:mod:`support.fuzz`).

    python bench/fuzz.py [--cases N] [--seed S] [--only TARGET ...]

``--cases`` is the total over the targets (default 10,000), split evenly (rounded up). Prints a
line per target, then the JSON summary as the last line.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from _figures import print_figures

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.fuzz import scratch_dir
from support.fuzz_targets import TARGETS, build_targets

DEFAULT_CASES = 10_000


def main(argv: list[str] | None = None) -> int:
    """Run the fuzz; print per-target counts and the JSON summary last."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--cases", type=int, default=DEFAULT_CASES, help="total cases")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", nargs="+", choices=TARGETS, default=None)
    args = parser.parse_args(argv)
    names = args.only or list(TARGETS)
    per_target = max(1, -(-args.cases // len(names)))  # at least --cases in all
    from support.fuzz import run_target

    folder = scratch_dir()
    summary: dict[str, object] = {"seed": args.seed, "targets": {}}
    try:
        targets = build_targets(folder)
        total = exceptions = wrong = 0
        for name in names:
            strategy, check = targets[name]
            t0 = time.perf_counter()
            report = run_target(name, strategy, check, per_target, seed=args.seed)
            wall = time.perf_counter() - t0
            total += report.cases
            exceptions += report.exceptions
            wrong += report.wrong_valid
            doc = report.to_dict() | {"wall_s": round(wall, 2)}
            summary["targets"][name] = doc  # type: ignore[index]
            print(
                f"{name:<14} cases {report.cases:>6}  exceptions {report.exceptions:>5}  "
                f"wrong valid {report.wrong_valid:>5}  ({wall:.1f} s)",
                flush=True,
            )
            for kind, examples in report.examples.items():
                for ex in examples[:2]:
                    print(f"    {kind}: {ex[:200]}", flush=True)
        summary |= {"cases": total, "exceptions": exceptions, "wrong_valid": wrong}
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print_figures(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
