"""Find the package's installed resources (``config/``, ``msg_defs/``, ``package.xml``).

The PyPI ROS wheels leave ``AMENT_PREFIX_PATH`` unset, so the ament index alone is not enough.
The lookup order is: the ament index (a colcon install or a sourced workspace), the Python
prefix the package is installed into (``<prefix>/share/trajset_ros``, a venv install), and the
source checkout that holds this module (an editable install or ``PYTHONPATH``).
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import Final

PACKAGE_NAME: Final[str] = "trajset_ros"
FIXTURES_ENV: Final[str] = "TRAJSET_AV2_FIXTURES"
SOURCE_ROOT: Final[Path] = Path(__file__).resolve().parents[2]


def _candidates() -> list[Path]:
    out: list[Path] = []
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import (
                PackageNotFoundError,
                get_package_share_directory,
            )

            with contextlib.suppress(PackageNotFoundError):
                out.append(Path(get_package_share_directory(PACKAGE_NAME)))
        except ImportError:
            pass
    out.append(Path(sys.prefix) / "share" / PACKAGE_NAME)
    out.append(SOURCE_ROOT)
    return out


def share_dir(required: str = "package.xml") -> Path:
    """The first resource folder that holds ``required``.

    Args:
        required: a file or folder that must exist in it.

    Returns:
        The folder.

    Raises:
        FileNotFoundError: no candidate holds it (the message lists where it looked).
    """
    tried = _candidates()
    for cand in tried:
        if (cand / required).exists():
            return cand
    raise FileNotFoundError(
        f"{PACKAGE_NAME}: cannot find '{required}' in any of " + ", ".join(map(str, tried))
    )


def config_path(name: str = "trajset_node.yaml") -> Path:
    """Path of a file in ``config/``."""
    return share_dir(f"config/{name}") / "config" / name


def msg_defs_dir() -> Path:
    """The ``msg_defs/`` folder."""
    return share_dir("msg_defs") / "msg_defs"


def fixtures_root() -> Path:
    """The real AV2 fixture folder: ``$TRAJSET_AV2_FIXTURES``, else ``../shared/fixtures/av2``.

    The folder beside the source checkout is where the project's fixture data lives (it is
    never copied into the repository); it may be absent, and callers say so.
    """
    default = SOURCE_ROOT.parent / "shared" / "fixtures" / "av2"
    return Path(os.environ.get(FIXTURES_ENV, str(default)))
