"""IOU tracker: output identical to the reference algorithm (an independent plain-Python re-implementation)."""
from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines.iou import IOUTracker
from mot_bench.data.sequence import SequenceInfo
from mot_bench.errors import ConfigError
from mot_bench.plugins import build
from tracker_harness import MOT15, SEQUENCES, evaluate, load_mot_sequence, run_tracker


# --- the reference, re-written independently: lists of dicts, scalar IoU on corners, as in track_iou -------

def reference_iou(bbox1: tuple, bbox2: tuple) -> float:
    """IoU of two (x1, y1, x2, y2) boxes, as the reference ``util.iou`` (float conversion included)."""
    bbox1 = [float(x) for x in bbox1]
    bbox2 = [float(x) for x in bbox2]
    (x0_1, y0_1, x1_1, y1_1) = bbox1
    (x0_2, y0_2, x1_2, y1_2) = bbox2
    overlap_x0, overlap_y0 = max(x0_1, x0_2), max(y0_1, y0_2)
    overlap_x1, overlap_y1 = min(x1_1, x1_2), min(y1_1, y1_2)
    if overlap_x1 - overlap_x0 <= 0 or overlap_y1 - overlap_y0 <= 0:
        return 0
    size_1 = (x1_1 - x0_1) * (y1_1 - y0_1)
    size_2 = (x1_2 - x0_2) * (y1_2 - y0_2)
    size_intersection = (overlap_x1 - overlap_x0) * (overlap_y1 - overlap_y0)
    return size_intersection / (size_1 + size_2 - size_intersection)


def reference_detections(per_frame: list[np.ndarray]) -> list[list[dict]]:
    """Per-frame lists of {'bbox': (x1, y1, x2, y2), 'score'} as the reference's ``load_mot`` builds them."""
    out = []
    for dets in per_frame:
        out.append([{"bbox": (float(d[0]), float(d[1]), float(d[0] + d[2]), float(d[1] + d[3])), "score": float(d[4])}
                    for d in dets])
    return out


def reference_track_iou(detections: list[list[dict]], sigma_l: float, sigma_h: float, sigma_iou: float,
                        t_min: float) -> list[dict]:
    """The steps of the reference ``track_iou``, line by line."""
    tracks_active: list[dict] = []
    tracks_finished: list[dict] = []
    for frame_num, detections_frame in enumerate(detections, start=1):
        dets = [det for det in detections_frame if det["score"] >= sigma_l]
        updated_tracks = []
        for track in tracks_active:
            if len(dets) > 0:
                best_match = max(dets, key=lambda x: reference_iou(track["bboxes"][-1], x["bbox"]))
                if reference_iou(track["bboxes"][-1], best_match["bbox"]) >= sigma_iou:
                    track["bboxes"].append(best_match["bbox"])
                    track["max_score"] = max(track["max_score"], best_match["score"])
                    updated_tracks.append(track)
                    del dets[dets.index(best_match)]
            if len(updated_tracks) == 0 or track is not updated_tracks[-1]:
                if track["max_score"] >= sigma_h and len(track["bboxes"]) >= t_min:
                    tracks_finished.append(track)
        new_tracks = [{"bboxes": [det["bbox"]], "max_score": det["score"], "start_frame": frame_num} for det in dets]
        tracks_active = updated_tracks + new_tracks
    tracks_finished += [t for t in tracks_active if t["max_score"] >= sigma_h and len(t["bboxes"]) >= t_min]
    return tracks_finished


def reference_signature(tracks: list[dict]) -> Counter:
    """Multiset of (start frame, boxes as x y w h) computed the way our tracker stores them."""
    return Counter((t["start_frame"], tuple((b[0], b[1], b[2] - b[0], b[3] - b[1]) for b in t["bboxes"]))
                   for t in tracks)


def ours_signature(per_frame: list[np.ndarray], **params) -> Counter:
    n = len(per_frame)
    run = run_tracker(IOUTracker(**params), SequenceInfo("s", 25.0, 1000, 1000, n), per_frame)
    sig = Counter()
    for frames, boxes in run.tracks().values():
        assert (np.diff(frames) == 1).all(), "IOU tracks have no gaps"
        sig[(int(frames[0]), tuple(tuple(float(v) for v in b) for b in boxes))] += 1
    return sig


