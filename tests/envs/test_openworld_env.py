"""Open-world scoring in the environment: ReID-Acc, OOD-AUC-PR, UnknownAsKnown on hand-made episodes."""
from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import walking_dataset
from mot_bench.data.sequence import Dataset, GroundTruth, Sequence, SequenceInfo, Tracks
from mot_bench.data.actions import update_to_action
from mot_bench.envs.tracking import TrackingEnv
from mot_bench.errors import ActionError, ConfigError
from mot_bench.metrics.openworld import (OPEN_WORLD_KEYS, SCORE_DECIMALS, add_open_world_counts,
                                         evaluate_open_world, person_mapper, summarize_open_world)
from mot_bench.metrics.ranking import auc_pr
from mot_bench.protocol import Cell
from mot_bench.run.aggregate import aggregate
from mot_bench.run import CellResult
from mot_bench.tracker import TrackUpdate

# four people, ids are global identities 10, 20, 30, 40, standing still in two frames
PEOPLE = {10: (10.0, 10.0), 20: (40.0, 10.0), 30: (70.0, 10.0), 40: (100.0, 10.0)}
GALLERY = [10, 20, 99]  # 30 and 40 are unknown to the "model"


def people_dataset(name: str = "room", frames: int = 2) -> Dataset:
    rows = [(t, pid, x, y, 10.0, 20.0) for t in range(1, frames + 1) for pid, (x, y) in PEOPLE.items()]
    arr = np.array(rows)
    gt = GroundTruth(arr[:, 0], arr[:, 1], arr[:, 2:6])
    seq = Sequence(SequenceInfo(name, 30.0, 160, 60, frames, "test"), None, gt)
    return Dataset(f"test:{name}", "test", {name: seq}, meta={"identities_global": True})


def box(pid: int, dx: float = 0.0) -> list[float]:
    x, y = PEOPLE[pid]
    return [x + dx, y, 10.0, 20.0]


# (track id, box, identity, id_score) per frame
EPISODE = {
    1: [(1, box(10), 10, 0.9), (2, box(20), 99, 0.8), (3, box(30), -1, 0.3), (4, box(40), 10, 0.85)],
    # track 1 drifts off person 10 (IoU < 0.5: FP + FN, not scored); track 5 is a false positive; 40 is missed
    2: [(1, box(10, dx=8.0), 10, 0.95), (2, box(20), 20, 0.4), (3, box(30), 20, 0.6),
        (5, [130.0, 30, 10, 20], 10, 0.99)],
}


def action(rows: list, with_score: bool = True) -> dict:
    tracks = {"id": np.array([r[0] for r in rows], dtype=np.int64), "box": np.array([r[1] for r in rows]),
              "identity": np.array([r[2] for r in rows], dtype=np.int64)}
    if with_score:
        tracks["id_score"] = np.array([r[3] for r in rows], dtype=np.float64)
    return {"tracks": tracks}


def play(env: TrackingEnv, episode: dict, **kwargs) -> dict:
    env.reset(seed=0)
    info: dict = {}
    for t in sorted(episode):
        _, _, terminated, _, info = env.step(action(episode[t], **kwargs))
    assert terminated
    return info["metrics"]


def test_hand_made_episode_exact_numbers():
    env = TrackingEnv(people_dataset(), with_frames=False, known_identities=GALLERY)
    m = play(env, EPISODE)
    # matched: frame 1 all four; frame 2 tracks 2 (person 20) and 3 (person 30)
    # known people matched: 10@1 (right), 20@1 (99: wrong), 20@2 (right) -> 2/3
    assert m["ReID-Acc"] == pytest.approx(2 / 3)
    # unknown people matched: 30@1 (-1: fine), 40@1 (given 10), 30@2 (given 20) -> 2
    assert m["UnknownAsKnown"] == 2
    # ranked scores .9 (ID) .85 (OOD) .8 (ID) .6 (OOD) .4 (ID) .3 (OOD): AP = (1 + 2/3 + 3/5) / 3
    assert m["OOD-AUC-PR"] == pytest.approx(34 / 45)
    counts = m["counts"]["openworld"]
    assert [counts[k] for k in ("known_matched", "known_correct", "unknown_matched", "unscored")] == [3, 2, 3, 0]
    assert m["TP"] == 6 and m["FP"] == 2 and m["FN"] == 2  # the matches are MOTA's own


