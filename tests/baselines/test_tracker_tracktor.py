"""Tracktor (baselines/tracktor.py), the detector hand-over it needs (needs_detector / attach_detector), the centre-
heatmap re-localisation (detection.decode.relocalise, CenterNetDetector.regress) and ECC camera motion compensation."""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from baselines.cmc import estimate_warp, to_gray, warp_boxes
from baselines.tracktor import TracktorTracker, _Track
from mot_bench.cli import main
from mot_bench.centernet.decode import peaks, relocalise
from mot_bench.centernet.model import STRIDE
from mot_bench.detectors.oracle import OracleDetector
from mot_bench.errors import ConfigError, PluginError
from mot_bench.geometry import iou_matrix
from mot_bench.protocol import Cell
from mot_bench.run import RunSpec, run_cell
from mot_bench.testing import walking_dataset
from mot_bench.tracker import TrackerAdapter

TINY = "synthetic:tiny"


# --- re-localisation on dense outputs ----------------------------------------------------------------------

def _dense(h: int = 20, w: int = 30) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """A heatmap (logits) with two peaks, log sizes and offsets, as the network outputs them for one image."""
    heat = torch.full((1, 1, h, w), -6.0)
    heat[0, 0, 10, 10] = 2.0   # sigmoid 0.88
    heat[0, 0, 10, 16] = 0.0   # sigmoid 0.5, 6 cells (24 px) to the right
    size = torch.zeros((1, 2, h, w))
    size[0, 0, 10, 10], size[0, 1, 10, 10] = np.log(3.0), np.log(8.0)  # 12 x 32 px
    size[0, 0, 10, 16], size[0, 1, 10, 16] = np.log(3.0), np.log(8.0)
    offset = torch.full((1, 2, h, w), 0.5)
    return heat, size, offset


def test_relocalise_takes_the_peak_near_the_box_and_decodes_it_like_a_detection():
    heat, size, offset = _dense()
    # the stronger peak decodes to the box (36, 26, 12, 32), centre (42, 42); a previous box 5 px to the right of
    # it (centre 11.75 cells; window +- max(0.3 x 3, 1) cells) still holds its cell
    prev = np.array([[36.0 + 5, 26.0, 12.0, 32.0]])
    boxes, scores = relocalise(heat, size, offset, prev, window=0.3)
    detected = peaks(heat, size, offset, top_k=5, min_score=0.3)[0]
    first = detected[np.argmax(detected[:, 4])]
    np.testing.assert_allclose(boxes[0], first[:4])  # the same box peaks() decodes at that cell
    assert scores[0] == pytest.approx(first[4]) and scores[0] == pytest.approx(torch.sigmoid(torch.tensor(2.0)).item())


def test_relocalise_window_is_a_fraction_of_the_box():
    heat, size, offset = _dense()
    # a box centred on the weaker peak (cell 16): 6 cells from the stronger one; window 0.3 x 12 px = 0.9 cell
    # (at least 1 cell) does not reach it, a window of 2 box widths (6 cells) does
    prev = np.array([[16.5 * STRIDE - 6, 10.5 * STRIDE - 16, 12.0, 32.0]])
    _, near = relocalise(heat, size, offset, prev, window=0.3)
    _, wide = relocalise(heat, size, offset, prev, window=2.0)
    assert near[0] == pytest.approx(0.5) and wide[0] == pytest.approx(torch.sigmoid(torch.tensor(2.0)).item())


def test_relocalise_box_outside_the_map_keeps_its_place_with_score_zero():
    heat, size, offset = _dense()
    prev = np.array([[-200.0, -300.0, 12.0, 32.0], [40.0, 26.0, 12.0, 32.0]])
    boxes, scores = relocalise(heat, size, offset, prev, window=0.3)
    np.testing.assert_array_equal(boxes[0], prev[0])
    assert scores[0] == 0.0 and scores[1] > 0.5
    empty_boxes, empty_scores = relocalise(heat, size, offset, np.zeros((0, 4)), window=0.3)
    assert empty_boxes.shape == (0, 4) and empty_scores.shape == (0,)


