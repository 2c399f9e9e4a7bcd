"""Entry point of ``trajset_node`` (also ``python -m trajset_ros.node``).

Sets the process environment first (the user's DDS environment left as it is, the package's
DDS profile only with ``TRAJSET_DDS_PROFILE=1``; single-threaded BLAS), then imports and runs
the node of :mod:`trajset_ros.ros.node`. Nothing happens at import time.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence


def main(args: Sequence[str] | None = None, lifecycle: bool = False) -> int:
    """Run ``trajset_node`` until shut down.

    Args:
        args: ROS command-line arguments (default ``sys.argv``).
        lifecycle: run the lifecycle node (unconfigured until its manager configures it).

    Returns:
        Process exit code (2 on a refused parameter or manifest).
    """
    from trajset_ros.ros.env import use_user_dds

    use_user_dds()
    # The node's numpy work is small arrays: BLAS worker threads would only spin on the cores
    # the DDS threads and the node's subscribers need (set before numpy loads OpenBLAS).
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from trajset_ros.ros.node_process import main as run_node

    return run_node(args, lifecycle=lifecycle)


def lifecycle_main(args: Sequence[str] | None = None) -> int:
    """Run ``trajset_lifecycle_node`` (the managed node) until shut down."""
    return main(args, lifecycle=True)


if __name__ == "__main__":
    sys.exit(main())
