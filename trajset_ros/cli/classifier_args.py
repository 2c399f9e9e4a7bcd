"""The classifier flags of ``trajset build`` and ``trajset classify``, defined once.

``--setting PRESET`` picks one of ``SETTING_PRESETS`` (default ``paper``: the SPEC's defaults
of :class:`~trajset_ros.classify.settings.ClassifierSettings`, the goal search bounded by
reach; ``paper_unbounded``: the paper's unbounded search); each field flag given overrides
that preset's field. A flag not given leaves the preset's value, so no default is written
here. ``none`` unsets an optional bound (``--max-goal-distance none``).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any, Final

from trajset_ros.classify.settings import (
    DFS_ROOTS,
    SETTING_PRESETS,
    TAG_RULES,
    ClassifierSettings,
)

DEFAULT_PRESET: Final[str] = "paper"


def _float_or_none(text: str) -> float | None:
    if text.strip().lower() == "none":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a number or 'none', got {text!r}") from None


@dataclass(frozen=True)
class ClassifierFlag:
    """One command-line flag of a :class:`ClassifierSettings` field.

    Attributes:
        flag: the option string.
        field: the settings field it sets (also the argparse ``dest``).
        metavar: the value's name in the help.
        choices: the allowed values (None: a number).
        optional: whether ``none`` is accepted (a field that may be None).
        what: what the field does, for the help (empty: the field name says it).
    """

    flag: str
    field: str
    metavar: str
    choices: tuple[str, ...] | None = None
    optional: bool = False
    what: str = ""


CLASSIFIER_FLAGS: Final[tuple[ClassifierFlag, ...]] = (
    ClassifierFlag("--search-radius", "search_radius_m", "M"),
    ClassifierFlag("--heading-threshold", "heading_threshold_deg", "DEG"),
    ClassifierFlag(
        "--max-goal-distance",
        "max_goal_distance_m",
        "M",
        optional=True,
        what="fixed cap on the goal search's travelled length, 'none': no cap",
    ),
    ClassifierFlag("--dfs-roots", "dfs_roots", "ROOTS", choices=DFS_ROOTS),
    ClassifierFlag(
        "--goal-horizon",
        "goal_horizon_s",
        "S",
        optional=True,
        what="reach bound speed x S + margin; 'none': unbounded (the paper's text)",
    ),
    ClassifierFlag("--goal-margin", "goal_margin_m", "M", what="margin of the reach bound"),
    ClassifierFlag("--tag-rule", "tag_rule", "RULE", choices=TAG_RULES),
)


def add_classifier_args(parser: argparse.ArgumentParser) -> None:
    """Add ``--setting`` and one flag per classifier field to a parser.

    Args:
        parser: the sub-command's parser.
    """
    group = parser.add_argument_group(
        "classifier (Algorithm 1, SPEC 3)",
        f"--setting picks a preset (default {DEFAULT_PRESET}: the goal search bounded by reach, "
        "SPEC 3; paper_unbounded: the paper's unbounded search); a field flag overrides its "
        "field",
    )
    group.add_argument(
        "--setting",
        default=DEFAULT_PRESET,
        choices=sorted(SETTING_PRESETS),
        help=f"classifier preset (default: {DEFAULT_PRESET})",
    )
    defaults = ClassifierSettings()
    for f in CLASSIFIER_FLAGS:
        default = getattr(defaults, f.field)
        shown = "none" if default is None else f"{default:g}" if f.choices is None else default
        kwargs: dict[str, Any] = {"metavar": f.metavar}
        if f.choices is not None:
            kwargs["choices"] = f.choices
            kwargs["metavar"] = "{" + ",".join(f.choices) + "}"
        else:
            kwargs["type"] = _float_or_none if f.optional else float
        group.add_argument(
            f.flag,
            dest=f.field,
            default=argparse.SUPPRESS,
            help=f"{f.field}{': ' + f.what if f.what else ''} (default: {shown})",
            **kwargs,
        )


def classifier_settings(args: argparse.Namespace) -> ClassifierSettings:
    """The settings the flags ask for: the ``--setting`` preset with the flags given applied.

    Raises:
        ClassifierSettingsError: a value out of range (the message names the field).
    """
    doc = SETTING_PRESETS[args.setting].to_dict()
    given = vars(args)
    for f in CLASSIFIER_FLAGS:
        if f.field in given:
            doc[f.field] = given[f.field]
    return ClassifierSettings.from_dict(doc)
