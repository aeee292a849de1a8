"""ByteTrack: the reference's Kalman filter, two-stage association, lost-track re-activation, real sequences."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines.assignment import assign_with_cost_limit
from baselines.bytetrack import ByteTrackTracker
from baselines.kalman import ByteTrackBoxModel
from baselines.sort import SORTTracker
from mot_bench.data.sequence import SequenceInfo
from mot_bench.errors import ConfigError
from mot_bench.plugins import build
from tracker_harness import (MOT15, SEQUENCES, evaluate, frames_of, ids_per_person, load_mot_sequence,
                             run_tracker, walk)

needs_data = pytest.mark.skipif(not MOT15.is_dir(), reason="shared/data/mot15 not available")


def info(fps: float = 30.0) -> SequenceInfo:
    return SequenceInfo("synthetic", fps, 1000, 600, 200, "synthetic")


# --- the filter against deep_sort's equations (ByteTrack's kalman_filter.py), written out per track -------

def deep_sort_like(z_seq: list[np.ndarray]) -> list[np.ndarray]:
    wp, wv = 1.0 / 20, 1.0 / 160
    F = np.eye(8)
    for i in range(4):
        F[i, 4 + i] = 1.0
    H = np.eye(4, 8)
    z0 = z_seq[0]
    mean = np.r_[z0, np.zeros(4)]
    cov = np.diag(np.square([2 * wp * z0[3], 2 * wp * z0[3], 1e-2, 2 * wp * z0[3],
                             10 * wv * z0[3], 10 * wv * z0[3], 1e-5, 10 * wv * z0[3]]))
    out = []
    for z in z_seq[1:]:
        h = mean[3]
        Q = np.diag(np.square([wp * h, wp * h, 1e-2, wp * h, wv * h, wv * h, 1e-5, wv * h]))
        mean = F @ mean
        cov = np.linalg.multi_dot((F, cov, F.T)) + Q
        h = mean[3]
        S = H @ cov @ H.T + np.diag(np.square([wp * h, wp * h, 1e-1, wp * h]))
        chol = scipy.linalg.cho_factor(S, lower=True)
        K = scipy.linalg.cho_solve(chol, (cov @ H.T).T).T
        mean = mean + (z - H @ mean) @ K.T
        cov = cov - np.linalg.multi_dot((K, S, K.T))
        out.append((mean.copy(), cov.copy()))
    return out


def test_kalman_filter_matches_reference_equations() -> None:
    boxes = walk(8, (100, 50), (7, -2), (40, 90)) + np.random.default_rng(1).normal(0, 2, (8, 4))
    model = ByteTrackBoxModel()
    expected = deep_sort_like(list(model.to_z(boxes)))
    mean, cov = model.initiate(boxes[:1])
    for k in range(1, 8):
        mean, cov = model.predict(mean, cov)
        mean, cov = model.update(mean, cov, boxes[k:k + 1])
        np.testing.assert_allclose(mean[0], expected[k - 1][0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(cov[0], expected[k - 1][1], rtol=1e-7, atol=1e-9)


def _brute_force_cost_limit(cost: np.ndarray, thresh: float) -> float:
    """Least total of (cost - thresh) over partial matchings using only pairs below thresh."""
    n, m = cost.shape
    best = 0.0
    for k in range(1, min(n, m) + 1):
        for rows in itertools.combinations(range(n), k):
            for cols in itertools.permutations(range(m), k):
                c = cost[list(rows), list(cols)]
                if (c < thresh).all():
                    best = min(best, float((c - thresh).sum()))
    return best


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 4), st.integers(1, 4), st.integers(0, 10_000), st.sampled_from([0.3, 0.5, 0.8]))
def test_cost_limit_assignment_is_optimal(n: int, m: int, seed: int, thresh: float) -> None:
    cost = np.random.default_rng(seed).random((n, m)).round(2)
    matches, free_rows, free_cols = assign_with_cost_limit(cost, thresh)
    got = float((cost[matches[:, 0], matches[:, 1]] - thresh).sum()) if len(matches) else 0.0
    assert got == pytest.approx(_brute_force_cost_limit(cost, thresh))
    assert (cost[matches[:, 0], matches[:, 1]] < thresh).all()
    assert sorted(list(matches[:, 0]) + list(free_rows)) == list(range(n))
    assert sorted(list(matches[:, 1]) + list(free_cols)) == list(range(m))


# --- known-answer scenes -----------------------------------------------------------------------------

def test_two_people_crossing_keep_their_ids() -> None:
    a = walk(60, (100, 100), (6, 0))
    b = walk(60, (460, 130), (-6, 0))
    run = run_tracker(ByteTrackTracker(), info(), frames_of([a, b]))
    ids = ids_per_person(run.rows, [a, b])
    assert len(ids[0]) == 1 and len(ids[1]) == 1 and ids[0] != ids[1]


def test_occluded_person_keeps_id_within_track_buffer_sort_does_not() -> None:
    a = walk(60, (100, 100), (5, 1))
    present = ~((np.arange(60) >= 20) & (np.arange(60) < 25))  # 5 frames without a detection
    dets = frames_of([a], [present])
    byte = run_tracker(ByteTrackTracker(), info(), dets).rows
    assert set(byte[:, 1]) == {1.0}  # re-activated with its id
    assert not set(byte[:, 0]) & set(range(21, 26))  # lost tracks are not reported
    sort = run_tracker(SORTTracker(), info(), dets).rows
    assert len(set(sort[:, 1])) == 2


@pytest.mark.parametrize("fps, same_id", [(30.0, True), (15.0, False)])
def test_track_buffer_scales_with_fps(fps: float, same_id: bool) -> None:
    # a 20-frame occlusion: within 30 * fps / 30 frames at 30 fps, beyond it at 15 fps (max_time_lost 15)
    a = walk(60, (100, 100), (4, 0))
    present = ~((np.arange(60) >= 20) & (np.arange(60) < 40))
    rows = run_tracker(ByteTrackTracker(), info(fps), frames_of([a], [present])).rows
    assert (len(set(rows[:, 1])) == 1) is same_id


def test_low_score_detections_continue_tracks_but_start_none() -> None:
    a = walk(30, (100, 100), (5, 0))
    b = walk(30, (600, 100), (-5, 0))
    score_a = np.where(np.arange(30) < 10, 0.9, 0.3)  # A's detector score drops to 0.3 after frame 10
    score_b = np.full(30, 0.3)  # B is only ever detected with a low score
    rows = run_tracker(ByteTrackTracker(), info(), frames_of([a, b], scores=[score_a, score_b])).rows
    assert set(rows[:, 1]) == {1.0}
    assert sorted(rows[:, 0].astype(int)) == list(range(1, 31))  # A reported through the low-score stretch
    ids = ids_per_person(rows, [a, b])
    assert ids[1] == set()


def test_new_tracks_need_det_thresh_and_a_second_frame() -> None:
    a = walk(10, (100, 100), (5, 0))
    b = walk(10, (400, 100), (5, 0))  # starts at frame 4
    c = walk(10, (700, 100), (5, 0))  # score 0.55: high, but under det_thresh = 0.6
    present = [np.ones(10, bool), np.arange(10) >= 3, np.ones(10, bool)]
    scores = [np.full(10, 0.9), np.full(10, 0.9), np.full(10, 0.55)]
    rows = run_tracker(ByteTrackTracker(), info(), frames_of([a, b, c], present, scores)).rows
    first = {int(t): int(rows[rows[:, 1] == t][0, 0]) for t in np.unique(rows[:, 1])}
    assert sorted(first.values()) == [1, 5]  # A confirmed on frame 1 at once; B on its second frame
    assert ids_per_person(rows, [a, b, c])[2] == set()


def test_score_fusion_is_optional() -> None:
    a = walk(20, (100, 100), (5, 0))
    dets = frames_of([a])
    for fuse in (True, False):
        rows = run_tracker(ByteTrackTracker(fuse_score=fuse), info(), dets).rows
        assert set(rows[:, 1]) == {1.0} and len(rows) == 20


@needs_data
@pytest.mark.parametrize("seq", SEQUENCES)
def test_real_sequences(seq: str) -> None:
    seq_info, dets = load_mot_sequence(seq)
    run = run_tracker(ByteTrackTracker(), seq_info, dets)
    result = evaluate(seq, run.rows)
    assert result["MOTA"] > 0.5, result["MOTA"]
    assert result["Precision"] > 0.8


def test_registered_and_validated() -> None:
    tracker, params = build("trackers", "bytetrack", ["track_buffer=60", "fuse_score=false"])
    assert isinstance(tracker, ByteTrackTracker) and tracker.max_time_lost == 60 and not tracker.fuse_score
    assert params["track_thresh"] == 0.5 and params["match_thresh"] == 0.8
    with pytest.raises(ConfigError, match="track_buffer"):
        build("trackers", "bytetrack", ["track_buffer=-5"])


@pytest.mark.parametrize("gap_end, same_id", [(41, True), (42, False)])
def test_removed_lost_track_is_still_matched_one_frame_later(gap_end: int, same_id: bool) -> None:
    # reference bookkeeping: a lost track last seen at frame 10 is marked removed at frame 41 (41 - 10 > 30)
    # but stays in the lost list for one more frame, so a detection at frame 42 still re-activates it
    n = 50
    a = walk(n, (300, 100), (0, 0))
    present = ~((np.arange(n) >= 10) & (np.arange(n) < gap_end))  # frames 11..gap_end undetected
    rows = run_tracker(ByteTrackTracker(), info(), frames_of([a], [present])).rows
    assert (len(set(rows[:, 1])) == 1) is same_id
