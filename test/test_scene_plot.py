"""The scene picture draws what it is given: the map, the anchors, and which were pruned."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.report.scene_plot import plot_scene

FOCAL = np.array([-421.92, 1445.48])


def _rgb(path: Path) -> Any:
    with Image.open(path) as img:
        assert img.format == "PNG" and img.size[0] > 300
        return np.asarray(img.convert("RGB")).astype(np.int32)


def test_scene_plot_draws_the_anchors_and_marks_the_pruned_ones(
    fixture_map_path: Path, tmp_path: Path
) -> None:
    m = VectorMap.from_file(fixture_map_path)
    anchors = FOCAL + np.cumsum(np.random.default_rng(0).normal(size=(40, 60, 2)), axis=1)
    kept = np.arange(40) % 3 != 0
    history = FOCAL[None] - [[0, 1]]

    def draw(name: str, **kw: Any) -> Any:
        return _rgb(plot_scene(m, tmp_path / name, history=history, title="fixture", **kw))

    bare = draw("bare.png")
    mixed = draw("mixed.png", anchors_map=anchors, kept=kept)
    all_kept = draw("all_kept.png", anchors_map=anchors, kept=np.ones(40, bool))
    assert bare.std() > 5  # the map is drawn: not a blank canvas
    assert (np.abs(mixed - bare).sum(axis=2) > 30).sum() > 500  # the anchors are drawn
    # The mask is drawn: where the pictures differ, the pruned anchors are red, the kept blue.
    differ = np.abs(mixed - all_kept).sum(axis=2) > 30
    assert differ.sum() > 200
    redness = lambda img: (img[..., 0] - img[..., 2])[differ].mean()  # noqa: E731
    assert redness(mixed) > redness(all_kept) + 20
