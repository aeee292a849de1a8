"""V-IOU: gap filling forwards and backwards, trailing-box removal, t_min on detections, real video runs."""
from __future__ import annotations

import itertools

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines.assignment import assign_max_matches
from baselines.iou import IOUTracker
from baselines.viou import VIOUTracker
from mot_bench.data.sequence import SequenceInfo
from mot_bench.errors import ConfigError
from mot_bench.geometry import iou_matrix
from mot_bench.plugins import build
from tracker_harness import MOT15, load_mot_sequence, run_tracker, video_frames

W, H = 320, 240


def scene(n_frames: int, start=(40.0, 60.0), velocity=(4.0, 1.0), size=(30.0, 70.0), seed: int = 3):
    """A textured 'person' moving over a textured background: RGB frames and the true boxes per frame."""
    rng = np.random.default_rng(seed)
    background = cv2.GaussianBlur(rng.integers(0, 256, (H, W, 3), dtype=np.uint8), (0, 0), 1.5)
    patch = cv2.GaussianBlur(rng.integers(0, 256, (int(size[1]), int(size[0]), 3), dtype=np.uint8), (0, 0), 1.0)
    frames, truth = [], []
    for k in range(n_frames):
        x, y = start[0] + velocity[0] * k, start[1] + velocity[1] * k
        img = background.copy()
        xi, yi = int(round(x)), int(round(y))
        img[yi:yi + patch.shape[0], xi:xi + patch.shape[1]] = patch
        frames.append(img)
        truth.append(np.array([xi, yi, patch.shape[1], patch.shape[0]], dtype=np.float64))
    return frames, truth


def detections_from(truth, present) -> list[np.ndarray]:
    return [np.array([[*t, 0.9]]) if ok else np.zeros((0, 5)) for t, ok in zip(truth, present)]


INFO = SequenceInfo("synthetic", 30.0, W, H, 40, "synthetic")


def viou(**params) -> VIOUTracker:
    """V-IOU for the synthetic scenes: MedianFlow on the whole box, IOU's thresholds unless given."""
    base = dict(sigma_l=0.0, sigma_h=0.5, sigma_iou=0.5, t_min=2, tracker_type="MEDIANFLOW", keep_upper_height_ratio=1.0)
    return VIOUTracker(**{**base, **params})


@pytest.mark.parametrize("tracker_type, ratio", [("MEDIANFLOW", 1.0), ("KCF", 1.0), ("MEDIANFLOW", 0.5)])
def test_backward_tracking_bridges_a_gap_longer_than_ttl(tracker_type: str, ratio: float) -> None:
    frames, truth = scene(30)
    present = [not (10 <= k < 15) for k in range(30)]  # frames 11..15 (1-based) have no detection
    dets = detections_from(truth, present)
    run = run_tracker(viou(ttl=3, tracker_type=tracker_type, keep_upper_height_ratio=ratio), INFO, dets, frames)
    tracks = run.tracks()
    assert len(tracks) == 1
    (frames_out, boxes), = tracks.values()
    assert list(frames_out) == list(range(1, 31))  # one track, no gap
    for f in range(11, 16):
        assert iou_matrix(boxes[f - 1][None], truth[f - 1][None])[0, 0] > 0.6, f"gap frame {f}"
    # forward visual tracking filled 11..13; at frame 16 the backward boxes were written into 14 and 15
    filled = run.updates[15].revisions
    assert sorted(filled[filled[:, 6] == 1][:, 0].astype(int)) == [14, 15]
    # IOU splits the same person into two tracks
    iou = run_tracker(IOUTracker(), INFO, dets)
    assert len(iou.tracks()) == 2


def test_forward_tracking_alone_bridges_a_short_gap() -> None:
    frames, truth = scene(20)
    present = [k not in (8, 9) for k in range(20)]
    run = run_tracker(viou(ttl=3), INFO, detections_from(truth, present), frames)
    (frames_out, _), = run.tracks().values()
    assert list(frames_out) == list(range(1, 21))
    assert not any((u.revisions[:, 6] == 1).any() for u in run.updates if len(u.revisions))


def test_gap_longer_than_twice_ttl_splits_the_track() -> None:
    frames, truth = scene(30)
    present = [not (8 <= k < 16) for k in range(30)]  # 8 missing frames > 2 * ttl = 6
    run = run_tracker(viou(ttl=3), INFO, detections_from(truth, present), frames)
    assert len(run.tracks()) == 2
    for frames_out, _ in run.tracks().values():  # trailing visual boxes of the first part were removed
        assert all(present[f - 1] for f in (frames_out[0], frames_out[-1]))


def test_trailing_visual_boxes_are_reported_online_then_removed() -> None:
    frames, truth = scene(25)
    present = [k < 15 for k in range(25)]  # detected in frames 1..15, then never again
    run = run_tracker(viou(ttl=4), INFO, detections_from(truth, present), frames)
    (frames_out, _), = run.tracks().values()
    assert frames_out[0] == 1 and frames_out[-1] == 15
    online = [len(u.tracks) for u in run.updates[15:19]]
    assert online == [1, 1, 1, 1]  # frames 16..19 were reported from the visual tracker
    removed = np.concatenate([u.revisions for u in run.updates])
    assert sorted(removed[removed[:, 6] == 0][:, 0].astype(int)) == [16, 17, 18, 19]


