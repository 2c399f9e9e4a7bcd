"""Careless and hostile command lines (issue 16 items 2, 5, 15, 16): one line, right exit code.

In-process through ``trajset_ros.cli.main.main`` where no ROS graph is needed; ``bag record`` as
a process (it spins a node) on this test run's domain.
"""

from __future__ import annotations

import os
import resource
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from trajset_ros.bag.metadata import TopicSpec
from trajset_ros.bag.writer import BagWriter
from trajset_ros.cli.main import main as cli_main

REPO_ROOT = Path(__file__).resolve().parents[1]


def _one_error_line(capsys: Any, needle: str) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert needle in lines[0] and "error:" in lines[0]
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["bag", "play", "x.mcap", "--rate", "-1"], "--rate"),
        (["bag", "play", "x.mcap", "--rate", "nan"], "--rate"),
        (["bag", "play", "x.mcap", "--rate", "inf"], "--rate"),
        (["bag", "play", "x.mcap", "--latch-delay", "-1"], "--latch-delay"),
        (["bag", "play", "x.mcap", "--clock", "0"], "--clock"),
        (["bag", "from-av2", "x", "--out", "o", "--jobs", "0"], "--jobs"),
        (["bag", "from-av2", "x", "--out", "o", "--jobs", "-1"], "--jobs"),
        (["bag", "record", "/t", "--out", "o.mcap", "--duration", "-2"], "--duration"),
        (["av2", "from-sensor-log", "log", "out", "--limit", "-1"], "--limit"),
        (["av2", "from-sensor-log", "log", "out", "--stride", "0"], "--stride"),
        (["demo", "--fixtures", "/no/such/fixture"], "/no/such/fixture"),
        (["classify", "x", "--limit", "-1"], "--limit"),
        (["classify", "x", "--limit", "0"], "--limit"),
        (["classify", "x", "--jobs", "0"], "--jobs"),
        (["classify", "x", "--min-displacement", "nan"], "--min-displacement"),
        (["classify", "x", "--min-displacement", "-1"], "--min-displacement"),
        (["--budget", "nope=1", "classify", "x"], "--budget"),
        (["build", "x", "--out", "o", "--ros-args", "-r", "a:=b"], "--ros-args"),
    ],
)
def test_nonsense_values_are_refused_before_work(argv: list[str], needle: str, capsys: Any) -> None:
    with pytest.raises(SystemExit) as exc:
        cli_main(argv)
    assert exc.value.code == 2
    _one_error_line(capsys, needle)


def test_ros_args_are_set_apart() -> None:
    from trajset_ros.cli.main import split_ros_args

    own, ros = split_ros_args(["bag", "play", "b", "--ros-args", "-r", "/a:=/b", "--", "--loop"])
    assert own == ["bag", "play", "b", "--loop"]
    assert ros == ["--ros-args", "-r", "/a:=/b"]


def test_out_that_is_a_file_is_one_line_exit_2(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: Any
) -> None:
    mine = tmp_path / "mine.txt"
    mine.write_text("keep")
    assert cli_main(["bag", "from-av2", str(fixture_scenario_dir), "--out", str(mine)]) == 2
    _one_error_line(capsys, str(mine))
    assert cli_main(["bag", "from-av2", str(fixture_scenario_dir), "--out", str(mine / "x")]) == 2
    _one_error_line(capsys, str(mine))
    assert mine.read_text() == "keep"


