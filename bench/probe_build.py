"""Hostile and careless probes of ``trajset build`` and of the set artifacts (issue 16).

Each probe tries cases a careless or hostile user would, and counts crashes (a traceback or an
exception outside the documented error type), hangs (a timeout), wrong outputs (a success that
is not one, a set served from outside its folder, a damaged cache used silently) and data lost
(a file the build did not write gone or changed, a good manifest gone). Items: 1 foreign
files, 3 concurrent builds, 4 damaged cache, 5 stray temp files, 11 manifest paths, 12
malformed manifests and set files, 16 a map without drivable area.

Usage: ``python bench/probe_build.py [--code DIR] [--fuzz 2000]``; ``--code`` is the checkout
whose ``trajset_ros`` is probed (default: this one; e.g. the pre-change code for the "before"
row). The last line printed is one JSON object with every row.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from _figures import print_figures

REPO = Path(__file__).resolve().parents[1]
SIZES = ["--sizes", "4", "8", "--samplers", "random", "rids", "--taus", "0.2"]
BUILD_OPTS = [*SIZES, "--dac-scenes", "3", "--workers", "1", "--no-progress", "--chunk-size", "8"]


class Probe:
    """Counts of one probe."""

    def __init__(self, item: str, title: str) -> None:
        self.item, self.title = item, title
        self.cases = self.crashes = self.hangs = self.wrong = self.lost = 0
        self.notes: list[str] = []

    def row(self) -> dict[str, Any]:
        return {
            "item": self.item,
            "probe": self.title,
            "cases": self.cases,
            "crashes": self.crashes,
            "hangs": self.hangs,
            "wrong_outputs": self.wrong,
            "data_lost": self.lost,
            "notes": self.notes[:4],
        }


class Env:
    """The code under test and a small dataset."""

    def __init__(self, code: Path, work: Path) -> None:
        self.code, self.work = code, work
        self.env = dict(os.environ, PYTHONPATH=str(code))
        self.data = work / "data"
        self._n = 0

    def cli(self, *args: str, timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "trajset_ros.cli", *args],
            capture_output=True,
            text=True,
            env=self.env,
            timeout=timeout,
            cwd=self.work,
        )

    def popen(self, *args: str) -> subprocess.Popen[str]:
        return subprocess.Popen(
            [sys.executable, "-m", "trajset_ros.cli", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=self.env,
            cwd=self.work,
        )

    def build(self, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
        return self.cli("build", str(self.data), "--out", str(out), *BUILD_OPTS, *extra)

    def fresh(self, name: str) -> Path:
        self._n += 1
        return self.work / f"{name}_{self._n}"

    def python(self, code: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=self.env,
            timeout=timeout,
            cwd=self.work,
        )


def traceback_in(proc: subprocess.CompletedProcess[str]) -> bool:
    return "Traceback (most recent call last)" in proc.stderr


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else ""


def set_digests(out: Path) -> dict[str, str]:
    return {p.name: digest(p) for p in sorted(out.glob("*.npz"))}


def probe_foreign_files(e: Env, reference: dict[str, str]) -> Probe:
    pr = Probe("1", "build deletes files it did not write")
    import numpy as np

    cases: list[tuple[str, Callable[[Path], None], tuple[str, ...]]] = [
        ("weights.npz", lambda p: np.savez(p, w=np.arange(10.0)), ()),
        ("notes.npz", lambda p: p.write_bytes(os.urandom(3000)), ()),
        ("weights.npz", lambda p: np.savez(p, w=np.arange(10.0)), ("--force",)),
    ]
    for name, make, extra in cases:
        out = e.fresh("foreign")
        out.mkdir()
        make(out / name)
        if extra:
            (out / "manifest.json").write_text('{"format_version": 0, "sets": {}, "serve": {}}')
        before = digest(out / name)
        pr.cases += 1
        proc = e.build(out, *extra)
        pr.crashes += traceback_in(proc)
        if digest(out / name) != before:
            pr.lost += 1
            pr.notes.append(
                f"{name}{' ' + extra[0] if extra else ''}: gone, exit {proc.returncode}"
            )
    # A set file of another build (valid, same format), not one this build writes.
    out = e.fresh("foreign")
    out.mkdir()
    src = e.work / "ref" / sorted(reference)[0]
    shutil.copy(src, out / "from_elsewhere.npz")
    before = digest(out / "from_elsewhere.npz")
    pr.cases += 1
    proc = e.build(out)
    pr.crashes += traceback_in(proc)
    if digest(out / "from_elsewhere.npz") != before:
        pr.lost += 1
        pr.notes.append(f"a set of another build: gone, exit {proc.returncode}")
    return pr


def probe_concurrent(e: Env, trials: int) -> Probe:
    pr = Probe("3", "two builds into one --out at once")
    for _ in range(trials):
        out = e.fresh("concurrent")
        a = e.popen("build", str(e.data), "--out", str(out), *BUILD_OPTS)
        b = e.popen("build", str(e.data), "--out", str(out), *BUILD_OPTS[:1], "5", *BUILD_OPTS[3:])
        procs = [(a, "k4 k8"), (b, "k5")]
        results = []
        for p, label in procs:
            try:
                _, err = p.communicate(timeout=600)
            except subprocess.TimeoutExpired:
                p.kill()
                pr.hangs += 1
                continue
            results.append((p.returncode, err, label))
        pr.cases += 1
        pr.crashes += sum("Traceback (most recent" in err for _, err, _ in results)
        ok = [label for rc, _, label in results if rc == 0]
        manifest = out / "manifest.json"
        listed = set()
        if manifest.is_file():
            listed = set(json.loads(manifest.read_text())["sets"])
        # Every build that reported success must find its sets in the folder.
        for label in ok:
            want = {"k5"} if label == "k5" else {"k4", "k8"}
            have = {n.rsplit("-", 1)[1] for n in listed}
            if not want <= have:
                pr.wrong += 1
                pr.lost += 1
                pr.notes.append(f"both exit 0; the {label} build's sets are gone")
        refused = [err for rc, err, _ in results if rc != 0]
        if refused and not any("another trajset build" in r for r in refused):
            pr.notes.append(f"refusal without a clear message: {refused[0][-200:]}")
    return pr


def _scan_dir(out: Path) -> Path:
    return next(p for p in (out / ".trajset_build" / "scan").iterdir() if p.is_dir())


def _sample_dir(out: Path) -> Path:
    return next(p for p in (out / ".trajset_build" / "sample").iterdir() if p.is_dir())


def probe_damaged_cache(e: Env, reference: dict[str, str]) -> Probe:
    pr = Probe("4", "damaged or tampered stage cache")
    import numpy as np

    def truncate_tfull(out: Path) -> None:
        p = _scan_dir(out) / "tfull_all.npy"
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])

    def garble_parquet(out: Path) -> None:
        p = _scan_dir(out) / "scenes.parquet"
        data = bytearray(p.read_bytes())
        data[len(data) // 2 : len(data) // 2 + 64] = os.urandom(64)
        p.write_bytes(bytes(data))

    def tamper_tfull(out: Path) -> None:
        p = _scan_dir(out) / "tfull_all.npy"
        arr = np.load(p)
        np.save(p, (arr * 0.5).astype(arr.dtype))

    def tamper_sample(out: Path) -> None:
        d = _sample_dir(out)
        victim = sorted(d.glob("all-random-k4.npz"))[0]
        with np.load(victim) as npz:
            arrays = {k: npz[k] for k in npz.files}
        arrays["indices"] = np.arange(len(arrays["indices"]), dtype=np.int64)
        np.savez(victim, **arrays)

    def short_parquet(out: Path) -> None:
        import pyarrow.parquet as pq

        p = _scan_dir(out) / "scenes.parquet"
        table = pq.read_table(p)
        pq.write_table(table.slice(0, table.num_rows // 2), p)

    for name, damage in [
        ("truncated tfull_all.npy", truncate_tfull),
        ("garbled scenes.parquet", garble_parquet),
        ("tampered tfull_all.npy", tamper_tfull),
        ("tampered sampled set", tamper_sample),
        ("truncated scene index", short_parquet),
    ]:
        out = e.fresh("cache")
        first = e.build(out)
        assert first.returncode == 0, first.stderr[-2000:]
        good_manifest = digest(out / "manifest.json")
        damage(out)
        pr.cases += 1
        reruns = [e.build(out) for _ in range(2)]  # "fails every rerun"?
        pr.crashes += any(traceback_in(r) for r in reruns)
        if reruns[-1].returncode != 0:
            pr.wrong += 1
            pr.notes.append(
                f"{name}: rerun exit {reruns[-1].returncode}: "
                f"{reruns[-1].stderr.strip().splitlines()[-1][-120:]}"
            )
        elif set_digests(out) != reference:
            pr.wrong += 1
            pr.notes.append(f"{name}: used silently (sets differ from a fresh build)")
        if not (out / "manifest.json").is_file() or (
            reruns[-1].returncode != 0 and digest(out / "manifest.json") != good_manifest
        ):
            pr.lost += 1
            pr.notes.append(f"{name}: the good manifest is gone")
    return pr


def probe_temp_files(e: Env) -> Probe:
    pr = Probe("5", "stray temp files after a kill")
    out = e.fresh("temp")
    assert e.build(out).returncode == 0
    ours = [
        out / ".manifest.json.k1ll3d.tmp",
        out / ".all-random-k4.npz.abc123.tmp",
        _scan_dir(out) / ".tfull_all.npy.zzz.tmp",
    ]
    foreign = out / ".my_notes.txt.tmp"
    for p in [*ours, foreign]:
        p.write_bytes(b"partial")
    proc = e.build(out)
    pr.crashes += traceback_in(proc)
    for p in ours:
        pr.cases += 1
        if p.exists():
            pr.wrong += 1
            pr.notes.append(f"{p.name} survives the resume")
    pr.cases += 1
    if not foreign.exists():
        pr.lost += 1
        pr.notes.append("a foreign hidden .tmp file was removed")
    return pr


LOADER = """
import json, sys, traceback
from trajset_ros.sets.artifacts import ArtifactError, load_manifest
try:
    load_manifest(sys.argv[1]).load_served()
    print("LOADED")