def reference_signature_of(per_frame: list[np.ndarray], **params) -> Counter:
    return reference_signature(reference_track_iou(reference_detections(per_frame), **params))


PARAMS = [
    dict(sigma_l=0.0, sigma_h=0.5, sigma_iou=0.5, t_min=2),  # reference demo defaults
    dict(sigma_l=0.3, sigma_h=0.7, sigma_iou=0.3, t_min=5),
    dict(sigma_l=0.0, sigma_h=0.9, sigma_iou=0.3, t_min=3),  # reference MOT17 FRCNN setting
    dict(sigma_l=0.5, sigma_h=0.98, sigma_iou=0.7, t_min=1),
    dict(sigma_l=0.0, sigma_h=0.0, sigma_iou=0.0, t_min=1),  # IoU 0 extends: tie-breaking decides everything
]

needs_data = pytest.mark.skipif(not MOT15.is_dir(), reason="shared/data/mot15 not available")


def reference_exact_boxes(per_frame: list[np.ndarray]) -> list[np.ndarray]:
    """Use w' = (x + w) - x: then the reference's corner-form areas equal our w * h bit for bit."""
    out = []
    for d in per_frame:
        d = d.copy()
        d[:, 2] = (d[:, 0] + d[:, 2]) - d[:, 0]
        d[:, 3] = (d[:, 1] + d[:, 3]) - d[:, 1]
        assert np.array_equal((d[:, 0] + d[:, 2]) - d[:, 0], d[:, 2])  # a fixed point: the claim holds
        assert np.array_equal((d[:, 1] + d[:, 3]) - d[:, 1], d[:, 3])
        out.append(d)
    return out


@needs_data
@pytest.mark.parametrize("seq", SEQUENCES)
@pytest.mark.parametrize("params", PARAMS, ids=lambda p: "-".join(f"{v:g}" for v in p.values()))
def test_identical_to_reference_on_real_detections(seq: str, params: dict) -> None:
    _, dets = load_mot_sequence(seq)
    dets = reference_exact_boxes(dets)
    ours = ours_signature(dets, **params)
    ref = reference_signature_of(dets, **params)
    assert sum(ref.values()) > 0
    assert ours == ref


@needs_data
@pytest.mark.parametrize("seq", SEQUENCES)
def test_real_run_scores_sensibly(seq: str) -> None:
    info, dets = load_mot_sequence(seq)
    run = run_tracker(IOUTracker(), info, dets)
    result = evaluate(seq, run.rows)
    # IOU keeps the detector's boxes, so its MOTA is the detections' minus fragmentation: well above 0
    assert result["MOTA"] > 0.3, result["MOTA"]
    assert result["Precision"] > 0.75


# --- random detections with many ties (integer boxes: both IoU forms are exact) ---------------------------

box = st.tuples(st.integers(0, 12), st.integers(0, 12), st.integers(1, 6), st.integers(1, 6),
                st.sampled_from([0.1, 0.3, 0.5, 0.9]))
frames_strategy = st.lists(st.lists(box, max_size=6), min_size=1, max_size=10)
params_strategy = st.fixed_dictionaries({
    "sigma_l": st.sampled_from([0.0, 0.3, 0.5]),
    "sigma_h": st.sampled_from([0.0, 0.5, 0.9]),
    "sigma_iou": st.sampled_from([0.0, 0.2, 0.5, 1.0]),
    "t_min": st.sampled_from([1, 2, 3]),
})


@settings(max_examples=300, deadline=None)
@given(frames_strategy, params_strategy)
def test_identical_to_reference_on_random_detections_with_ties(frames: list, params: dict) -> None:
    per_frame = [np.array(f, dtype=np.float64).reshape(-1, 5) for f in frames]
    assert ours_signature(per_frame, **params) == reference_signature_of(per_frame, **params)


@pytest.fixture
def numpy_path(monkeypatch):
    """Every frame through iou_matrix and the matrix greedy (the path of frames with many pairs)."""
    monkeypatch.setattr(IOUTracker, "python_pairs", -1)


@settings(max_examples=200, deadline=None)
@given(frames_strategy, params_strategy)
def test_numpy_path_identical_to_reference_with_ties(frames: list, params: dict) -> None:
    per_frame = [np.array(f, dtype=np.float64).reshape(-1, 5) for f in frames]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(IOUTracker, "python_pairs", -1)
        assert ours_signature(per_frame, **params) == reference_signature_of(per_frame, **params)