def test_file_size_limit_names_the_file(tmp_path: Path) -> None:
    """EFBIG's own message names no file: the writer adds it (exit 1, a runtime failure)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, hard))
    try:
        with pytest.raises(OSError) as exc, BagWriter(tmp_path / "big.mcap") as w:
            w.add_topic(TopicSpec("/s", "std_msgs/msg/String"))
            for k in range(100):
                w.write("/s", k, os.urandom(1000))
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert exc.value.filename == str(tmp_path / "big.mcap")
    assert not list(tmp_path.iterdir())  # the unfinished temp file is gone


def test_finished_file_is_kept_when_the_rename_fails(tmp_path: Path) -> None:
    dest = tmp_path / "rec.mcap"
    w = BagWriter(dest, keep_finished=True)
    w.add_topic(TopicSpec("/s", "std_msgs/msg/String"))
    w.write("/s", 1, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00")
    dest.mkdir()  # the destination turns into a folder while recording
    with pytest.raises(OSError, match="kept as"):
        w.close()
    w.abort()  # the recorder's failure handler: must not delete the finished file
    assert (
        w.kept is not None and w.kept.is_file() and w.kept.name == f"rec.unsaved-{os.getpid()}.mcap"
    )
    from trajset_ros.bag.reader import open_bag

    assert open_bag(w.kept).topics["/s"].count == 1


def test_stale_temp_files_of_dead_writers_are_tidied(tmp_path: Path) -> None:
    from trajset_ros.bag.writer import clear_stale_temp_files

    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        text=True,
        capture_output=True,
        check=True,
    )
    pid = int(dead.stdout)
    empty = tmp_path / f".rec.mcap.{pid}.abcd1234.tmp"
    empty.write_bytes(b"")
    partial = tmp_path / f".rec.mcap.{pid}.efgh5678.tmp"
    partial.write_bytes(b"\x89MCAP0\r\n partial")
    live = tmp_path / f".rec.mcap.{os.getpid()}.ijkl9012.tmp"  # a running writer's: untouched
    live.write_bytes(b"")
    other = tmp_path / ".rec.mcap.tmp"  # not this module's name: untouched
    other.write_bytes(b"")
    kept = clear_stale_temp_files(tmp_path, "rec.mcap")
    assert kept == [tmp_path / f"rec.interrupted-{pid}.mcap"]
    assert not empty.exists() and not partial.exists() and live.exists() and other.exists()


def _trajset(*args: str) -> list[str]:
    return [sys.executable, "-m", "trajset_ros.cli", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO_ROOT)}


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(_trajset(*args), env=_env(), capture_output=True, text=True, timeout=60)


@pytest.mark.ros  # starts `trajset bag record` (rclpy) in a child process
def test_record_refuses_a_folder_out_at_start(tmp_path: Path) -> None:
    folder = tmp_path / "out"
    folder.mkdir()
    t0 = time.monotonic()
    proc = _run("bag", "record", "/nothing", "--out", str(folder), "--duration", "20")
    assert proc.returncode == 2 and time.monotonic() - t0 < 15  # refused, not recorded first
    assert "Traceback" not in proc.stderr and f"--out {folder}: is a folder" in proc.stderr


@pytest.mark.ros  # starts `trajset bag record` (rclpy) in a child process
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["bag", "record", "bad topic!!", "--out", "{tmp}/x.mcap"], "'bad topic!!': invalid topic"),
        (
            ["bag", "record", "/t", "--out", "{tmp}/x.mcap", "--ros-args", "-r", "junk"],
            "--ros-args",
        ),
    ],
)
def test_record_bad_names_are_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    proc = _run(*argv, "--duration", "1") if "--ros-args" not in argv else _run(*argv)
    lines = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(lines) == 1 and needle in lines[0]


@pytest.mark.ros  # starts `trajset bag record` (rclpy) in a child process
def test_sigkilled_record_leaves_no_temp_file_after_the_next_run(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    rec = subprocess.Popen(
        _trajset("bag", "record", "/nothing", "--out", str(out), "--duration", "60"), env=_env()
    )
    deadline = time.monotonic() + 30
    while not [p for p in tmp_path.iterdir() if p.name.startswith(".")]:
        assert time.monotonic() < deadline, "the recorder never created its temp file"
        time.sleep(0.1)
    rec.send_signal(signal.SIGKILL)
    rec.wait()
    proc = _run("bag", "record", "/nothing", "--out", str(out), "--duration", "0.5")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]


@pytest.mark.ros  # starts `trajset bag record` (rclpy) in a child process
@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_record_never_replaces_anything_but_a_regular_file(
    tmp_path: Path, capsys: Any, kind: str
) -> None:
    """Issue 27: `--overwrite --out /dev/full` replaced the device node, a FIFO too."""
    if kind == "device":
        out = Path("/dev/full")
        before = os.stat(out)
    else:
        out = tmp_path / "pipe.mcap"
        os.mkfifo(out)
        before = os.stat(out)
    assert cli_main(["bag", "record", "/t", "--out", str(out), "--overwrite"]) == 2
    line = _one_error_line(capsys, str(out))
    assert ("a device" if kind == "device" else "a FIFO") in line
    after = os.stat(out)
    assert (after.st_mode, after.st_ino, after.st_rdev) == (
        before.st_mode,
        before.st_ino,
        before.st_rdev,
    )
    # The writer checks again at the final rename: a destination that became a FIFO while
    # recording is not replaced; the finished recording is kept beside it.
    dest = tmp_path / "late.mcap"
    w = BagWriter(dest, keep_finished=True)
    w.add_topic(TopicSpec("/s", "std_msgs/msg/String"))
    w.write("/s", 1, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00")
    os.mkfifo(dest)
    with pytest.raises(OSError, match="kept as"):
        w.close()
    assert w.kept is not None and w.kept.is_file()
    assert stat.S_ISFIFO(os.stat(dest).st_mode)


def test_build_os_errors_say_run_again_only_where_it_helps(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: Any
) -> None:
    import errno

    from trajset_ros.cli.build import describe_build_os_error

    full = describe_build_os_error(OSError(errno.ENOSPC, "No space left on device", "/o/x"))
    assert full.startswith("/o/x: No space left on device; free some space and run again")
    big = describe_build_os_error(OSError(errno.EFBIG, "File too large", "/o/x"))
    assert "raise the file-size limit and run again" in big
    denied = describe_build_os_error(OSError(errno.EACCES, "Permission denied", "/o/x"))
    assert denied == "/o/x: Permission denied"
    # A real build into a folder it may not write: one line, exit 2, no resume hint.
    assert cli_main(["build", str(fixture_scenario_dir), "--out", "/proc/trajset_x"]) == 2
    line = _one_error_line(capsys, "/proc/trajset_x")
    assert "run again" not in line