# --- the learned detector's regress and its cache ------------------------------------------------------------

@pytest.fixture(scope="module")
def centernet():
    from mot_bench.detectors.centernet import CenterNetDetector

    return CenterNetDetector(fold=0)


@pytest.fixture(scope="module")
def synthetic_frames(cache):
    from mot_bench.data.specs import load_dataset

    seq = next(iter(load_dataset(TINY)))
    return seq, [seq.frame(t) for t in (1, 2)]


def test_centernet_detect_is_unchanged_and_regress_reuses_the_frames_network_pass(centernet, synthetic_frames):
    seq, (f1, f2) = synthetic_frames
    centernet.reset(seq, 0)
    dets = centernet.detect(1, f1)
    from mot_bench.threads import ThreadPolicy

    with ThreadPolicy(1).torch():  # every pass of the detector runs at one thread (its boxes' last bits depend on it)
        np.testing.assert_array_equal(dets, centernet.predictor([f1])[0])  # the cache does not change a number
    assert centernet.network_passes == 1
    boxes, scores = centernet.regress(1, f1, np.array([[50.0, 40.0, 14.0, 36.0]]))
    assert centernet.network_passes == 1  # the detected frame's dense outputs, not a second pass
    assert boxes.shape == (1, 4) and scores.shape == (1,) and 0.0 <= scores[0] <= 1.0
    centernet.regress(2, f2, boxes)
    assert centernet.network_passes == 2  # another frame: the network runs on it
    from mot_bench.detectors.centernet import CenterNetDetector

    fresh = CenterNetDetector(fold=0)  # no cache: its own pass on frame 1 gives the very same re-localisation
    fresh.reset(seq, 0)
    again, again_scores = fresh.regress(1, f1, np.array([[50.0, 40.0, 14.0, 36.0]]))
    np.testing.assert_array_equal(again, boxes)
    np.testing.assert_array_equal(again_scores, scores)
    centernet.reset(seq, 0)
    assert centernet.network_passes == 0


def test_centernet_regress_of_its_own_detections_finds_at_least_their_scores(centernet, synthetic_frames):
    """The window of a detection's box holds the detection's own peak, so its re-localised score is at least the
    detection's (the maximum over a window holding it); a box wholly outside the frame (an offset can point there)
    re-localises to nothing, score 0."""
    seq, (f1, _) = synthetic_frames
    centernet.reset(seq, 0)
    dets = centernet.detect(1, f1)
    h, w = f1.shape[:2]
    seen = (dets[:, 0] < w) & (dets[:, 1] < h) & (dets[:, 0] + dets[:, 2] > 0) & (dets[:, 1] + dets[:, 3] > 0)
    assert seen.sum() >= 5
    _, scores = centernet.regress(1, f1, dets[:, :4])
    assert np.all(scores[seen] >= dets[seen, 4] - 1e-6)
    assert np.all(scores[~seen] == 0.0)


# --- camera motion compensation ------------------------------------------------------------------------------

def _texture(h: int = 120, w: int = 160) -> np.ndarray:
    import cv2

    rng = np.random.default_rng(0)
    noise = rng.integers(0, 256, size=(h, w), dtype=np.uint8)
    return cv2.GaussianBlur(noise, (0, 0), 3.0)


@pytest.mark.parametrize("dx, dy", [(3.0, -2.0), (-1.5, 4.0)])
def test_ecc_gives_a_shift_back(dx, dy):
    import cv2

    previous = _texture()
    shift = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]])
    current = cv2.warpAffine(previous, shift, previous.shape[::-1], borderMode=cv2.BORDER_REFLECT)
    warp, converged = estimate_warp(previous, current, "euclidean", 100, 1e-5)
    assert converged
    np.testing.assert_allclose(warp[:, 2], [dx, dy], atol=0.1)
    np.testing.assert_allclose(warp[:, :2], np.eye(2), atol=0.01)
    moved = warp_boxes(np.array([[20.0, 30.0, 10.0, 25.0]]), warp)
    np.testing.assert_allclose(moved, [[20.0 + dx, 30.0 + dy, 10.0, 25.0]], atol=0.15)


