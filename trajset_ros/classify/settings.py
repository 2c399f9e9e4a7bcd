"""Classifier settings of Algorithm 1 (SPEC section 3) and the named presets.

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


class ClassifierSettingsError(TrajsetError):
    """Classifier settings out of range; the message names the field."""


@dataclass(frozen=True)
class ClassifierSettings:
    """Parameters of Algorithm 1 (SPEC section 3); the defaults are the paper's.

    Attributes:
        search_radius_m: candidate lanes pass within this distance of the position.
        heading_threshold_deg: candidate lanes run within this angle of the heading (10 deg in
            the paper).
        max_goal_distance_m: bound on the travelled centerline length from the position to the
            start of a goal lane; None = unbounded (the paper).
        dfs_roots: ``source`` (SPEC default) or ``all_candidates`` (the paper's text).
        goal_horizon_s: if set, the bound is ``speed * goal_horizon_s + goal_margin_m`` for a
            call that passes a finite speed (else ``max_goal_distance_m`` applies).
        goal_margin_m: margin added to the speed-dependent bound.
        tag_rule: ``any`` (SPEC: 1 if any goal lane is an intersection lane) or ``first``
            (Algorithm 1 read literally: the first goal lane in DFS order decides).
    """

    search_radius_m: float = 5.0
    heading_threshold_deg: float = 10.0
    max_goal_distance_m: float | None = None
    dfs_roots: DfsRoots = "source"
    goal_horizon_s: float | None = None
    goal_margin_m: float = 10.0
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
        """The travelled-distance bound for a track moving at ``speed`` (None = unbounded).

        Args:
            speed: the track's speed at t=49 in m/s, or None.

        Returns:
            ``speed * goal_horizon_s + goal_margin_m`` when ``goal_horizon_s`` is set and the
            speed is finite, else ``max_goal_distance_m``.
        """
        if self.goal_horizon_s is not None and speed is not None and math.isfinite(speed):
            return abs(speed) * self.goal_horizon_s + self.goal_margin_m
        return self.max_goal_distance_m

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
    "speed_bound": ClassifierSettings(goal_horizon_s=6.0, goal_margin_m=10.0),
    "all_candidates": ClassifierSettings(dfs_roots="all_candidates"),
    "all_candidates_speed_bound": ClassifierSettings(
        dfs_roots="all_candidates", goal_horizon_s=6.0, goal_margin_m=10.0
    ),
    "bound_50m": ClassifierSettings(max_goal_distance_m=50.0),
    "literal_first_lane": ClassifierSettings(tag_rule="first"),
}
"""Named settings compared by ``trajset classify --eval`` (``paper`` is the default)."""
