"""SORT: the reference's Kalman filter and output rule, known-answer scenes, real sequences."""
from __future__ import annotations

import numpy as np
import pytest

from baselines.kalman import SortBoxModel
from baselines.sort import SORTTracker, sort_associate
from mot_bench.data.sequence import SequenceInfo
from mot_bench.errors import ConfigError
from mot_bench.plugins import build
from tracker_harness import (MOT15, SEQUENCES, evaluate, frames_of, ids_per_person, load_mot_sequence,
                             run_tracker, walk)

INFO = SequenceInfo("synthetic", 30.0, 1000, 600, 100, "synthetic")
needs_data = pytest.mark.skipif(not MOT15.is_dir(), reason="shared/data/mot15 not available")


# --- the filter against filterpy's equations with the reference's matrices, written out per track ---------

def filterpy_like(z_seq: list[np.ndarray]) -> list[np.ndarray]:
    """x, P of KalmanBoxTracker after init on z_seq[0] and predict+update on each later z (filterpy steps)."""
    F = np.eye(7)
    F[0, 4] = F[1, 5] = F[2, 6] = 1
    H = np.eye(4, 7)
    R = np.eye(4)
    R[2:, 2:] *= 10.0
    P = np.eye(7)
    P[4:, 4:] *= 1000.0
    P *= 10.0
    Q = np.eye(7)
    Q[-1, -1] *= 0.01
    Q[4:, 4:] *= 0.01
    x = np.zeros((7, 1))
    x[:4, 0] = z_seq[0]
    out = []
    for z in z_seq[1:]:
        if x[6, 0] + x[2, 0] <= 0:
            x[6, 0] = 0.0
        x = F @ x
        P = F @ P @ F.T + Q
        y = z.reshape(4, 1) - H @ x
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        x = x + K @ y
        I_KH = np.eye(7) - K @ H
        P = I_KH @ P @ I_KH.T + K @ R @ K.T
        out.append(x[:, 0].copy())
    return out


def test_kalman_filter_matches_reference_equations() -> None:
    boxes = walk(8, (100, 50), (7, -2), (40, 90)) + np.random.default_rng(0).normal(0, 2, (8, 4))
    model = SortBoxModel()
    expected = filterpy_like(list(model.to_z(boxes)))
    mean, cov = model.initiate(boxes[:1])
    for k in range(1, 8):
        mean, cov = model.predict(mean, cov)
        mean, cov = model.update(mean, cov, boxes[k:k + 1])
        np.testing.assert_allclose(mean[0], expected[k - 1], rtol=1e-9, atol=1e-9)


def test_box_state_round_trip() -> None:
    boxes = np.array([[10.0, 20.0, 30.0, 60.0], [0.5, 1.5, 2.0, 8.0]])
    np.testing.assert_allclose(SortBoxModel.to_xywh(np.column_stack([SortBoxModel.to_z(boxes), np.zeros((2, 3))])),
                               boxes)


def test_association_rule() -> None:
    # unique candidates above the threshold: taken directly
    m, ud, ut = sort_associate(np.array([[0.9, 0.0], [0.0, 0.8], [0.1, 0.0]]), 0.3)
    assert m == [(0, 0), (1, 1)] and ud == [2] and ut == []
    # competing candidates: Hungarian on total IoU, then pairs under the threshold are undone
    m, ud, ut = sort_associate(np.array([[0.6, 0.5], [0.55, 0.1]]), 0.3)
    assert sorted(m) == [(0, 1), (1, 0)] and ud == [] and ut == []
    m, ud, ut = sort_associate(np.array([[0.6, 0.5], [0.2, 0.35]]), 0.3)
    assert sorted(m) == [(0, 0), (1, 1)]
    m, ud, ut = sort_associate(np.array([[0.6, 0.4], [0.1, 0.2]]), 0.3)
    assert m == [(0, 0)] and ud == [1] and ut == [1]


def test_new_track_reported_after_min_hits_consecutive_matches() -> None:
    a = walk(20, (100, 100), (3, 0))
    b = walk(20, (600, 100), (-3, 0))
    present_b = np.arange(20) >= 9  # B appears at frame 10
    run = run_tracker(SORTTracker(), INFO, frames_of([a, b], [np.ones(20, bool), present_b]))
    first = {int(tid): int(run.rows[run.rows[:, 1] == tid][0, 0]) for tid in np.unique(run.rows[:, 1])}
    assert sorted(first.values()) == [1, 13]  # A from frame 1 (frame_count <= min_hits); B on its 4th frame