def test_standard_metrics_unchanged_and_no_open_world_keys_without_gallery():
    plain = TrackingEnv(people_dataset(), with_frames=False)
    plain.reset(seed=0)
    for t in sorted(EPISODE):
        a = action(EPISODE[t])
        del a["tracks"]["identity"], a["tracks"]["id_score"]
        _, _, _, _, info = plain.step(a)
    base = info["metrics"]
    assert not set(OPEN_WORLD_KEYS) & set(base) and "openworld" not in base["counts"]
    open_world = play(TrackingEnv(people_dataset(), with_frames=False, known_identities=GALLERY), EPISODE)
    assert {k: v for k, v in open_world.items() if k not in (*OPEN_WORLD_KEYS, "counts")} == \
        {k: v for k, v in base.items() if k != "counts"}


def test_missing_identity_counts_as_unknown_and_missing_score_is_unscored():
    env = TrackingEnv(people_dataset(), with_frames=False, known_identities=GALLERY)
    env.reset(seed=0)
    env.step(action(EPISODE[1], with_score=False))
    _, _, terminated, _, info = env.step({"tracks": {"id": np.array([2, 3]), "box": np.array([box(20), box(30)])}})
    m = info["metrics"]
    assert terminated and m["counts"]["openworld"]["unscored"] == 6
    assert m["OOD-AUC-PR"] is None  # no box carried a score
    assert m["ReID-Acc"] == pytest.approx(1 / 3)  # 10@1 right; 20@1 given 99; 20@2 given nothing (-1)
    assert m["UnknownAsKnown"] == 1  # 40@1; 30@2 has no identity


def test_revisions_keep_labels_of_moved_boxes_and_add_unlabelled_ones():
    env = TrackingEnv(people_dataset(), with_frames=False, known_identities=GALLERY)
    env.reset(seed=0)
    env.step(action(EPISODE[1][:2]))  # persons 10 and 20 only
    a = action([(1, box(10), 10, 0.9), (2, box(20), 20, 0.7)])
    a["revisions"] = {"frame": np.array([1, 1, 1]), "id": np.array([1, 3, 2]),
                      "box": np.array([box(10, dx=1.0), box(30), box(20)]), "keep": np.array([1, 1, 0])}
    _, _, _, _, info = env.step(a)
    identity, score = env.labels()
    res = env.result()
    assert list(zip(res.frames.tolist(), res.ids.tolist())) == [(1, 1), (1, 3), (2, 1), (2, 2)]
    assert identity.tolist() == [10, -1, 10, 20] and np.isnan(score[1]) and score[0] == pytest.approx(0.9)
    m = info["metrics"]
    assert m["ReID-Acc"] == 1.0 and m["UnknownAsKnown"] == 0 and m["counts"]["openworld"]["unscored"] == 1


def test_check_env_passes_with_open_world_fields():
    env = TrackingEnv(walking_dataset(), sequences=["walk"], with_frames=False, known_identities=[1, 2])
    check_env(env)
    env.action_space.seed(3)
    sample = env.action_space.sample()
    assert set(sample["tracks"]) == {"id", "box", "identity", "id_score"}
    assert set(sample["tracks"]["identity"].tolist()) <= {-1, 1, 2}
    assert env.action_space.contains(sample)
    del sample["tracks"]["identity"], sample["tracks"]["id_score"]
    assert env.action_space.contains(sample)  # the fields are optional
    plain = TrackingEnv(walking_dataset(), sequences=["walk"], with_frames=False)
    assert set(plain.action_space.sample()["tracks"]) == {"id", "box"}


@pytest.mark.parametrize(
    "tracks, message",
    [
        ({"identity": np.array([10, 20])}, "shape"),
        ({"identity": np.array([10, 55, -1])}, "identity 55 is neither -1"),
        ({"identity": np.array([10.0, 20.0, -1.0])}, "integers"),
        ({"identity": np.array([10, 20, -1]), "id_score": np.array([0.1, np.nan, 0.3])}, "NaN"),
        ({"identity": np.array([10, 20, -1]), "id_score": np.array([0.1, 0.3])}, "shape"),
        ({"id_score": np.array([0.1, 0.2, 0.3])}, "without 'identity'"),
        ({"colour": np.array([1, 2, 3])}, "exactly the keys"),
    ],
)
def test_bad_open_world_actions(tracks, message):
    env = TrackingEnv(people_dataset(), with_frames=False, known_identities=GALLERY)
    env.reset(seed=0)
    base = {"id": np.array([1, 2, 3]), "box": np.array([box(10), box(20), box(30)])}
    with pytest.raises(ActionError, match=message):
        env.step({"tracks": {**base, **tracks}})
    assert env.result().frames.size == 0


def test_identities_refused_without_gallery_and_bad_gallery():
    env = TrackingEnv(people_dataset(), with_frames=False)
    env.reset(seed=0)
    with pytest.raises(ActionError, match="without known_identities"):
        env.step(action(EPISODE[1]))
    with pytest.raises(ConfigError, match="known_identities must be in"):
        TrackingEnv(people_dataset(), with_frames=False, known_identities=[-1, 3])
    with pytest.raises(ConfigError, match="integers"):
        TrackingEnv(people_dataset(), with_frames=False, known_identities=[1.5])


