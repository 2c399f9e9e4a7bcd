"""Classifier settings of Algorithm 1 (SPEC section 3) and the named presets.

The default goal search is bounded by reach (SPEC 3, revised): goal lanes are the lanes the
focal track can enter within ``speed x goal_horizon_s + goal_margin_m`` of travelled
centerline, so the tag does not depend on how large the map crop is. The unbounded search of
the paper's text is the preset ``paper_unbounded``.

The one home of the classifier's fields, defaults and validation: the builder, the node, the
CLI and ``config/trajset_node.yaml`` all take them from :class:`ClassifierSettings` (a test
checks the shipped params file against these defaults).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final, Literal

from trajset_ros.core.errors import TrajsetError

DfsRoots = Literal["source", "all_candidates"]
TagRule = Literal["any", "first"]
DFS_ROOTS: Final[tuple[str, ...]] = ("source", "all_candidates")
TAG_RULES: Final[tuple[str, ...]] = ("any", "first")
GOAL_HORIZON_S: Final[float] = 6.0
"""Reach bound horizon (SPEC 3): the 6 s forecast horizon."""
GOAL_MARGIN_M: Final[float] = 10.0
"""Reach bound margin (SPEC 3)."""


class ClassifierSettingsError(TrajsetError):
    """Classifier settings out of range; the message names the field."""


@dataclass(frozen=True)
class ClassifierSettings:
    """Parameters of Algorithm 1 (SPEC section 3); the defaults are the SPEC's.

    Attributes:
        search_radius_m: candidate lanes pass within this distance of the position.
        heading_threshold_deg: candidate lanes run within this angle of the heading (10 deg in
            the paper).
        max_goal_distance_m: fixed cap on the travelled centerline length from the position to
            the start of a goal lane; None = no cap.
        dfs_roots: ``source`` (SPEC default) or ``all_candidates`` (the paper's text).
        goal_horizon_s: the reach bound is ``speed * goal_horizon_s + goal_margin_m`` (SPEC
            default 6 s); None = no reach bound (``paper_unbounded``). A call without a finite
            speed is bounded as a standing vehicle (``goal_margin_m``), never unbounded.
        goal_margin_m: margin added to the reach bound (SPEC default 10 m).
        tag_rule: ``any`` (SPEC: 1 if any goal lane is an intersection lane) or ``first``
            (Algorithm 1 read literally: the first goal lane in DFS order decides).
    """

    search_radius_m: float = 5.0
    heading_threshold_deg: float = 10.0
    max_goal_distance_m: float | None = None
    dfs_roots: DfsRoots = "source"
    goal_horizon_s: float | None = GOAL_HORIZON_S
    goal_margin_m: float = GOAL_MARGIN_M
    tag_rule: TagRule = "any"

    def __post_init__(self) -> None:
        """Validate the fields.

        Raises:
            ClassifierSettingsError: a field out of range, naming it.
        """
        _positive("search_radius_m", self.search_radius_m)
        _positive("heading_threshold_deg", self.heading_threshold_deg)
        if self.heading_threshold_deg > 180.0:
            raise ClassifierSettingsError(
                f"heading_threshold_deg: must be at most 180, got {self.heading_threshold_deg}"
            )
        if self.max_goal_distance_m is not None:
            _non_negative("max_goal_distance_m", self.max_goal_distance_m)
        if self.goal_horizon_s is not None:
            _non_negative("goal_horizon_s", self.goal_horizon_s)
        _non_negative("goal_margin_m", self.goal_margin_m)
        if self.dfs_roots not in DFS_ROOTS:
            raise ClassifierSettingsError(
                f"dfs_roots: expected one of {DFS_ROOTS}, got {self.dfs_roots!r}"
            )
        if self.tag_rule not in TAG_RULES:
            raise ClassifierSettingsError(
                f"tag_rule: expected one of {TAG_RULES}, got {self.tag_rule!r}"
            )

    @property
    def cos_threshold(self) -> float:
        """cos(heading_threshold_deg): the dot-product threshold of the heading test."""
        return math.cos(math.radians(self.heading_threshold_deg))

    def goal_distance_bound(self, speed: float | None) -> float | None:
        """The travelled-distance bound of the goal search (Algorithm 1, line 7; None = none).

        With ``goal_horizon_s`` set (the default), the reach bound is
        ``|speed| * goal_horizon_s + goal_margin_m``. A speed that is None or not finite is
        read as 0 (a standing vehicle: ``goal_margin_m``): an unknown speed never widens the
        search to whatever the map crop holds. ``max_goal_distance_m``, when set, caps it.

        Args:
            speed: the track's speed at t=49 in m/s, or None.

        Returns:
            The bound in metres, or None for the unbounded search (``goal_horizon_s`` and
            ``max_goal_distance_m`` both None).
        """
        if self.goal_horizon_s is None:
            return self.max_goal_distance_m
        v = abs(speed) if speed is not None and math.isfinite(speed) else 0.0
        reach = v * self.goal_horizon_s + self.goal_margin_m
        return reach if self.max_goal_distance_m is None else min(reach, self.max_goal_distance_m)

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-serializable dict."""
        return {
            "search_radius_m": self.search_radius_m,
            "heading_threshold_deg": self.heading_threshold_deg,
            "max_goal_distance_m": self.max_goal_distance_m,
            "dfs_roots": self.dfs_roots,
            "goal_horizon_s": self.goal_horizon_s,
            "goal_margin_m": self.goal_margin_m,
            "tag_rule": self.tag_rule,
        }

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> ClassifierSettings:
        """Settings from a dict (e.g. node parameters); unknown keys are an error.

        Raises:
            ClassifierSettingsError: an unknown key or a value out of range.
        """
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(doc) - known)
        if unknown:
            raise ClassifierSettingsError(f"unknown classifier setting(s): {', '.join(unknown)}")
        return cls(**doc)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _positive(name: str, value: float) -> None:
    if not _is_number(value) or not math.isfinite(value) or value <= 0:
        raise ClassifierSettingsError(f"{name}: must be a finite number > 0, got {value!r}")


def _non_negative(name: str, value: float) -> None:
    if not _is_number(value) or not math.isfinite(value) or value < 0:
        raise ClassifierSettingsError(f"{name}: must be a finite number >= 0, got {value!r}")


SETTING_PRESETS: Final[dict[str, ClassifierSettings]] = {
    "paper": ClassifierSettings(),
    "paper_unbounded": ClassifierSettings(goal_horizon_s=None),
    "all_candidates": ClassifierSettings(dfs_roots="all_candidates"),
    "all_candidates_unbounded": ClassifierSettings(dfs_roots="all_candidates", goal_horizon_s=None),
    "bound_50m": ClassifierSettings(goal_horizon_s=None, max_goal_distance_m=50.0),
    "literal_first_lane": ClassifierSettings(tag_rule="first"),
}
"""Named settings compared by ``trajset classify --eval``.

``paper`` is the SPEC's default (``ClassifierSettings()``: DFS from the source bounded by
reach); ``paper_unbounded`` is the unbounded search of the paper's text; ``_unbounded`` names
the presets without the reach bound; ``bound_50m`` is a fixed 50 m bound instead of it.
"""