except ArtifactError as exc:
    print("REFUSED", str(exc)[:300])
except BaseException as exc:
    print("CRASH", type(exc).__name__, str(exc)[:200])
"""


def _load(e: Env, path: Path, timeout: float = 20.0) -> tuple[str, str, float]:
    """Load a manifest in a child: ("LOADED"|"REFUSED"|"CRASH"|"HANG", message, peak MB)."""
    code = LOADER + (
        "\nimport resource\nprint('RSS', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code, str(path)],
            capture_output=True,
            text=True,
            env=e.env,
            timeout=timeout,
            cwd=e.work,
        )
    except subprocess.TimeoutExpired:
        return "HANG", "", 0.0
    lines = proc.stdout.strip().splitlines()
    rss = next((float(x.split()[1]) / 1024 for x in lines if x.startswith("RSS")), 0.0)
    first = lines[0] if lines else f"CRASH exit {proc.returncode} {proc.stderr[-200:]}"
    status, _, msg = first.partition(" ")
    return status, msg, rss


def probe_manifest_paths(e: Env, built: Path) -> Probe:
    pr = Probe("11", "manifest paths escape the set folder")
    elsewhere = e.work / "x"
    elsewhere.mkdir(exist_ok=True)
    doc = json.loads((built / "manifest.json").read_text())
    name = doc["serve"]["unknown"]
    shutil.copy(built / doc["sets"][name]["file"], elsewhere / "evil.npz")
    for i, file in enumerate(["../x/evil.npz", str(elsewhere / "evil.npz"), "./../x/evil.npz"]):
        folder = e.work / "paths" / f"case{i}"
        shutil.copytree(built, folder, ignore=shutil.ignore_patterns(".trajset_build"))
        d = json.loads(json.dumps(doc))
        d["sets"][name]["file"] = file
        (folder / "manifest.json").write_text(json.dumps(d))
        pr.cases += 1
        status, _msg, _ = _load(e, folder)
        if status == "LOADED":
            pr.wrong += 1
            pr.notes.append(f"{file!r}: served a set from outside the folder")
        elif status == "CRASH":
            pr.crashes += 1
        elif status == "HANG":
            pr.hangs += 1
    return pr


def _mutations(doc: dict[str, Any], rng: random.Random, n: int) -> list[Any]:
    values: list[Any] = [
        None,
        True,
        0,
        -1,
        1.5,
        1e308,
        "",
        "x",
        [],
        {},
        [1, 2],
        {"a": 1},
        "../a.npz",
        "/etc/passwd",
    ]

    def paths(d: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
        out = [prefix]
        if isinstance(d, dict):
            for k, v in d.items():
                out += paths(v, (*prefix, k))
        return out

    cases: list[Any] = []
    for _ in range(n):
        d = json.loads(json.dumps(doc))
        for _ in range(rng.randint(1, 3)):
            ps = [p for p in paths(d) if p]
            if not ps:
                break
            p = rng.choice(ps)
            parent = d
            for k in p[:-1]:
                parent = parent[k]
            if rng.random() < 0.3:
                del parent[p[-1]]
            else:
                parent[p[-1]] = rng.choice(values)
        cases.append(d)
    deep: Any = 0
    for _ in range(100_000):
        deep = [deep]
    cases += [deep, [], "x", 3, None, {"format_version": 1}]
    return cases


def probe_malformed(e: Env, built: Path, fuzz: int) -> Probe:
    pr = Probe("12", "malformed manifests and set files")
    doc = json.loads((built / "manifest.json").read_text())
    rng = random.Random(0)
    folder = e.work / "malformed"
    shutil.copytree(built, folder, ignore=shutil.ignore_patterns(".trajset_build"))
    cases = _mutations(doc, rng, fuzz)
    # One child loads every mutated manifest (a child per case would take minutes).
    paths = []
    for i, d in enumerate(cases):
        p = folder / f"m{i:05d}.json"
        try:
            p.write_text(json.dumps(d))
        except RecursionError:
            p.write_text("[" * 100_000 + "]" * 100_000)
        paths.append(str(p))
    listing = folder / "cases.txt"
    listing.write_text("\n".join(paths))
    code = """