def test_update_to_action_carries_identity_columns():
    update = TrackUpdate(tracks=np.array([[3, 1.0, 2.0, 3.0, 4.0], [4, 5, 6, 7, 8]]),
                         identity=np.array([7, -1]), id_score=np.array([0.5, -2.0]))
    tracks = update_to_action(update)["tracks"]
    assert tracks["identity"].dtype == np.int64 and tracks["identity"].tolist() == [7, -1]
    assert tracks["id_score"].tolist() == [0.5, -2.0]
    assert "identity" not in update_to_action(TrackUpdate(tracks=update.tracks))["tracks"]
    with pytest.raises(ActionError, match="1 identity values for 2 tracks"):
        update_to_action(TrackUpdate(tracks=update.tracks, identity=np.array([1])))
    with pytest.raises(ActionError, match="id_score without identity"):
        update_to_action(TrackUpdate(tracks=update.tracks, id_score=np.array([1.0, 2.0])))


def test_person_mapper_follows_the_patch_renumbering():
    two = Dataset("test:two", "test", {n: Sequence(SequenceInfo(n, 30.0, 10, 10, 1, "test")) for n in ("b", "a")})
    assert person_mapper(two, "b")(np.array([1, 7])).tolist() == [100001, 100007]  # "b" is index 1 sorted
    assert person_mapper(two, "a")(np.array([1])).tolist() == [1]
    assert person_mapper(people_dataset(), "room")(np.array([30])).tolist() == [30]


def test_fold_combination_pools_counts_and_scores():
    first = play(TrackingEnv(people_dataset("one"), with_frames=False, known_identities=GALLERY), EPISODE)
    flipped = {t: [(i, b, ident, 1.0 - s) for i, b, ident, s in rows] for t, rows in EPISODE.items()}
    second = play(TrackingEnv(people_dataset("two"), with_frames=False, known_identities=GALLERY), flipped)
    cells = [CellResult(Cell(0, n), "ok", metrics=m) for n, m in (("one", first), ("two", second))]
    fold = aggregate(cells)["folds"]["0"]
    c1, c2 = first["counts"]["openworld"], second["counts"]["openworld"]
    assert fold["ReID-Acc"] == pytest.approx(4 / 6) and fold["UnknownAsKnown"] == 4
    assert fold["OOD-AUC-PR"] == pytest.approx(auc_pr(c1["scores"] + c2["scores"], c1["is_id"] + c2["is_id"]))
    assert fold["MOTA"] == pytest.approx(1 - 8 / 16)
    without = {**first, "counts": {k: v for k, v in first["counts"].items() if k != "openworld"}}
    plain = aggregate([CellResult(Cell(0, "one"), "ok", metrics=without)])
    assert not set(OPEN_WORLD_KEYS) & set(plain["folds"]["0"])  # trackers without identities: nothing added


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([10, 20, 30, 40]), st.sampled_from([-1, 10, 20, 99]),
                          st.floats(-5, 5, allow_nan=False)), min_size=1, max_size=4, unique_by=lambda r: r[0]),
       st.randoms(use_true_random=False))
def test_open_world_counts_match_a_direct_count_and_ignore_row_order(rows, rnd):
    """Exact boxes on a person are always matched: the counts are then a plain tally, in any row order."""
    gt = people_dataset().sequences["room"].gt.select(people_dataset().sequences["room"].gt.frames == 1)
    order = list(range(len(rows)))
    rnd.shuffle(order)
    tracks = Tracks(np.ones(len(rows)), np.array([rows[i][0] for i in order]) + 100,
                    np.array([box(rows[i][0]) for i in order]))
    identity = np.array([rows[i][1] for i in order])
    score = np.array([rows[i][2] for i in order])
    out = evaluate_open_world(gt, tracks, identity, score, GALLERY)
    known = [r for r in rows if r[0] in GALLERY]
    unknown = [r for r in rows if r[0] not in GALLERY]
    expected_acc = sum(r[1] == r[0] for r in known) / len(known) if known else None
    assert out["ReID-Acc"] == (pytest.approx(expected_acc) if known else None)
    assert out["UnknownAsKnown"] == sum(r[1] != -1 for r in unknown)
    if known and unknown:
        stored = [round(r[2], SCORE_DECIMALS) for r in rows]  # ranked as stored
        assert out["OOD-AUC-PR"] == pytest.approx(auc_pr(stored, [r[0] in GALLERY for r in rows]))
    else:
        assert out["OOD-AUC-PR"] is None
    assert summarize_open_world(add_open_world_counts([out["counts"]])) == {k: out[k] for k in OPEN_WORLD_KEYS}
