"""The bag tools' exception: a bag that cannot be read or written."""

from __future__ import annotations

from trajset_ros.core.errors import TrajsetError


class BagError(TrajsetError):
    """A bag that cannot be read or written; the message names the file and the fault."""