import sys
from collections import Counter
from trajset_ros.sets.artifacts import ArtifactError, load_manifest
out = Counter(); ex = {}
for p in open(sys.argv[1]).read().split():
    try:
        load_manifest(p).load_served(); out["loaded"] += 1
    except ArtifactError:
        out["refused"] += 1
    except BaseException as exc:
        out["crash"] += 1; ex.setdefault(type(exc).__name__, p)
import json; print(json.dumps(dict(out))); print(json.dumps(ex))
"""
    proc = subprocess.run(
        [sys.executable, "-c", code, str(listing)],
        capture_output=True,
        text=True,
        env=e.env,
        timeout=900,
        cwd=e.work,
    )
    counts = json.loads(proc.stdout.splitlines()[0]) if proc.stdout else {"crash": len(cases)}
    kinds = json.loads(proc.stdout.splitlines()[1]) if proc.stdout else {}
    pr.cases += len(cases)
    pr.crashes += counts.get("crash", 0)
    if kinds:
        pr.notes.append(f"fuzz: {counts.get('crash', 0)} crashes: {sorted(kinds)}")
    # A FIFO in place of the manifest; a deflate bomb; a non-npz set file.
    import numpy as np

    fifo_dir = e.work / "fifo"
    fifo_dir.mkdir(exist_ok=True)
    if not (fifo_dir / "manifest.json").exists():
        os.mkfifo(fifo_dir / "manifest.json")
    name = doc["serve"]["unknown"]
    entry = doc["sets"][name]
    specials: list[tuple[str, Path, Callable[[str, str, float], bool]]] = [
        ("FIFO manifest", fifo_dir, lambda s, m, r: s == "REFUSED"),
    ]
    bomb_dir = e.work / "bomb"
    shutil.copytree(
        built, bomb_dir, dirs_exist_ok=True, ignore=shutil.ignore_patterns(".trajset_build")
    )
    meta = json.loads(str(np.load(built / entry["file"])["metadata"]))
    big = np.zeros((1_000_000, 60, 2), np.float32)  # 480 MB declared, < 1 MB compressed
    np.savez_compressed(
        bomb_dir / entry["file"], trajectories=big, metadata=np.array(json.dumps(meta))
    )
    del big
    specials.append(("deflate bomb", bomb_dir, lambda s, m, r: s == "REFUSED" and r < 400))
    npy_dir = e.work / "npy"
    shutil.copytree(
        built, npy_dir, dirs_exist_ok=True, ignore=shutil.ignore_patterns(".trajset_build")
    )
    (npy_dir / entry["file"]).write_bytes(b"hello, this is not a set file\n" * 10)
    specials.append(
        ("text as set file", npy_dir, lambda s, m, r: s == "REFUSED" and "pickled" not in m)
    )
    for label, path, good in specials:
        pr.cases += 1
        status, msg, rss = _load(e, path)
        if status == "HANG":
            pr.hangs += 1
        elif status == "CRASH":
            pr.crashes += 1
        if not good(status, msg, rss):
            pr.wrong += status not in ("HANG", "CRASH")
            pr.notes.append(f"{label}: {status} {msg[:80]} (peak {rss:.0f} MB)")
    return pr


def probe_no_drivable(e: Env) -> Probe:
    pr = Probe("16", "a map with no drivable area")
    data = e.work / "nodrivable"
    shutil.copytree(e.data, data, symlinks=True)
    victims = sorted(data.rglob("log_map_archive_*.json"))[:3]
    for m in victims:
        doc = json.loads(m.read_text())
        doc["drivable_areas"] = {}
        m.write_text(json.dumps(doc))
    out = e.fresh("nodrivable")
    proc = e.cli("build", str(data), "--out", str(out), *BUILD_OPTS)
    pr.crashes += traceback_in(proc)
    pr.cases += len(victims)
    if proc.returncode != 0:
        pr.notes.append(f"build exit {proc.returncode}")
        return pr
    counts = json.loads((out / "manifest.json").read_text())["info"]["dataset"]["scene_counts"]
    skipped = counts.get("skipped_by_reason", {}).get("no_drivable_area", 0)
    if skipped != len(victims):
        pr.wrong += len(victims) - skipped
        pr.notes.append(f"{len(victims) - skipped} scenes kept that the node refuses")
    return pr


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--code", type=Path, default=REPO, help="checkout whose trajset_ros to probe")
    p.add_argument("--fuzz", type=int, default=2000, help="mutated manifests (item 12)")
    p.add_argument("--trials", type=int, default=2, help="concurrent-build trials (item 3)")
    p.add_argument("--scenes", type=int, default=40)
    args = p.parse_args()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="probe_build_") as tmp:
        e = Env(args.code.resolve(), Path(tmp))
        proc = e.cli("synth", str(e.data), "--scenes", str(args.scenes), "--seed", "1")
        assert proc.returncode == 0, proc.stderr[-2000:]
        ref = e.work / "ref"
        proc = e.build(ref)
        assert proc.returncode == 0, proc.stderr[-2000:]
        reference = set_digests(ref)
        probes = [
            probe_foreign_files(e, reference),
            probe_concurrent(e, args.trials),
            probe_damaged_cache(e, reference),
            probe_temp_files(e),
            probe_manifest_paths(e, ref),
            probe_malformed(e, ref, args.fuzz),
            probe_no_drivable(e),
        ]
    rows = [pr.row() for pr in probes]
    print(f"code: {args.code}")
    print("| item | probe | cases | crashes | hangs | wrong outputs | data lost |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['item']} | {r['probe']} | {r['cases']} | {r['crashes']} | {r['hangs']} | "
            f"{r['wrong_outputs']} | {r['data_lost']} |"
        )
        for n in r["notes"]:
            print(f"  - {n}")
    print_figures(
        {
            "bench": "probe_build",
            "code": str(args.code),
            "rows": rows,
            "seconds": round(time.perf_counter() - t0, 1),
        }
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
