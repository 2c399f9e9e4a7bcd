"""The package's one exception root.

Every error the package raises on purpose derives from :class:`TrajsetError` (itself a
``ValueError``, so callers that caught ``ValueError`` keep working). Entry points catch it and
print one line naming the file, field, message or argument at fault.
"""

from __future__ import annotations


class TrajsetError(ValueError):
    """Root of every error raised on purpose by trajset_ros; the message names what is wrong."""
