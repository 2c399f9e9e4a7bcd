"""The ``trajset`` command line: one sub-command group per module.

Each module in :data:`COMMAND_MODULES` exposes ``register(subparsers)``, which adds its
sub-commands and sets ``func`` (``args -> exit code``) on their parsers. Modules are imported
only when the CLI starts, so ``trajset --help`` stays cheap and no ROS is imported unless a
ROS sub-command runs.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import Final

COMMAND_MODULES: Final[tuple[str, ...]] = (
    "trajset_ros.cli.av2",
    "trajset_ros.cli.build",
    "trajset_ros.cli.classify",
    "trajset_ros.cli.synth",
    "trajset_ros.cli.bag",
    "trajset_ros.cli.demo",
    "trajset_ros.cli.evaluate",
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="trajset",
        description="Scene-specific anchor trajectory sets for motion forecasting (AV2, ROS 2).",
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
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args))
    except (ValueError, FileNotFoundError) as exc:
        print(f"trajset {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