def test_two_people_crossing_keep_their_ids() -> None:
    a = walk(60, (100, 100), (6, 0))
    b = walk(60, (460, 130), (-6, 0))  # they overlap (IoU up to 0.54) around frame 31
    run = run_tracker(SORTTracker(), INFO, frames_of([a, b]))
    ids = ids_per_person(run.rows, [a, b])
    assert len(ids[0]) == 1 and len(ids[1]) == 1 and ids[0] != ids[1]


@pytest.mark.parametrize("max_age, same_id", [(1, False), (10, True)])
def test_occlusion_longer_than_max_age_gives_a_new_id(max_age: int, same_id: bool) -> None:
    a = walk(50, (100, 100), (5, 1))
    present = ~((np.arange(50) >= 20) & (np.arange(50) < 25))  # 5 frames without a detection
    run = run_tracker(SORTTracker(max_age=max_age), INFO, frames_of([a], [present]))
    before = set(run.rows[run.rows[:, 0] < 20][:, 1].astype(int))
    after = set(run.rows[run.rows[:, 0] > 30][:, 1].astype(int))
    assert len(before) == 1 and len(after) == 1
    assert (before == after) is same_id


def test_ids_restart_per_sequence() -> None:
    tracker = SORTTracker()
    dets = frames_of([walk(5, (10, 10), (2, 0))])
    first = run_tracker(tracker, INFO, dets).rows
    second = run_tracker(tracker, INFO, dets).rows
    np.testing.assert_array_equal(first, second)
    assert set(first[:, 1]) == {1.0}


@needs_data
@pytest.mark.parametrize("seq", SEQUENCES)
def test_real_sequences(seq: str) -> None:
    info, dets = load_mot_sequence(seq)
    run = run_tracker(SORTTracker(), info, dets)
    result = evaluate(seq, run.rows)
    assert result["MOTA"] > 0.5, result["MOTA"]
    assert result["Precision"] > 0.8


def test_registered_and_validated() -> None:
    tracker, params = build("trackers", "sort", ["max_age=3"])
    assert isinstance(tracker, SORTTracker) and params == {"max_age": 3, "min_hits": 3, "iou_threshold": 0.3}
    with pytest.raises(ConfigError, match="max_age"):
        build("trackers", "sort", ["max_age=-1"])
    with pytest.raises(ConfigError, match="expected int"):
        build("trackers", "sort", ["min_hits=two"])


@pytest.mark.parametrize("d", [7, 8])
def test_prefix_update_gives_the_general_update_values(d: int) -> None:
    """update_observed_prefix (H = eye(4, d) as slices) equals the general matrix form value for value."""
    from baselines.kalman import update, update_observed_prefix

    rng = np.random.default_rng(d)
    a = rng.normal(size=(6, d, d))
    cov = a @ a.transpose(0, 2, 1) + np.eye(d)
    mean, z = rng.normal(size=(6, d)) * 50, rng.normal(size=(6, 4)) * 50
    R = np.abs(rng.normal(size=(6, 4))) [:, :, None] * np.eye(4)
    H = np.eye(4, d)
    want = update(mean, cov, z, H, R)
    for got in (update_observed_prefix(mean, cov, z, R),
                update_observed_prefix(mean, cov, z, None, np.diagonal(R, axis1=1, axis2=2).copy())):
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)


@pytest.mark.parametrize("model", ["sort", "bytetrack"])
def test_constant_velocity_predict_gives_the_matrix_form_values(model: str) -> None:
    from baselines.kalman import ByteTrackBoxModel, predict, predict_constant_velocity

    m = SortBoxModel() if model == "sort" else ByteTrackBoxModel()
    d = m.F.shape[0]
    pos, vel = (slice(0, 3), slice(4, 7)) if model == "sort" else (slice(0, 4), slice(4, 8))
    rng = np.random.default_rng(d)
    a = rng.normal(size=(5, d, d))
    cov, mean, Q = a @ a.transpose(0, 2, 1), rng.normal(size=(5, d)) * 30, np.abs(rng.normal(size=d)) * np.eye(d)
    for got, want in zip(predict_constant_velocity(mean, cov, np.diagonal(Q).copy(), pos, vel),
                         predict(mean, cov, m.F, Q)):
        np.testing.assert_array_equal(got, want)