@needs_data
@pytest.mark.parametrize("seq", SEQUENCES)
def test_numpy_path_identical_to_reference_on_real_detections(numpy_path, seq: str) -> None:
    dets = reference_exact_boxes(load_mot_sequence(seq)[1])
    for params in PARAMS[:3]:
        assert ours_signature(dets, **params) == reference_signature_of(dets, **params)


def test_frames_switch_between_paths_mid_sequence(monkeypatch) -> None:
    """Dense and sparse frames alternate (and a frame with an invalid row takes the as_detections path): the
    output equals the reference's, whichever path each frame took."""
    monkeypatch.setattr(IOUTracker, "python_pairs", 12)
    rng = np.random.default_rng(3)
    per_frame = []
    for k in range(60):
        n = 2 if k % 3 else 7
        d = np.column_stack([rng.integers(0, 30, (n, 2)), rng.integers(4, 12, (n, 2)), rng.choice([0.2, 0.6, 0.9], n)])
        per_frame.append(d.astype(np.float64))
    bad = per_frame[10].copy()
    bad[0, 2] = np.nan  # dropped by as_detections, as the reference never sees it
    expected_input = [f if k != 10 else f[1:] for k, f in enumerate(per_frame)]
    per_frame[10] = bad
    for params in PARAMS:
        run = run_tracker(IOUTracker(**params), SequenceInfo("s", 25.0, 100, 100, 60), per_frame)
        ours = Counter()
        for frames, boxes in run.tracks().values():
            ours[(int(frames[0]), tuple(tuple(float(v) for v in b) for b in boxes))] += 1
        assert ours == reference_signature_of(expected_input, **params)


def test_tie_goes_to_first_detection_in_source_order() -> None:
    # one track; the next frame has two detections with the same IoU to it: the first one extends it
    d1 = np.array([[10, 10, 10, 10, 0.9]], float)
    d2 = np.array([[12, 10, 10, 10, 0.9], [8, 10, 10, 10, 0.9]], float)
    run = run_tracker(IOUTracker(sigma_iou=0.3, t_min=1), SequenceInfo("s", 25, 100, 100, 2), [d1, d2])
    tracks = run.tracks()
    long = [boxes for frames, boxes in tracks.values() if len(frames) == 2]
    assert len(long) == 1 and long[0][1][0] == 12


def test_short_and_weak_tracks_are_deleted_by_revisions() -> None:
    strong = [np.array([[10, 10, 20, 40, 0.9]]) for _ in range(3)]
    weak = [np.array([[100, 10, 20, 40, 0.4]]) for _ in range(3)]
    flash = [np.array([[200, 10, 20, 40, 0.95]])] + [np.zeros((0, 5))] * 2
    per_frame = [np.concatenate([s, w, f]) for s, w, f in zip(strong, weak, flash)]
    run = run_tracker(IOUTracker(), SequenceInfo("s", 25, 300, 100, 3), per_frame)
    # the flash (1 box < t_min 2) is deleted when it ends at frame 2; the weak track at the end
    assert any(len(u.revisions) and (u.revisions[:, 6] == 0).all() for u in run.updates[:3])
    assert set(run.rows[:, 2]) == {10.0}
    assert len(run.rows) == 3


def test_ids_are_positive_and_never_reused() -> None:
    per_frame = [np.array([[10 + 30 * (k % 2), 10, 20, 40, 0.9]]) for k in range(6)]  # jumps: a new track per frame
    run = run_tracker(IOUTracker(t_min=1), SequenceInfo("s", 25, 300, 100, 6), per_frame)
    assert sorted(run.rows[:, 1].astype(int)) == [1, 2, 3, 4, 5, 6]


def test_registered_and_parameters_validated() -> None:
    tracker, params = build("trackers", "iou", ["sigma_iou=0.3", "t_min=4"])
    assert isinstance(tracker, IOUTracker) and tracker.sigma_iou == 0.3 and params["t_min"] == 4
    with pytest.raises(ConfigError, match="sigma_x"):
        build("trackers", "iou", ["sigma_x=1"])


def test_bad_detections_shape_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"\(N, 5\)"):
        IOUTracker().update(np.zeros((3, 4)), None)