def test_ecc_on_a_blank_frame_is_no_compensation():
    blank = np.full((60, 80), 128, np.uint8)
    warp, converged = estimate_warp(blank, blank.copy())
    assert not converged and np.array_equal(warp, np.eye(2, 3))


def test_frames_without_alignment_are_said_at_the_end(capsys):
    """A blank video gives ECC nothing to align: the tracker says so once, at the end of the sequence."""
    class Nothing:
        def regress(self, frame_number, frame, boxes):
            return np.asarray(boxes, float), np.ones(len(boxes))

    tracker = TracktorTracker()
    tracker.attach_detector(Nothing())
    tracker.reset(None)
    blank = np.full((60, 80, 3), 128, np.uint8)
    for _ in range(3):
        tracker.update(np.array([[10.0, 10.0, 10.0, 30.0, 0.9]]), blank)
    assert tracker.align_failures == 2 and tracker.finish() is None
    assert "ECC alignment did not converge on 2 of 3 frames" in capsys.readouterr().err


def test_to_gray_is_one_channel():
    assert to_gray(np.zeros((6, 8, 3), np.uint8)).shape == (6, 8)


# --- the tracker loop with a detector that re-localises to ground truth -------------------------------------

class GroundTruthRegressor(OracleDetector):
    """A test detector: the oracle's detections, and ``regress`` moving each box to the ground-truth box it overlaps
    most (score 1), or score 0 where it overlaps none by IoU 0.3 (so the tracker logic is tested, not a network)."""

    def regress(self, frame_number, frame, boxes):
        self.regress_frames = getattr(self, "regress_frames", []) + [frame_number]
        gt = self.sequence.gt
        truth = gt.boxes[gt.rows(frame_number)]
        out, scores = np.array(boxes, dtype=float), np.zeros(len(boxes))
        if len(truth) and len(boxes):
            iou = iou_matrix(boxes, truth)
            best = iou.argmax(axis=1)
            hit = iou[np.arange(len(boxes)), best] >= 0.3
            out[hit] = truth[best[hit]]
            scores[hit] = 1.0
        return out, scores


def _spec(tracker: str, params: list[str] | None = None, detector: str = f"{__name__}:GroundTruthRegressor",
          detector_params: list[str] | None = None) -> RunSpec:
    return RunSpec.of(tracker, params or [], detector=detector,
                   detector_params=detector_params or ["jitter=0", "fp_rate=0", "miss_rate=0", "occlusion_miss=0",
                                                       "small_miss=0", "score_noise=0"])


def test_tracktor_with_a_perfect_regressor_keeps_every_identity():
    result = run_cell(walking_dataset(), Cell(None, "walk"), _spec("tracktor"))
    assert result.status == "ok", result.error
    m = result.metrics
    assert m["IDSW"] == 0 and m["FN"] == 0 and m["FP"] == 0 and m["MOTA"] == 1.0
    assert sorted(set(result.tracks.ids.tolist())) == [1, 2, 3]


def test_tracktor_kills_tracks_whose_regression_fails_and_starts_them_again_from_detections():
    """sigma_active = 1 kills every track at its first regression (score 1 is not above 1), so each frame's people
    come back as new tracks from the detections: ids change every frame, boxes still right."""
    result = run_cell(walking_dataset(), Cell(None, "walk"), _spec("tracktor", ["sigma_active=1.0"]))
    assert result.status == "ok", result.error
    assert result.metrics["FN"] == 0 and result.metrics["IDSW"] > 0
    assert len(set(result.tracks.ids.tolist())) == 3 * 20


