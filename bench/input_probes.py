"""Hostile and careless command lines (issue 16 items 2, 5, 15, 16): exit code, traceback, data.

Each probe runs ``trajset`` as a process with the package found on ``--pythonpath`` (default:
this checkout), so the same probes measure the code before a change (e.g. a read-only checkout
of the previous commit) and after it. A probe passes when the command exits 2 (usage) or 1
(runtime) as expected, with no traceback and an error line naming the argument or path, and
nothing already written is lost.

    python bench/input_probes.py [--pythonpath DIR] [--only NAME ...]

Prints one row per probe, then the JSON summary as the last line.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from _figures import print_figures

REPO = Path(__file__).resolve().parents[1]
FIXTURES = Path(os.environ.get("TRAJSET_AV2_FIXTURES", REPO.parent / "shared" / "fixtures" / "av2"))
TIMEOUT_S = 120.0
TIME = "/usr/bin/time"


MEMORY_CAP_BYTES = 6 * 2**30
"""Address-space cap of every probed process (RLIMIT_AS), so that a bomb the code under test
does not refuse cannot exhaust the shared machine; such a run ends in a MemoryError."""


@dataclass
class Outcome:
    """What one probe saw (``peak_mb`` and ``wall_s`` of the probed process; 0 when unmeasured)."""

    probe: str
    exit_code: int | None
    traceback: bool
    stderr_lines: int
    named: bool
    data_lost: bool
    ok: bool
    note: str = ""
    peak_mb: float = 0.0
    wall_s: float = 0.0


def _env(pythonpath: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = pythonpath
    env.setdefault("ROS_DOMAIN_ID", str(30 + os.getpid() % 60))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


class Run(subprocess.CompletedProcess[str]):
    """A finished ``trajset`` process with its peak resident memory and wall time."""

    peak_mb: float = 0.0
    wall_s: float = 0.0


def _trajset(
    args: list[str], env: dict[str, str], preexec: Callable[[], None] | None = None
) -> Run:
    """Run ``trajset ARGS`` under ``/usr/bin/time`` (peak RSS of that process alone: a child
    forked from this bench would count the bench's pages until its exec), address space capped.
    """

    def setup() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP_BYTES, MEMORY_CAP_BYTES))
        if preexec is not None:
            preexec()

    with (
        tempfile.TemporaryFile("w+") as out,
        tempfile.TemporaryFile("w+") as err,
        tempfile.NamedTemporaryFile("w+") as peak,
    ):
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [TIME, "-f", "%M", "-o", peak.name, sys.executable, "-m", "trajset_ros.cli", *args],
            env=env,
            stdout=out,
            stderr=err,
            text=True,
            preexec_fn=setup,
            cwd=tempfile.gettempdir(),
            start_new_session=True,  # a timeout ends the probed process, not only `time`
        )
        deadline = t0 + TIMEOUT_S
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                os.killpg(proc.pid, signal.SIGKILL)
                pid, status, usage = os.wait4(proc.pid, 0)
                status = -999 << 8
                break
            time.sleep(0.01)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status) if status != -999 << 8 else -999
        out.seek(0)
        err.seek(0)
        run = Run(args, proc.returncode, out.read(), err.read() or "")
        if proc.returncode == -999:
            run.stderr += "\ntimeout"
        peak.seek(0)
        kb = [ln for ln in peak.read().split() if ln.isdigit()]
    run.peak_mb = int(kb[-1]) / 1024.0 if kb else usage.ru_maxrss / 1024.0
    run.wall_s = wall
    return run


def _judge(
    name: str,
    proc: subprocess.CompletedProcess[str],
    want_exit: int | tuple[int, ...],
    needle: str,
    lost: bool = False,
    note: str = "",
) -> Outcome:
    """``want_exit`` one code or several; the needle is looked for on stderr (and stdout)."""
    err = proc.stderr.strip()
    lines = [ln for ln in err.splitlines() if ln.strip() and "[WARN]" not in ln]
    tb = "Traceback (most recent call last)" in err
    named = needle in err or needle in proc.stdout
    wanted = want_exit if isinstance(want_exit, tuple) else (want_exit,)
    ok = proc.returncode in wanted and not tb and named and not lost
    if not ok:
        note = f"{note}; stderr: {lines[-1][:160] if lines else ''}"
    peak = float(getattr(proc, "peak_mb", 0.0))
    wall = float(getattr(proc, "wall_s", 0.0))
    return Outcome(name, proc.returncode, tb, len(lines), named, lost, ok, note, peak, wall)


def _scene_bag(work: Path, env: dict[str, str]) -> Path:
    out = work / "bags"
    if not out.is_dir():
        _trajset(["bag", "from-av2", str(FIXTURES / "forecasting"), "--out", str(out)], env)
    return next(out.glob("*.mcap"))


def probe_record_out_dir(work: Path, env: dict[str, str]) -> Outcome:
    """``bag record --out EXISTING_DIR``: refused at start; no recording thrown away."""
    d = work / "rec_dir"
    d.mkdir()
    (d / "keep.txt").write_text("mine")
    proc = _trajset(["bag", "record", "/probe_nothing", "--out", str(d), "--duration", "1"], env)
    recorded = proc.returncode != 2  # it recorded until the stop: a file must survive
    survivors = [*work.glob("*.mcap"), *d.glob("*.mcap")]
    lost = not (d / "keep.txt").is_file() or (recorded and not survivors)
    hidden = [p.name for p in d.parent.glob(".rec_dir.*")]
    note = f"recorded: {recorded}, recording kept: {bool(survivors)}, temp files: {len(hidden)}"
    return _judge("record --out DIR", proc, 2, str(d), lost, note)


def probe_record_sigkill(work: Path, env: dict[str, str]) -> Outcome:
    """SIGKILL of ``bag record``, then a second run: no stray temp file survives."""
    d = work / "rec_kill"
    d.mkdir()
    out = d / "run.mcap"
    cmd = [sys.executable, "-m", "trajset_ros.cli", "bag", "record", "/probe_nothing"]
    proc = subprocess.Popen([*cmd, "--out", str(out), "--duration", "60"], env=env)
    time.sleep(4.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    after_kill = sorted(p.name for p in d.iterdir() if p.name.startswith("."))
    again = _trajset(["bag", "record", "/probe_nothing", "--out", str(out), "--duration", "1"], env)
    left = [p.name for p in d.iterdir() if p.name.startswith(".")]
    ok = again.returncode == 0 and not left and out.is_file()
    note = f"after kill: {len(after_kill)} temp; after rerun: {len(left)} temp"
    return Outcome("record SIGKILL temp", again.returncode, False, 0, True, False, ok, note)


_PUBLISHER = """
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("kill_probe_pub")
pub = node.create_publisher(String, "/kill_probe", 10)
deadline = time.monotonic() + 60
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.05)
print("matched", flush=True)
t0 = time.monotonic()
for k in range(int(sys.argv[1])):
    time.sleep(max(0.0, t0 + 0.1 * k - time.monotonic()))
    pub.publish(String(data=f"m{k}"))
    print(k, time.monotonic(), flush=True)
