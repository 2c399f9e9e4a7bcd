"""Find the package's installed resources (``config/``, ``msg_defs/``, ``package.xml``).

The PyPI ROS wheels leave ``AMENT_PREFIX_PATH`` unset, so the ament index alone is not enough.
The lookup order is: the ament index (a colcon install or a sourced workspace), the Python
prefix the package is installed into (``<prefix>/share/trajset_ros``, a venv install), and the
source checkout that holds this module (an editable install or ``PYTHONPATH``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Final

PACKAGE_NAME: Final[str] = "trajset_ros"
FIXTURES_ENV: Final[str] = "TRAJSET_AV2_FIXTURES"
SOURCE_ROOT: Final[Path] = Path(__file__).resolve().parents[2]


def _ament_share_dirs() -> list[Path]:
    """``<prefix>/share/trajset_ros`` of each ament prefix whose index registers the package.

    In ``AMENT_PREFIX_PATH`` order. The ament resource index is a file layout (a marker file
    ``<prefix>/share/ament_index/resource_index/packages/<name>``); reading it directly keeps
    the core free of ROS packages (``ament_index_python.get_package_share_directory`` reads
    the same files).
    """
    out: list[Path] = []
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        marker = Path(prefix) / "share" / "ament_index" / "resource_index" / "packages"
        if (marker / PACKAGE_NAME).is_file():
            out.append(Path(prefix) / "share" / PACKAGE_NAME)
    return out


def _candidates() -> list[Path]:
    return [
        *_ament_share_dirs()[:1],
        Path(sys.prefix) / "share" / PACKAGE_NAME,
        SOURCE_ROOT,
    ]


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
