"""``--random-seeds``: one seed per (cluster, size), chosen on Ran-Samp and shared by its
thresholded and RIDS sets (issue 26), on a real build of a few synthetic AV2-format scenes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from trajset_ros.build.builder import build
from trajset_ros.build.config import BuildConfig
from trajset_ros.build.specs import set_seeds
from trajset_ros.cli import main as cli
from trajset_ros.report.protocol import broken_pairings, pairing_summary
from trajset_ros.report.records import load_build
from trajset_ros.sets.artifacts import load_manifest, load_set
from trajset_ros.sets.clusters import ClusterScheme


@pytest.fixture(scope="module")
def sets_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    data = tmp_path_factory.mktemp("synth")
    assert cli.main(["synth", str(data), "--scenes", "24", "--seed", "4"]) == 0
    out = tmp_path_factory.mktemp("sets")
    build(
        BuildConfig(
            data_root=data,
            out=out,
            sizes=(3, 5),
            samplers=("random", "random-threshold", "rids"),
            taus=(0.2,),
            dac_scenes=2,
            workers=1,
            chunk_size=8,
            progress=False,
            random_seeds=3,
            clusters=ClusterScheme.paper(),
        )
    )
    return out


def _rows(traj: np.ndarray) -> set[bytes]:
    return {np.ascontiguousarray(t).tobytes() for t in traj}


def test_every_pairing_shares_its_ran_samp_seed(sets_dir: Path) -> None:
    b = load_build(sets_dir)
    checked, broken = broken_pairings(b)
    assert checked == len(b.clusters()) * len(b.sizes()) and broken == []
    assert pairing_summary(b).startswith(f"Pairings: {checked} (cluster, size)")
    for r in b.records:
        p = r.protocol
        assert p["random_seeds"] == 3 and p["chosen_on"] == "random"
        assert r.seed == p["chosen_seed"] in set_seeds(0, r.cluster, r.requested_size, 3)
        rnd = b.get(r.cluster, "random", r.requested_size)
        assert rnd is not None and rnd.protocol["lb_min_ade_by_seed"] == p["lb_min_ade_by_seed"]
        # the seed of lowest Ran-Samp LB.minADE on the pool
        ades = p["lb_min_ade_by_seed"]
        assert rnd.lb[r.cluster]["lb_min_ade"] == pytest.approx(min(ades))


def test_the_thresholded_set_thins_and_rids_refills_its_ran_samp_set(sets_dir: Path) -> None:
    m = load_manifest(sets_dir)
    sets = {name: load_set(sets_dir / e["file"]) for name, e in m.sets.items()}
    for name, s in sets.items():
        meta = s.metadata
        if meta["sampler"] != "random-threshold":
            continue
        cluster, k, tau = meta["cluster"], meta["requested_size"], meta["params"]["tau"]
        rnd = sets[f"{cluster}-random-k{k}"]
        rids = sets[f"{cluster}-rids-tau{tau:g}-k{k}"]
        assert meta["seed"] == rnd.metadata["seed"] == rids.metadata["seed"], name
        thinned = _rows(s.trajectories)
        assert thinned <= _rows(rnd.trajectories), name
        assert thinned <= _rows(rids.trajectories), name
