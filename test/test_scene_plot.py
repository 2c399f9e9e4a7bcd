from __future__ import annotations

from pathlib import Path

import numpy as np

from trajset_ros.av2.vector_map import VectorMap
from trajset_ros.report.scene_plot import plot_scene


def test_scene_plot_writes_a_png(fixture_map_path: Path, tmp_path: Path) -> None:
    m = VectorMap.from_file(fixture_map_path)
    p = np.array([-421.92, 1445.48])
    anchors = p + np.cumsum(np.random.default_rng(0).normal(size=(40, 60, 2)), axis=1)
    kept = np.arange(40) % 3 != 0
    out = plot_scene(
        m,
        tmp_path / "s.png",
        anchors_map=anchors,
        kept=kept,
        history=p[None] - [[0, 1]],
        title="fixture",
    )
    from PIL import Image

    with Image.open(out) as img:
        assert img.format == "PNG" and img.size[0] > 300
        arr = np.asarray(img.convert("RGB"))
    assert arr.std() > 5  # not a blank canvas
