"""Compare two ``trajset build`` output folders set by set.

For each set (``*.npz`` in either folder): whether its ``trajectories`` are byte-identical
(sha256 of the array), which metadata keys differ (dotted paths, e.g.
``metrics.dac.intersection.mean``), and the largest absolute change of a DAC value (mean or
standard error). Then the manifests' differing keys, and a summary line.

Usage: ``python bench/compare_builds.py OLD_SETS_DIR NEW_SETS_DIR [--json]``. Exit code 0 when
every set is in both folders with identical trajectories, else 1.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np


def read_set(path: Path) -> tuple[str, dict[str, Any]]:
    """sha256 of the trajectories array (C order, as stored) and the metadata of a set file."""
    with np.load(path, allow_pickle=False) as npz:
        traj = np.ascontiguousarray(npz["trajectories"])
        meta = json.loads(str(npz["metadata"]))
    header = f"{traj.dtype.str}{traj.shape}".encode()  # a reshaped or recast array differs
    return hashlib.sha256(header + traj.tobytes()).hexdigest(), meta


def flatten(doc: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts as ``{dotted.key: leaf}`` (lists are leaves)."""
    if isinstance(doc, dict):
        out: dict[str, Any] = {}
        for k, v in doc.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: doc}


def differing_keys(a: Any, b: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ; ``+key`` / ``-key`` for a key only the new / old has."""
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return [] if a == b else [prefix]
    out: list[str] = []
    for k in sorted(a.keys() | b.keys()):
        path = f"{prefix}.{k}" if prefix else str(k)
        if k not in a:
            out.append(f"+{path}")
        elif k not in b:
            out.append(f"-{path}")
        else:
            out.extend(differing_keys(a[k], b[k], path))
    return out


def is_dac_key(key: str) -> bool:
    """Whether a dotted metadata key is a DAC figure (``metrics.dac.<cluster>.<stat>``)."""
    return key.startswith("metrics.dac.")


def max_dac_change(a: dict[str, Any], b: dict[str, Any]) -> float:
    """Largest |new - old| over the DAC means and standard errors both sides have."""
    fa, fb = flatten(a), flatten(b)
    best = 0.0
    for k in fa.keys() & fb.keys():
        if is_dac_key(k) and k.rsplit(".", 1)[-1] in ("mean", "se"):
            va, vb = fa[k], fb[k]
            numbers = isinstance(va, int | float) and isinstance(vb, int | float)
            if numbers and math.isfinite(va) and math.isfinite(vb):
                best = max(best, abs(float(vb) - float(va)))
    return best


def compare(old: Path, new: Path) -> dict[str, Any]:
    """The comparison of two set folders (see the module docstring)."""
    names = sorted({p.name for p in old.glob("*.npz")} | {p.name for p in new.glob("*.npz")})
    sets: dict[str, Any] = {}
    for name in names:
        po, pn = old / name, new / name
        if not (po.is_file() and pn.is_file()):
            sets[name] = {"only_in": str(old if po.is_file() else new)}
            continue
        (ho, mo), (hn, mn) = read_set(po), read_set(pn)
        sets[name] = {
            "sha256_equal": ho == hn,
            "metadata_keys_differing": differing_keys(mo, mn),
            "max_abs_dac_change": max_dac_change(mo, mn),
        }
    manifest: list[str] = []
    mo_path, mn_path = old / "manifest.json", new / "manifest.json"
    if mo_path.is_file() and mn_path.is_file():
        manifest = differing_keys(json.loads(mo_path.read_text()), json.loads(mn_path.read_text()))
    both = [s for s in sets.values() if "only_in" not in s]
    keys = {k for s in both for k in s["metadata_keys_differing"]}
    key_kinds = sorted({"metrics.dac.*" if is_dac_key(k) else k for k in keys})
    return {
        "old": str(old),
        "new": str(new),
        "sets": sets,
        "manifest_keys_differing": manifest,
        "summary": {
            "sets": len(names),
            "in_both": len(both),
            "sha256_equal": sum(s["sha256_equal"] for s in both),
            "metadata_keys_differing": key_kinds,
            "max_abs_dac_change": max((s["max_abs_dac_change"] for s in both), default=0.0),
        },
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("old", type=Path, metavar="OLD_SETS_DIR")
    p.add_argument("new", type=Path, metavar="NEW_SETS_DIR")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")
    args = p.parse_args(argv)
    for d in (args.old, args.new):
        if not d.is_dir():
            print(f"compare_builds: {d}: not a folder", file=sys.stderr)
            return 2
    report = compare(args.old, args.new)
    s = report["summary"]
    ok = s["sets"] == s["in_both"] == s["sha256_equal"]
    if args.json:
        print(json.dumps(report, indent=2, sort_keys=True))
        return 0 if ok else 1
    for name, r in report["sets"].items():
        if "only_in" in r:
            print(f"{name}: only in {r['only_in']}")
            continue
        keys = r["metadata_keys_differing"]
        dac = [k for k in keys if is_dac_key(k)]
        other = [k for k in keys if not is_dac_key(k)]
        print(
            f"{name}: sha256 {'equal' if r['sha256_equal'] else 'DIFFERENT'}; "
            f"metadata differs in {len(dac)} DAC key(s)"
            f"{' and ' + ', '.join(other) if other else ''}; "
            f"max |DAC change| {r['max_abs_dac_change']:.6f}"
        )
    print(f"manifest keys differing: {', '.join(report['manifest_keys_differing']) or 'none'}")
    print(
        f"summary: {s['sets']} sets, {s['in_both']} in both, {s['sha256_equal']} with equal "
        f"trajectories sha256; metadata keys differing: "
        f"{', '.join(s['metadata_keys_differing']) or 'none'}; "
        f"largest |DAC change| {s['max_abs_dac_change']:.6f}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
