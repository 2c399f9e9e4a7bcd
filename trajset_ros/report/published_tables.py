"""The paper's Tables 1-4, cell by cell, as published (the fidelity rows compare them).

Transcribed from the paper's LaTeX (``table:1``, ``table:Comparison_between_different_sets``,
``table:ran_samp@0.5``, ``table:ran_samp@0.2``). Values are LB.minADE in metres, DAC as a
share, and set sizes as anchor counts. None: the paper's dash (no value). Table 2's RIDS is
taken at the paper's RIDS threshold, 0.2 m (Experiments, the RIDS paragraph).
"""

from __future__ import annotations

from typing import Final

from trajset_ros.core.constants import CLUSTER_INTERSECTION, CLUSTER_NON_INTERSECTION

# The paper's pool: "199,489 training samples or scenes" (Experiments); its clusters' sizes
# are not given.
PAPER_TFULL_SCENES: Final[int] = 199_489
# The nominal sizes of every table (1k ... 5k).
PAPER_SIZES: Final[tuple[int, ...]] = (1000, 1500, 2000, 2500, 3000, 4000, 5000)

# Table 1, Metric Driven: size -> (LB.minADE, DAC).
TABLE1_METRIC: Final[dict[int, tuple[float, float]]] = dict(
    zip(
        PAPER_SIZES,
        [
            (0.633, 0.525),
            (0.587, 0.520),
            (0.558, 0.499),
            (0.525, 0.494),
            (0.511, 0.490),
            (0.482, 0.481),
            (0.451, 0.486),
        ],
        strict=True,
    )
)
# Table 1, Ran-Samp (0.2m): size -> (LB.minADE, DAC, size after threshold, thresholded LB,
# thresholded DAC).
TABLE1_RANDOM: Final[dict[int, tuple[float, float, int, float, float]]] = dict(
    zip(
        PAPER_SIZES,
        [
            (0.771, 0.611, 854, 0.782, 0.673),
            (0.710, 0.627, 1246, 0.737, 0.662),
            (0.661, 0.607, 1642, 0.667, 0.664),
            (0.617, 0.615, 2067, 0.621, 0.678),
            (0.598, 0.608, 2450, 0.603, 0.682),
            (0.559, 0.606, 3237, 0.564, 0.671),
            (0.532, 0.634, 4023, 0.538, 0.675),
        ],
        strict=True,
    )
)

# Table 2: (sampler, cluster) -> size -> (LB.minADE, LB.minADE w/ T_full, DAC).
_T2 = tuple[float, float | None, float]
TABLE2: Final[dict[tuple[str, str], dict[int, _T2]]] = {
    ("metric", CLUSTER_NON_INTERSECTION): dict(
        zip(
            PAPER_SIZES,
            [
                (0.592, 0.670, 0.694),
                (0.531, 0.628, 0.673),
                (0.500, 0.593, 0.677),
                (0.472, 0.567, 0.664),
                (0.443, 0.544, 0.704),
                (0.416, 0.527, 0.692),
                (0.388, 0.491, 0.687),
            ],
            strict=True,
        )
    ),
    ("metric", CLUSTER_INTERSECTION): dict(
        zip(
            PAPER_SIZES,
            [
                (0.722, 0.735, 0.518),
                (0.667, 0.672, 0.500),
                (0.621, 0.639, 0.490),
                (0.599, 0.608, 0.484),
                (0.575, 0.585, 0.477),
                (0.547, 0.553, 0.468),
                (0.510, 0.528, 0.469),
            ],
            strict=True,
        )
    ),
    ("random", CLUSTER_NON_INTERSECTION): dict(
        zip(
            PAPER_SIZES,
            [
                (0.727, 0.830, 0.827),
                (0.673, 0.748, 0.831),
                (0.601, 0.685, 0.823),
                (0.568, 0.654, 0.842),
                (0.549, 0.630, 0.833),
                (0.498, 0.597, 0.835),
                (0.453, 0.552, 0.863),
            ],
            strict=True,
        )
    ),
    ("random", CLUSTER_INTERSECTION): dict(
        zip(
            PAPER_SIZES,
            [
                (0.874, 0.892, 0.691),
                (0.789, 0.813, 0.664),
                (0.729, 0.746, 0.663),
                (0.690, 0.709, 0.678),
                (0.659, 0.688, 0.692),
                (0.606, 0.624, 0.681),
                (0.579, 0.587, 0.679),
            ],
            strict=True,
        )
    ),
    ("rids", CLUSTER_NON_INTERSECTION): dict(
        zip(
            PAPER_SIZES,
            [
                (0.712, None, 0.824),
                (0.661, None, 0.827),
                (0.591, None, 0.826),
                (0.557, None, 0.836),
                (0.532, None, 0.829),
                (0.488, None, 0.839),
                (0.455, None, 0.850),
            ],
            strict=True,
        )
    ),
    ("rids", CLUSTER_INTERSECTION): dict(
        zip(
            PAPER_SIZES,
            [
                (0.866, None, 0.689),
                (0.779, None, 0.658),
                (0.717, None, 0.656),
                (0.676, None, 0.650),
                (0.651, None, 0.682),
                (0.598, None, 0.688),
                (0.572, None, 0.681),
            ],
            strict=True,
        )
    ),
}
# The tau of Table 2's RIDS rows.
TABLE2_RIDS_TAU: Final[float] = 0.2

# Tables 3 (tau 0.5) and 4 (tau 0.2): tau -> size -> (after threshold, thresholded LB,
# LB w/ T_full (the plain Ran-Samp set), thresholded DAC, RIDS LB, RIDS DAC).
_T34 = tuple[int, float, float, float, float, float]
TABLES_3_4: Final[dict[float, dict[int, _T34]]] = {
    0.5: dict(
        zip(
            PAPER_SIZES,
            [
                (713, 0.807, 0.780, 0.645, 0.747, 0.641),
                (993, 0.770, 0.710, 0.623, 0.694, 0.619),
                (1268, 0.704, 0.661, 0.608, 0.615, 0.617),
                (1496, 0.659, 0.617, 0.616, 0.585, 0.600),
                (1684, 0.647, 0.598, 0.608, 0.564, 0.591),
                (2204, 0.622, 0.559, 0.590, 0.526, 0.576),
                (2645, 0.597, 0.532, 0.582, 0.497, 0.562),
            ],
            strict=True,
        )
    ),
    0.2: dict(
        zip(
            PAPER_SIZES,
            [
                (854, 0.782, 0.780, 0.673, 0.752, 0.676),
                (1246, 0.737, 0.710, 0.662, 0.712, 0.662),
                (1642, 0.666, 0.661, 0.664, 0.635, 0.680),
                (2067, 0.621, 0.617, 0.678, 0.599, 0.676),
                (2450, 0.603, 0.598, 0.682, 0.572, 0.671),
                (3237, 0.564, 0.559, 0.671, 0.534, 0.670),
                (4023, 0.538, 0.532, 0.675, 0.503, 0.663),
            ],
            strict=True,
        )
    ),
}


def table1_removed_shares() -> list[float]:
    """The share of each Ran-Samp set the 0.2 m threshold removed, per Table 1 size."""
    return [1.0 - TABLE1_RANDOM[k][2] / k for k in PAPER_SIZES]
