"""The named cases of the node's pruning rule (SPEC section 4): each answer's ``dac_mode``.

The serving core (``trajset_ros.dac.prune``) sets exactly one of these per valid answer; the
node carries it in the AnchorSet, the scene JSON and ``/diagnostics`` (a count per mode), and
``trajset evaluate`` reports a stratum per mode. A rejected answer carries ``""``.
"""

from __future__ import annotations

from typing import Final

DAC_MODE_OFF: Final[str] = "off"
"""DAC disabled (``dac.enabled`` false, or a map without a drivable area): all K served."""
DAC_MODE_STRICT: Final[str] = "strict"
"""Pruned by the exact drivable area (margin 0): every served point lies inside."""
DAC_MODE_MARGIN: Final[str] = "margin"
"""Pruned by the drivable area grown by ``dac.margin_m``."""
DAC_MODE_OWN_REGION: Final[str] = "own_region"
"""Pruned by the drivable area united with the agent's own region (its pose and recent path)."""
DAC_MODE_OFF_ROAD_UNPRUNED: Final[str] = "off_road_unpruned"
"""The agent stands off the drivable area: it is never pruned as if it were on it, all K served."""
DAC_MODE_FALLBACK: Final[str] = "fallback"
"""Fewer than ``dac.min_kept`` anchors survived: the fallback of ``trajset_ros.dac.prune``."""

DAC_MODES: Final[tuple[str, ...]] = (
    DAC_MODE_OFF,
    DAC_MODE_STRICT,
    DAC_MODE_MARGIN,
    DAC_MODE_OWN_REGION,
    DAC_MODE_OFF_ROAD_UNPRUNED,
    DAC_MODE_FALLBACK,
)
"""Every ``dac_mode`` a valid answer can carry, in the order diagnostics list them."""