def test_new_detections_overlapping_a_track_start_nothing():
    tracker = TracktorTracker(do_align=False)
    tracker._active = [_Track(1, np.array([10.0, 10.0, 10.0, 30.0]), 0.9)]
    dets = np.array([[11.0, 10.0, 10.0, 30.0, 0.95],   # covers the track (IoU 0.82 > lambda_new 0.3)
                     [60.0, 10.0, 10.0, 30.0, 0.90],   # a new person
                     [61.0, 11.0, 10.0, 30.0, 0.80],   # a duplicate of it (NMS among detections)
                     [90.0, 10.0, 10.0, 30.0, 0.40]])  # below sigma_new 0.5
    np.testing.assert_array_equal(tracker._new_detections(dets), dets[[1]])


def test_tracks_that_slide_onto_one_person_are_merged_by_nms():
    class Onto:
        def regress(self, frame_number, frame, boxes):
            return np.array([[10.0, 10.0, 10.0, 30.0], [10.5, 10.0, 10.0, 30.0]]), np.array([0.9, 0.8])

    tracker = TracktorTracker(do_align=False, encoder="none")
    tracker.attach_detector(Onto())
    tracker._active = [_Track(1, np.array([8.0, 10.0, 10.0, 30.0]), 0.9), _Track(2, np.array([14.0, 10.0, 10.0, 30.0]), 0.9)]
    out = tracker.update(np.zeros((0, 5)), np.zeros((60, 80, 3), np.uint8))
    np.testing.assert_array_equal(out, [[1.0, 10.0, 10.0, 10.0, 30.0]])  # the higher-scored one stays


def test_tracktor_plus_plus_reidentifies_by_appearance_only_where_boxes_overlap(synthetic_frames):
    seq, (frame, _) = synthetic_frames
    tracker = TracktorTracker(encoder="vmf", fold=0, do_align=False)
    gt = seq.gt
    box = gt.boxes[gt.rows(1)][0]
    emb = tracker._embed(frame, box[None])[0]
    lost = _Track(7, box.copy(), 0.9, features=[emb])
    tracker._inactive = [lost]
    far = box + np.array([200.0, 0.0, 0.0, 0.0])  # same look, but IoU 0 with the lost track's box
    dets = np.array([[*far, 0.9], [*box, 0.9]])
    rest = tracker._reidentify(dets, np.stack([emb, emb]))
    assert rest == [0] and tracker._active == [lost] and not tracker._inactive
    np.testing.assert_array_equal(lost.box, box)


def test_tracktor_parameters_are_checked():
    for bad in ({"sigma_active": 1.5}, {"lambda_new": 0.0}, {"warp_mode": "homography"}, {"inactive_patience": -1}):
        with pytest.raises(ConfigError):
            TracktorTracker(**bad)


# --- the tracker API: needs_detector / attach_detector --------------------------------------------------------

class JointTracker:
    """A user's joint detector-tracker: plain class, declares needs_detector and takes the detector."""

    needs_detector = True

    def attach_detector(self, detector):
        self.detector = detector
        JointTracker.seen.append(detector)

    def reset(self, info):
        assert self.detector is not None  # handed over before reset
        self.n = 0

    def update(self, detections, frame):
        assert self.detector.detect is not None
        return np.column_stack([np.arange(1, len(detections) + 1), detections[:, :4]])


JointTracker.seen = []


class PlainTracker:
    def reset(self, info):
        pass

    def update(self, detections, frame):
        return np.zeros((0, 5))


class NeedsDetectorNoHook:
    needs_detector = True

    def reset(self, info):
        pass

    def update(self, detections, frame):
        return np.zeros((0, 5))


class NeedsRegress(JointTracker):
    detector_methods = ("regress",)


def test_a_plain_class_declaring_needs_detector_receives_the_cells_detector():
    JointTracker.seen.clear()
    result = run_cell(walking_dataset(), Cell(None, "walk"), RunSpec.of(f"{__name__}:JointTracker"))
    assert result.status == "ok", result.error
    assert len(JointTracker.seen) == 1 and isinstance(JointTracker.seen[0], OracleDetector)