def test_t_min_counts_detections_not_visual_boxes() -> None:
    frames, truth = scene(12)
    present = [k == 2 for k in range(12)]  # one detection (frame 3) followed by visual tracking
    run = run_tracker(viou(ttl=5, t_min=2), INFO, detections_from(truth, present), frames)
    assert len(run.rows) == 0
    assert sum(len(u.tracks) for u in run.updates) == 6  # reported online: frame 3 plus 5 visual frames


def test_optimal_association_beats_greedy_order() -> None:
    # IoU(A, c1) 0.74, IoU(A, c2) 0.48, IoU(B, c1) 0.54, IoU(B, c2) 0.11, sigma_iou 0.4: IOU's greedy pick
    # gives A the detection c1, so B ends; the optimal assignment continues both tracks (A-c2, B-c1)
    frames, _ = scene(2)
    d1 = np.array([[10.0, 0.0, 20.0, 20.0, 0.9], [19.0, 0.0, 20.0, 20.0, 0.9]])
    d2 = np.array([[13.0, 0.0, 20.0, 20.0, 0.9], [3.0, 0.0, 20.0, 20.0, 0.9]])
    run = run_tracker(viou(ttl=1, tracker_type="NONE", sigma_iou=0.4), INFO, [d1, d2], frames)
    assert sorted(len(f) for f, _ in run.tracks().values()) == [2, 2]
    iou = run_tracker(IOUTracker(sigma_iou=0.4, t_min=1), INFO, [d1, d2])
    assert sorted(len(f) for f, _ in iou.tracks().values()) == [1, 1, 2]


def _brute_force_max_matches(cost: np.ndarray, max_cost: float) -> tuple[int, float]:
    n, m = cost.shape
    best = (0, 0.0)
    for k in range(min(n, m), 0, -1):
        for rows in itertools.combinations(range(n), k):
            for cols in itertools.permutations(range(m), k):
                c = cost[list(rows), list(cols)]
                if (c <= max_cost).all() and (best[0] < k or c.sum() < best[1] - 1e-12):
                    best = (k, float(c.sum()))
        if best[0] == k:
            break
    return best


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 4), st.integers(1, 4), st.integers(0, 10_000), st.sampled_from([0.3, 0.5, 0.9]))
def test_max_matches_assignment_is_optimal(n: int, m: int, seed: int, max_cost: float) -> None:
    cost = np.random.default_rng(seed).random((n, m)).round(2)
    matches, free_rows, free_cols = assign_max_matches(cost, max_cost)
    k, total = _brute_force_max_matches(cost, max_cost)
    assert len(matches) == k
    assert cost[matches[:, 0], matches[:, 1]].sum() == pytest.approx(total) if k else True
    assert sorted(list(matches[:, 0]) + list(free_rows)) == list(range(n))
    assert sorted(list(matches[:, 1]) + list(free_cols)) == list(range(m))


needs_video = pytest.mark.skipif(not (MOT15 / "PETS09-S2L1" / "vtest.avi").is_file(), reason="PETS09-S2L1 video absent")


@needs_video
def test_real_video_run_fills_gaps_and_removes_trailing_boxes() -> None:
    n = 150
    info, dets = load_mot_sequence("PETS09-S2L1")
    video = MOT15 / "PETS09-S2L1" / "vtest.avi"
    run = run_tracker(VIOUTracker(), info, dets[:n], video_frames(video, n))
    revisions = np.concatenate([u.revisions for u in run.updates])
    assert (revisions[:, 6] == 1).any() and (revisions[:, 6] == 0).any()
    iou = run_tracker(IOUTracker(), info, dets[:n])
    # visual tracking adds boxes where the detector missed: V-IOU reports more boxes than IOU keeps
    assert len(run.rows) > len(iou.rows)
    assert len(run.rows) and run.rows[:, 0].max() <= n


@needs_video
def test_real_video_run_is_deterministic() -> None:
    n = 40
    info, dets = load_mot_sequence("PETS09-S2L1")
    video = MOT15 / "PETS09-S2L1" / "vtest.avi"
    a = run_tracker(VIOUTracker(), info, dets[:n], video_frames(video, n)).rows
    b = run_tracker(VIOUTracker(), info, dets[:n], video_frames(video, n)).rows
    assert a.shape == b.shape and np.array_equal(a, b)


def test_needs_frames_and_rejects_a_missing_frame() -> None:
    assert VIOUTracker.needs_frames
    with pytest.raises(ValueError, match="needs the frame"):
        VIOUTracker().update(np.zeros((0, 5)), None)


@pytest.mark.parametrize("pairs, message", [
    (["tracker_type=GOTURN"], "not available"),
    (["ttl=0"], "ttl must be"),
    (["tracker_type=NONE", "ttl=3"], "ttl must be 1"),
    (["keep_upper_height_ratio=0"], "keep_upper_height_ratio"),
])
def test_bad_parameters_are_config_errors(pairs: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build("trackers", "viou", pairs)


def test_registered_with_defaults() -> None:
    tracker, params = build("trackers", "viou", [])
    assert isinstance(tracker, VIOUTracker)
    assert params == {"sigma_l": 0.3, "sigma_h": 0.8, "sigma_iou": 0.4, "t_min": 5, "ttl": 20,
                      "tracker_type": "KCF", "keep_upper_height_ratio": 0.3}
