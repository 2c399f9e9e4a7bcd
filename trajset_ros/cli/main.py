"""The ``trajset`` command line: one sub-command group per module.

Each module in :data:`COMMAND_MODULES` exposes ``register(subparsers)``, which adds its
sub-commands and sets ``func`` (``args -> exit code``) on their parsers. Modules are imported
only when the CLI starts, so ``trajset --help`` stays cheap and no ROS is imported unless a
ROS sub-command runs.

Errors end in one ``trajset <command>: error: ...`` line, never a traceback: exit 2 for bad
input (a :class:`ValueError`, hence every :class:`~trajset_ros.core.errors.TrajsetError`, or a
path that is missing, of the wrong kind or not permitted) and 1 for a failure while running (a
full disk, a file-size limit, an I/O error). ROS arguments (``--ros-args ... [--]``) are set
apart before parsing and handed to rclpy by the ROS sub-commands (``args.ros_args``).
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys
from collections.abc import Sequence
from typing import Final, NoReturn

from trajset_ros.core.budget import BudgetError, current_budget, set_budget

COMMAND_MODULES: Final[tuple[str, ...]] = (
    "trajset_ros.cli.av2",
    "trajset_ros.cli.build",
    "trajset_ros.cli.classify",
    "trajset_ros.cli.synth",
    "trajset_ros.cli.bag",
    "trajset_ros.cli.demo",
    "trajset_ros.cli.evaluate",
    "trajset_ros.cli.choose",
)
ROS_ARGS_FLAG: Final[str] = "--ros-args"
BUDGET_FLAG: Final[str] = "--budget"
_USAGE_ERRNOS: Final[frozenset[int]] = frozenset(
    {
        errno.ENOENT,
        errno.ENOTDIR,
        errno.EISDIR,
        errno.EEXIST,
        errno.EACCES,
        errno.EPERM,
        errno.ENAMETOOLONG,
        errno.ELOOP,
        errno.EROFS,
    }
)
"""OSError numbers that mean the path the user named cannot be used (exit 2, not 1)."""


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split ``--ros-args ... [--]`` blocks off the command line (as rclpy parses them).

    Returns:
        The arguments for argparse, and the ROS arguments (each block with its flag).
    """
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for item in argv:
        if item == ROS_ARGS_FLAG:
            inside = True
            ros.append(item)
        elif inside and item == "--":
            inside = False
        elif inside:
            ros.append(item)
        else:
            own.append(item)
    return own, ros


def split_budget_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Take every ``--budget KIND=SIZE`` (or ``--budget=KIND=SIZE``) off the command line.

    ``--budget`` is accepted anywhere (before or after the sub-command), so that any command
    reading files can raise a limit of :mod:`trajset_ros.core.budget`.

    Returns:
        The other arguments, and the budget items in order.

    Raises:
        ValueError: ``--budget`` without a value.
    """
    rest: list[str] = []
    items: list[str] = []
    it = iter(argv)
    for item in it:
        if item == BUDGET_FLAG:
            value = next(it, None)
            if value is None:
                raise BudgetError(f"{BUDGET_FLAG}: expected KIND=SIZE")
            items.append(value)
        elif item.startswith(BUDGET_FLAG + "="):
            items.append(item[len(BUDGET_FLAG) + 1 :])
        else:
            rest.append(item)
    return rest, items


def describe_os_error(exc: OSError) -> str:
    """One line naming the path(s) and the fault of an OSError (no ``[Errno N]`` noise)."""
    what = exc.strerror or str(exc)
    paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
    if not paths:
        return what
    return f"{' -> '.join(paths)}: {what}"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (sub-parsers inherit the class)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = _Parser(
        prog="trajset",
        description="Scene-specific anchor trajectory sets for motion forecasting (AV2, ROS 2).",
    )
    parser.add_argument(
        BUDGET_FLAG,
        action="append",
        metavar="KIND=SIZE",
        help="raise (or lower) an input limit for this run, anywhere on the line, e.g. "
        "--budget mcap_chunk=1G --budget parquet_rows=50000000 "
        "(kinds and defaults: docs/limits.md)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``trajset``.

    Args:
        argv: arguments (default ``sys.argv[1:]``).

    Returns:
        Process exit code: 0 on success, 1 on a failed run, 2 on a usage or input error.
    """
    parser = build_parser()
    own, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    try:
        own, budget_items = split_budget_args(own)
        if budget_items:
            set_budget(current_budget().with_items(budget_items, BUDGET_FLAG))
    except ValueError as exc:
        parser.error(str(exc))
    args = parser.parse_args(own)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    if ros_args and not getattr(args, "takes_ros_args", False):
        parser.error(f"trajset {args.command} takes no {ROS_ARGS_FLAG}")
    args.ros_args = ros_args
    where = f"trajset {args.command}: error:"
    try:
        return int(func(args))
    except ValueError as exc:
        print(f"{where} {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{where} {describe_os_error(exc)}", file=sys.stderr)
        return 2 if exc.errno in _USAGE_ERRNOS else 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