def test_a_tracker_without_needs_detector_is_unchanged():
    adapter = TrackerAdapter(PlainTracker())
    assert not adapter.needs_detector and adapter.detector_methods == ()
    adapter.attach_detector(OracleDetector())  # a no-op: nothing is set on the plain class
    assert not hasattr(adapter.tracker, "detector")
    assert run_cell(walking_dataset(), Cell(None, "walk"), RunSpec.of(f"{__name__}:PlainTracker")).status == "ok"


def test_needs_detector_without_attach_detector_is_refused_in_one_line():
    with pytest.raises(PluginError, match=r"NeedsDetectorNoHook has no attach_detector\(\) method"):
        RunSpec.of(f"{__name__}:NeedsDetectorNoHook")


def test_the_env_path_hands_the_detector_over_and_checks_it():
    from mot_bench.envs.tracking import TrackingEnv

    env = TrackingEnv(walking_dataset(), sequences=["walk"], detector=OracleDetector())
    adapter = TrackerAdapter(NeedsRegress())
    with pytest.raises(ConfigError, match=r"needs a detector with regress\(frame_number, frame, boxes\).*"
                                          r"detector 'OracleDetector' has no regress\(\)"):
        adapter.attach_detector(env.unwrapped.detector)
    adapter.attach_detector(GroundTruthRegressor())  # one that has it is handed over
    assert isinstance(adapter.tracker.detector, GroundTruthRegressor)


@pytest.mark.parametrize("tracker, detector", [("tracktor", "file"), ("tracktor", "oracle"), ("tracktor", "hog"),
                                               (f"{__name__}:NeedsRegress", "oracle")])
def test_a_detector_that_cannot_regress_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, cache, tracker,
                                                                              detector):
    out = tmp_path / "run"
    rc = main(["run", "--tracker", tracker, "--detector", detector, "--dataset", TINY, "--output", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert f"tracker {tracker!r} needs a detector with regress(frame_number, frame, boxes)" in err
    assert f"detector {detector!r} has no regress()" in err and "detectors that have it: centernet" in err
    assert not out.exists()


def test_the_detector_is_checked_before_any_data_is_loaded(tmp_path, capsys):
    rc = main(["run", "--tracker", "tracktor", "--detector", "file", "--dataset", f"mot:{tmp_path / 'no-such-folder'}",
               "--output", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 2 and "detector 'file' has no regress()" in err and "no-such-folder" not in err


def test_the_default_detector_is_checked_too(tmp_path, capsys, cache):
    """synthetic:tiny defaults to the oracle, which cannot re-localise."""
    rc = main(["run", "--tracker", "tracktor", "--dataset", TINY, "--output", str(tmp_path / "run")])
    assert rc == 2 and "detector 'oracle' has no regress()" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


# --- end to end ----------------------------------------------------------------------------------------------

def test_run_tracktor_with_centernet_on_synthetic_tiny(tmp_path, capsys, cache):
    out = tmp_path / "tracktor"
    rc = main(["run", "--tracker", "tracktor", "--detector", "centernet", "--dataset", TINY, "--output", str(out),
               "--json"])
    text = capsys.readouterr()
    assert rc == 0, text.err
    combined = json.loads(text.out)
    assert combined["FN"] >= 0 and -1e9 < combined["MOTA"] <= 1.0
    config = json.loads((out / "config.json").read_text())["run"]
    assert config["tracker"] == "tracktor" and config["detector"] == "centernet"
    assert config["tracker_params"]["sigma_active"] == 0.5 and config["detector_params"]["regress_window"] == 0.3
    assert sorted((out / "fold0").glob("*.txt"))


def test_run_tracktor_on_a_video_file(tmp_path, capsys):
    import cv2

    video = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (160, 120))
    for t in range(10):
        frame = np.full((120, 160, 3), 110, np.uint8)
        cv2.rectangle(frame, (20 + 2 * t, 30), (32 + 2 * t, 70), (40, 40, 160), -1)
        writer.write(frame)
    writer.release()
    out = tmp_path / "v"
    rc = main(["run", "--tracker", "tracktor", "--detector", "centernet", "--dataset", f"video:{video}",
               "--output", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert (out / "clip.txt").is_file()