time.sleep(1.0)
"""
KILL_AFTER_S = 10.0
FLUSH_INTERVAL_S = 1.0


def probe_record_kill_keeps_data(work: Path, env: dict[str, str]) -> Outcome:
    """``kill -9`` of ``bag record`` after 10 s of 10 Hz input: what ``rosbags`` reads back.

    Lost = messages published more than the flush interval (1 s) before the kill that the
    kept file does not hold. The next ``bag record`` of the same ``--out`` keeps the killed
    run's file as ``<stem>.interrupted-<pid>.mcap`` (before: a 0-byte temp file, removed).
    """
    from rosbags.highlevel import AnyReader

    out = work / "kill.mcap"
    rec = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "trajset_ros.cli",
            "bag",
            "record",
            "/kill_probe",
            "--out",
            str(out),
        ],
        env=env,
        stderr=subprocess.DEVNULL,
        cwd=tempfile.gettempdir(),  # not this checkout: -m would find its package first
    )
    pub = subprocess.Popen(
        [sys.executable, "-c", _PUBLISHER, str(int(KILL_AFTER_S * 10) + 20)],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert pub.stdout is not None
    sent: list[tuple[str, float]] = []
    t_first = t_kill = None
    for line in pub.stdout:
        parts = line.split()
        if parts[0] == "matched":
            continue
        sent.append((f"m{parts[0]}", float(parts[1])))
        t_first = t_first or float(parts[1])
        if float(parts[1]) - t_first >= KILL_AFTER_S:
            rec.send_signal(signal.SIGKILL)
            t_kill = time.monotonic()
            break
    rec.wait()
    pub.kill()
    pub.wait()
    again = _trajset(["bag", "record", "/nothing", "--out", str(out), "--duration", "0.5"], env)
    kept = sorted(work.glob("kill.interrupted-*.mcap"))
    got: list[str] = []
    if kept:
        with AnyReader([kept[0]]) as reader:
            got = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    old = [m for m, t in sent if t_kill is not None and t < t_kill - FLUSH_INTERVAL_S]
    missing = [m for m in old if m not in set(got)]
    lost = bool(missing)
    note = (
        f"sent {len(sent)} in {KILL_AFTER_S:g} s, older than {FLUSH_INTERVAL_S:g} s: {len(old)}, "
        f"read back by rosbags: {len(got)}, lost of those: {len(missing)}"
    )
    ok = not lost and again.returncode == 0
    return Outcome(
        "record kill -9 after 10 s at 10 Hz", again.returncode, False, 0, True, lost, ok, note
    )


def probe_record_device(work: Path, env: dict[str, str]) -> Outcome:
    """``bag record --overwrite --out DEVICE`` (a copy of /dev/full's node): never replaced."""
    dev = work / "full"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    args = ["bag", "record", "/nothing", "--out", str(dev), "--overwrite", "--duration", "1"]
    proc = _trajset(args, env)
    lost = not stat.S_ISCHR(os.lstat(dev).st_mode)
    return _judge("record --overwrite --out DEVICE", proc, 2, str(dev), lost)


def probe_record_fifo(work: Path, env: dict[str, str]) -> Outcome:
    """``bag record --overwrite --out FIFO``: never replaced."""
    fifo = work / "pipe.mcap"
    os.mkfifo(fifo)
    args = ["bag", "record", "/nothing", "--out", str(fifo), "--overwrite", "--duration", "1"]
    proc = _trajset(args, env)
    lost = not stat.S_ISFIFO(os.lstat(fifo).st_mode)
    return _judge("record --overwrite --out FIFO", proc, 2, str(fifo), lost)


_BUILT: dict[str, Path] = {}


def _built(work: Path, env: dict[str, str]) -> tuple[Path, Path]:
    """A small synthetic dataset and a finished build of it (made once per run)."""
    if "out" not in _BUILT:
        base = work.parent / "_build_base"
        data, out = base / "data", base / "sets"
        _trajset(["synth", str(data), "--scenes", "12", "--seed", "3"], env)
        _trajset(_build_args(data, out), env)
        _BUILT.update(data=data, out=out)
    return _BUILT["data"], _BUILT["out"]


def _build_args(data: Path, out: Path) -> list[str]:
    return [
        "build",
        str(data),
        "--out",
        str(out),
        "--sizes",
        "3",
        "--samplers",
        "random",
        "--dac-scenes",
        "2",
        "--workers",
        "1",
        "--no-progress",
    ]


def _cache_probe(name: str, replace: str) -> Callable[[Path, dict[str, str]], Outcome]:
    """Something else in a cached file's place: one line naming it, the rerun recovers."""

    def probe(work: Path, env: dict[str, str]) -> Outcome:
        data, ref = _built(work, env)
        out = work / "sets"
        shutil.copytree(ref, out)
        (stage,) = [p for p in (out / ".trajset_build" / "scan").iterdir() if p.is_dir()]
        # done.json is read whole (a FIFO there blocked the reader); counts.json is checked
        # against its recorded size first (a folder there failed every write)
        victim = stage / ("done.json" if replace == "fifo" else "counts.json")
        victim.unlink()
        if replace == "fifo":
            os.mkfifo(victim)
        else:
            (victim / "inside").mkdir(parents=True)
        first = _trajset(_build_args(data, out), env)
        again = _trajset(_build_args(data, out), env)
        hang = first.returncode == -999
        ok = again.returncode == 0 and not hang and str(victim) in first.stderr
        note = f"first run exit {first.returncode} (hang: {hang}), rerun exit {again.returncode}"
        tb = "Traceback" in first.stderr + again.stderr
        return Outcome(name, first.returncode, tb, 0, str(victim) in first.stderr, False, ok, note)

    return probe


def probe_evaluate_renamed_copy(work: Path, env: dict[str, str]) -> Outcome:
    """A build scene copied under a new folder and file name: ``evaluate`` refuses it."""
    src = next((FIXTURES / "forecasting").glob("*/scenario_*.parquet"))
    sid = src.stem[len("scenario_") :]
    scene = work / "data" / "renamed-0001"
    scene.mkdir(parents=True)
    shutil.copy(src, scene / "scenario_renamed-0001.parquet")
    shutil.copy(src.parent / f"log_map_archive_{sid}.json", scene / "log_map_archive_x.json")
    sys.path.insert(0, str(REPO / "test"))  # test/support/
    from support.sets import write_builder_named_sets

    from trajset_ros.sets.provenance import BuildScenes

    pairs = [("intersection", "random"), ("non_intersection", "random"), ("all", "random")]
    sets = write_builder_named_sets(work / "sets", pairs, 50, "random", BuildScenes.of([sid]))
    args = ["evaluate", str(scene.parent), "--manifest", str(sets), "--out", str(work / "ev")]
    proc = _trajset([*args, "--no-progress"], env)
    wrong = proc.returncode == 0  # scored as out of sample
    out = _judge("evaluate a renamed copy of a build scene", proc, 2, "overlap the build")
    out.note += f"; scored out of sample: {wrong}"
    return out


def probe_symlinked_root(work: Path, env: dict[str, str]) -> Outcome:
    """A dataset root whose scene folders are symlinks (and a loop): found, once."""
    root = work / "split"
    root.mkdir()
    scene = next((FIXTURES / "forecasting").iterdir())
    (root / "a").symlink_to(scene)
    (root / "loop").symlink_to(root)
    proc = _trajset(["av2", "info", str(root), "--json"], env)
    try:
        kept = json.loads(proc.stdout.strip().splitlines()[-1]).get("num_kept")
    except (ValueError, IndexError):
        kept = None
    ok = proc.returncode == 0 and kept == 1
    err = proc.stderr.strip().splitlines()
    note = f"kept {kept}; {err[-1][:120] if err else ''}"
    tb = "Traceback" in proc.stderr
    return Outcome(
        "av2 info on symlinked scene folders", proc.returncode, tb, 0, True, False, ok, note
    )


def probe_play_bad_remap(work: Path, env: dict[str, str]) -> Outcome:
    bag = _scene_bag(work, env)
    proc = _trajset(["bag", "play", str(bag), "--rate", "0", "--remap", "/av2/map:=bad//name"], env)
    return _judge("play --remap /a:=bad//name", proc, 2, "bad//name")


def probe_record_bad_topic(work: Path, env: dict[str, str]) -> Outcome:
    out = work / "bad_topic.mcap"
    proc = _trajset(["bag", "record", "bad topic!!", "--out", str(out), "--duration", "1"], env)
    return _judge('record "bad topic!!"', proc, 2, "bad topic!!")


def probe_efbig(work: Path, env: dict[str, str]) -> Outcome:
    out = work / "efbig"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    proc = _trajset(
        ["bag", "from-av2", str(FIXTURES / "forecasting"), "--out", str(out)], env, limit
    )
    return _judge("from-av2 under a 20 kB file limit (EFBIG)", proc, 1, str(out))


def probe_out_is_file(work: Path, env: dict[str, str]) -> Outcome:
    f = work / "a_file"
    f.write_text("mine")
    proc = _trajset(["bag", "from-av2", str(FIXTURES / "forecasting"), "--out", str(f)], env)
    lost = f.read_text() != "mine"
    return _judge("from-av2 --out FILE (FileExistsError)", proc, 2, str(f), lost)


def probe_out_under_file(work: Path, env: dict[str, str]) -> Outcome:
    f = work / "b_file"
    f.write_text("mine")
    proc = _trajset(["bag", "from-av2", str(FIXTURES / "forecasting"), "--out", str(f / "x")], env)
    return _judge("from-av2 --out FILE/x (NotADirectoryError)", proc, 2, str(f))


def probe_out_not_permitted(work: Path, env: dict[str, str]) -> Outcome:
    out = "/sys/trajset_probe_out"
    proc = _trajset(["bag", "from-av2", str(FIXTURES / "forecasting"), "--out", out], env)
    return _judge("from-av2 --out /sys/x (PermissionError)", proc, 2, out)


def _usage(name: str, args: list[str], needle: str) -> Callable[[Path, dict[str, str]], Outcome]:
    def probe(work: Path, env: dict[str, str]) -> Outcome:
        filled = [
            a.replace("{bag}", str(_scene_bag(work, env)) if "{bag}" in a else a) for a in args
        ]
        filled = [a.replace("{work}", str(work)) for a in filled]
        return _judge(name, _trajset(filled, env), 2, needle)

    return probe


BOMB_MB = 1024
"""The MCAP bomb's message (MiB; issue 27: a 123 kB file holding one 1 GB message)."""
BOMB_ROWS = 20_000_000
"""The parquet bomb's rows (issue 27: a 1.6 MB parquet with 20M rows)."""
BOMB_PEAK_MB = 300.0
BOMB_WALL_S = 1.0


def _mcap_bomb(work: Path) -> Path:
    sys.path.insert(0, str(REPO / "test"))  # test/support/
    from support.bombs import write_mcap_bomb

    return write_mcap_bomb(work / "bomb.mcap", BOMB_MB * 2**20)


def _parquet_bomb(work: Path) -> Path:
    sys.path.insert(0, str(REPO / "test"))  # test/support/
    from support.bombs import write_parquet_bomb

    source = next((FIXTURES / "forecasting").glob("*/scenario_*.parquet"))
    write_parquet_bomb(work / "bomb_root" / source.parent.name, source, BOMB_ROWS)
    return work / "bomb_root"


def _fixture_manifest(work: Path) -> Path:
    sys.path.insert(0, str(REPO / "test"))  # test/support/
    from support.sets import write_builder_named_sets

    from trajset_ros.sets.provenance import BuildScenes

    pairs = [("intersection", "random"), ("non_intersection", "random"), ("all", "random")]
    return write_builder_named_sets(work / "sets", pairs, 50, "random", BuildScenes.of(["none"]))


def _bomb(name: str, make: str, args: list[str]) -> Callable[[Path, dict[str, str]], Outcome]:
    """A bomb probe: refused (exit 2, the file named) within 1 s and 300 MB peak RSS."""

    def probe(work: Path, env: dict[str, str]) -> Outcome:
        target = _mcap_bomb(work) if make == "mcap" else _parquet_bomb(work)
        size_kb = sum(p.stat().st_size for p in [target, *target.rglob("*")] if p.is_file()) / 1e3
        filled = [
            a.replace("{target}", str(target))
            .replace("{work}", str(work))
            .replace("{manifest}", str(_fixture_manifest(work)) if "{manifest}" in a else a)
            for a in args
        ]
        proc = _trajset(filled, env)
        # A dataset scan skips the file with its reason (exit 0, or 1 for from-av2's failed
        # scenario) instead of stopping: refused means the budget line names the file.
        out = _judge(name, proc, (0, 1, 2), "budget", note=f"input {size_kb:.0f} kB")
        base = _startup_s(env)
        fast = out.peak_mb <= BOMB_PEAK_MB and out.wall_s - base <= BOMB_WALL_S
        out.ok = out.ok and fast
        out.note += f"; startup {base:.2f} s; refused within 1 s and 300 MB: {fast}"
        return out

    return probe


_STARTUP: list[float] = []


def _startup_s(env: dict[str, str]) -> float:
    """Wall time of ``trajset bag info`` on a small valid bag: the interpreter and imports."""
    if not _STARTUP:
        with tempfile.TemporaryDirectory() as tmp:
            sys.path.insert(0, str(REPO / "test"))  # test/support/
            from support.bombs import write_mcap_bomb

            small = write_mcap_bomb(Path(tmp) / "small.mcap", 1000)
            _STARTUP.append(
                min(_trajset(["bag", "info", str(small)], env).wall_s for _ in range(2))
            )
    return _STARTUP[0]


BOMBS: dict[str, Callable[[Path, dict[str, str]], Outcome]] = {
    "mcap_bomb_info": _bomb("bag info MCAP-BOMB", "mcap", ["bag", "info", "{target}"]),
    "mcap_bomb_verify": _bomb(
        "bag info --verify MCAP-BOMB", "mcap", ["bag", "info", "--verify", "{target}"]
    ),
    "mcap_bomb_play": _bomb(
        "bag play MCAP-BOMB --topics /small",
        "mcap",
        ["bag", "play", "{target}", "--topics", "/small", "--rate", "0"],
    ),
    "mcap_bomb_evaluate": _bomb(
        "evaluate MCAP-BOMB",
        "mcap",
        ["evaluate", "{target}", "--manifest", "{manifest}", "--out", "{work}/ev"],
    ),
    "parquet_bomb_info": _bomb("av2 info PARQUET-BOMB", "parquet", ["av2", "info", "{target}"]),
    "parquet_bomb_classify": _bomb(
        "classify PARQUET-BOMB", "parquet", ["classify", "{target}", "--jobs", "1"]
    ),
    "parquet_bomb_from_av2": _bomb(
        "bag from-av2 PARQUET-BOMB",
        "parquet",
        ["bag", "from-av2", "{target}", "--out", "{work}/bags", "--jobs", "1"],
    ),
}

PROBES: dict[str, Callable[[Path, dict[str, str]], Outcome]] = {
    **BOMBS,
    "record_out_dir": probe_record_out_dir,
    "record_sigkill": probe_record_sigkill,
    "record_kill_keeps_data": probe_record_kill_keeps_data,
    "record_device": probe_record_device,
    "record_fifo": probe_record_fifo,
    "build_cache_fifo": _cache_probe("build with a FIFO in a cache file's place", "fifo"),
    "build_cache_folder": _cache_probe("build with a folder in a cache file's place", "folder"),
    "evaluate_renamed_copy": probe_evaluate_renamed_copy,
    "symlinked_root": probe_symlinked_root,
    "play_bad_remap": probe_play_bad_remap,
    "record_bad_topic": probe_record_bad_topic,
    "efbig": probe_efbig,
    "out_is_file": probe_out_is_file,
    "out_under_file": probe_out_under_file,
    "out_not_permitted": probe_out_not_permitted,
    **{
        f"rate_{v}": _usage(f"play --rate {v}", ["bag", "play", "{bag}", "--rate", v], "--rate")
        for v in ("-1", "nan", "inf")
    },
    "latch_delay": _usage(
        "play --latch-delay -1",
        ["bag", "play", "{bag}", "--rate", "0", "--latch-delay", "-1"],
        "--latch-delay",
    ),
    **{
        f"jobs_{v}": _usage(
            f"from-av2 --jobs {v}",
            ["bag", "from-av2", str(FIXTURES / "forecasting"), "--out", "{work}/j", "--jobs", v],
            "--jobs",
        )
        for v in ("0", "-1")
    },
    "limit": _usage(
        "av2 from-sensor-log --limit -1",
        ["av2", "from-sensor-log", str(FIXTURES / "sensor"), "{work}/s", "--limit", "-1"],
        "--limit",
    ),
    **{
        f"classify_{flag[2:]}_{v}": _usage(
            f"classify {flag} {v}",
            ["classify", str(FIXTURES / "forecasting"), flag, v],
            flag,
        )
        for flag, v in (("--limit", "-1"), ("--jobs", "0"), ("--min-displacement", "nan"))
    },
    "demo_fixtures": _usage(
        "demo --fixtures MISSING",
        ["demo", "--out", "{work}/demo", "--scenes", "20", "--sizes", "8", "--fixtures", "/nope"],
        "/nope",
    ),
}


def main(argv: list[str] | None = None) -> int:
    """Run the probes; print a row each and the JSON summary last."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--pythonpath", default=str(REPO), help="where trajset_ros is found")
    parser.add_argument("--only", nargs="+", choices=sorted(PROBES), default=None)
    args = parser.parse_args(argv)
    env = _env(args.pythonpath)
    outcomes: list[Outcome] = []
    with tempfile.TemporaryDirectory(prefix="trajset_probes_") as tmp:
        for name in args.only or list(PROBES):
            work = Path(tmp) / name
            work.mkdir()
            outcome = PROBES[name](work, env)
            outcomes.append(outcome)
            o = outcome
            print(
                f"{o.probe:<44} exit {o.exit_code!s:>4}  traceback {o.traceback!s:<5}"
                f"  lines {o.stderr_lines:>3}  named {o.named!s:<5}  lost {o.data_lost!s:<5}"
                f"  peak {o.peak_mb:7.1f} MB  wall {o.wall_s:6.2f} s"
                f"  {'OK' if o.ok else 'FAIL'}  {o.note}",
                flush=True,
            )
    summary = {
        "pythonpath": args.pythonpath,
        "probes": len(outcomes),
        "ok": sum(o.ok for o in outcomes),
        "tracebacks": sum(o.traceback for o in outcomes),
        "data_lost": sum(o.data_lost for o in outcomes),
        "results": [asdict(o) for o in outcomes],
    }
    print_figures(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
