"""State-conditioned clusters: the scheme, the manifest record, the service's pick by speed."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from std_msgs.msg import Header
from support.fixture_map import FOCAL_XY, FOCAL_YAW, STRAIGHT_XY, STRAIGHT_YAW
from support.sets import write_fixture_sets, write_state_fixture_sets

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.ros.anchor_msgs import anchor_set_msg, scene_msg
from trajset_ros.ros.track_msgs import odometry_msg, track_query
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.sets.artifacts import ArtifactError, load_manifest
from trajset_ros.sets.clusters import ClusterScheme, ClusterSchemeError, ancestors

STATE = ClusterScheme()


def test_default_scheme_names_bins_and_parents() -> None:
    assert STATE.bin_labels == ("v00-01", "v01-05", "v05-10", "v10-15", "v15-up")
    assert len(STATE.speed_clusters) == 10 and STATE.clusters[:3] == (
        "non_intersection",
        "intersection",
        "all",
    )
    assert STATE.cluster_of("intersection", 7.0) == "intersection_v05-10"
    assert STATE.cluster_of("intersection", 5.0) == "intersection_v05-10"  # lower edge in
    assert STATE.cluster_of("non_intersection", 0.3) == "non_intersection_v00-01"
    assert STATE.cluster_of("non_intersection", 40.0) == "non_intersection_v15-up"
    assert STATE.cluster_of("intersection", math.nan) == "intersection"
    assert STATE.cluster_of("unknown", 7.0) == "all"
    assert STATE.serve_key("unknown", 7.0) == "unknown"
    assert ancestors(STATE, "intersection_v05-10") == ("intersection_v05-10", "intersection", "all")
    assert ClusterScheme.paper().clusters == ("non_intersection", "intersection", "all")
    assert ClusterScheme.paper().cluster_of("intersection", 7.0) == "intersection"
    assert ClusterScheme.from_dict(STATE.to_dict()) == STATE
    for bad in [(5.0, 1.0), (0.0, 1.0), (math.inf,), (1.0, 1.0)]:
        with pytest.raises(ClusterSchemeError, match=r"^speed_edges_mps: "):
            ClusterScheme(bad)


def test_rows_of_bins_every_scene_once() -> None:
    types = ["intersection", "non_intersection", "intersection", "unknown", "intersection"]
    speeds = [0.5, 12.0, 7.0, 3.0, 30.0]
    got = {c: STATE.rows_of(c, types, speeds).tolist() for c in STATE.speed_clusters}
    assert got["intersection_v00-01"] == [0] and got["intersection_v05-10"] == [2]
    assert got["intersection_v15-up"] == [4] and got["non_intersection_v10-15"] == [1]
    assert sorted(r for rows in got.values() for r in rows) == [0, 1, 2, 4]  # unknown: none


def test_speed_scheme_bins_every_scene_type_by_speed_alone() -> None:
    speed = ClusterScheme.named("speed")
    assert speed.name == "speed" and ClusterScheme.from_dict(speed.to_dict()) == speed
    assert speed != STATE and speed.bin_labels == STATE.bin_labels
    assert speed.speed_clusters == tuple(f"all_{b}" for b in STATE.bin_labels)
    for scene_type in ("intersection", "non_intersection", "unknown"):  # the tag does not pick
        assert speed.cluster_of(scene_type, 7.0) == "all_v05-10"
        assert speed.serve_key(scene_type, 7.0) == "all_v05-10"
    assert speed.cluster_of("intersection", math.nan) == "all"  # no speed: T_full
    assert ancestors(speed, "all_v05-10") == ("all_v05-10", "all")
    types = ["intersection", "non_intersection", "intersection", "unknown", "intersection"]
    speeds = [0.5, 12.0, 7.0, 3.0, 30.0]
    got = {c: speed.rows_of(c, types, speeds).tolist() for c in speed.speed_clusters}
    assert got == {
        "all_v00-01": [0],
        "all_v01-05": [3],
        "all_v05-10": [2],
        "all_v10-15": [1],
        "all_v15-up": [4],
    }
    assert speed.rows_of("all", types, speeds).tolist() == [0, 1, 2, 3, 4]


@pytest.fixture(scope="module")
def state_manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_state_fixture_sets(tmp_path_factory.mktemp("state"), STATE, k=200)


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


def test_manifest_records_the_scheme_and_old_manifests_still_load(
    state_manifest: Path, tmp_path: Path
) -> None:
    m = load_manifest(state_manifest)
    assert m.scheme == STATE
    assert set(m.serve) == set(STATE.serve_keys)
    assert len(m.load_served()) == len(STATE.serve_keys)
    old = load_manifest(write_fixture_sets(tmp_path / "old"))
    assert old.scheme == ClusterScheme.paper() and set(old.serve) == {
        "intersection",
        "non_intersection",
        "unknown",
    }
    # A state manifest that lacks a speed cluster's serve key is refused, naming it.
    doc = json.loads(state_manifest.read_text())
    del doc["serve"]["intersection_v05-10"]
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in state_manifest.parent.glob("*.npz"):
        (bad / f.name).symlink_to(f)
    (bad / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(ArtifactError, match=r"serve\.intersection_v05-10"):
        load_manifest(bad)


@pytest.mark.parametrize(
    ("vx", "want"),
    [(0.4, "intersection_v00-01"), (3.0, "intersection_v01-05"), (12.0, "intersection_v10-15")],
)
def test_service_picks_the_speed_cluster_from_the_twist(
    state_manifest: Path, fixture_map: VectorMap, vx: float, want: str
) -> None:
    svc = AnchorService.from_manifest(state_manifest, ServiceSettings())
    svc.install_map(svc.build_map_state(fixture_map))
    msg = odometry_msg("138951", 49_000_000_000, *FOCAL_XY, FOCAL_YAW, vx=vx, vy=0.0)
    r = svc.answer(track_query(msg))
    assert r.valid and r.scene_type == "intersection"
    assert r.cluster == want and r.set_name == f"{want}-random-k200"
    assert r.local_set is svc.sets[want].trajectories
    out = anchor_set_msg(r, Header())
    assert out.cluster == want and out.set_name == r.set_name
    assert json.loads(scene_msg(r, 0.001).data)["cluster"] == want


def test_service_without_speed_serves_the_scene_type_and_paper_ignores_speed(
    state_manifest: Path, fixture_map: VectorMap, tmp_path: Path
) -> None:
    svc = AnchorService.from_manifest(state_manifest, ServiceSettings())
    svc.install_map(svc.build_map_state(fixture_map))
    q = track_query(odometry_msg("7", 1, *STRAIGHT_XY, STRAIGHT_YAW, vx=math.nan))
    r = svc.answer(q)
    assert r.valid and r.scene_type == "non_intersection"
    assert r.cluster == "non_intersection" and r.set_name == "non_intersection-random-k200"
    paper = AnchorService.from_manifest(write_fixture_sets(tmp_path / "p"), ServiceSettings())
    paper.install_map(paper.build_map_state(fixture_map))
    r = paper.answer(track_query(odometry_msg("7", 1, *FOCAL_XY, FOCAL_YAW, vx=12.0)))
    assert r.cluster == "intersection" and r.set_name == paper.sets["intersection"].name


def test_scheme_errors_name_the_field_and_the_cli_the_flag() -> None:
    from trajset_ros.cli.argtypes import flag_error
    from trajset_ros.cli.build import BUILD_FLAGS
    from trajset_ros.sets.clusters import ClusterSchemeFieldError

    for make, flag in [
        (lambda: ClusterScheme((5.0, 1.0)), "--speed-bins"),
        (lambda: ClusterScheme.named("nope"), "--clusters"),
    ]:
        with pytest.raises(ClusterSchemeFieldError) as info:
            make()
        assert "--" not in str(info.value)
        assert str(flag_error(info.value, BUILD_FLAGS)).startswith(f"{flag}: ")
