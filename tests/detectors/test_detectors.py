"""Detection sources: the oracle noise model, det files, and OpenCV's HOG detector on real footage."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import walking_dataset
from mot_bench import plugins
from mot_bench.data.sequence import Dataset, Detections, GroundTruth, Sequence, SequenceInfo
from mot_bench.detectors.file import FileDetector
from mot_bench.detectors.oracle import OracleDetector
from mot_bench.errors import ConfigError, DatasetFormatError
from mot_bench.geometry import iou_matrix


def _crowd(visibility: float, n_frames: int = 400, people: int = 10) -> Sequence:
    frames = np.repeat(np.arange(1, n_frames + 1), people)
    ids = np.tile(np.arange(1, people + 1), n_frames)
    boxes = np.column_stack([ids * 40.0, np.full(len(ids), 50.0), np.full(len(ids), 20.0), np.full(len(ids), 50.0)])
    gt = GroundTruth(frames, ids, boxes, visibility=np.full(len(ids), visibility))
    return Sequence(SequenceInfo("crowd", 30.0, 640, 360, n_frames, "test"), None, gt)


def _detection_rate(det: OracleDetector, seq: Sequence) -> float:
    det.reset(seq, seed=0)
    found = 0
    for t in range(1, seq.info.length + 1):
        found += len(det.detect(t, None))
    return found / len(seq.gt)


def test_noise_free_oracle_returns_gt_boxes():
    ds = walking_dataset()
    det = OracleDetector(miss_rate=0, occlusion_miss=0, small_miss=0, jitter=0, fp_rate=0, score_noise=0)
    det.reset(ds["walk"], seed=3)
    out = det.detect(5, None)
    gt = ds["walk"].gt
    expected = gt.boxes[gt.rows(5)]
    assert out.shape == (3, 5)
    np.testing.assert_allclose(sorted(map(tuple, out[:, :4])), sorted(map(tuple, expected)))
    assert np.allclose(out[:, 4], 0.95)


def test_oracle_is_deterministic_and_order_independent():
    seq = _crowd(0.8, n_frames=30)
    a, b = OracleDetector(), OracleDetector()
    a.reset(seq, seed=7)
    b.reset(seq, seed=7)
    forward = [a.detect(t, None) for t in range(1, 31)]
    backward = [b.detect(t, None) for t in range(30, 0, -1)][::-1]
    for x, y in zip(forward, backward):
        np.testing.assert_array_equal(x, y)
    c = OracleDetector()
    c.reset(seq, seed=8)
    assert any(not np.array_equal(x, c.detect(t + 1, None)) for t, x in enumerate(forward))


def test_occlusion_raises_the_miss_rate():
    det = OracleDetector(fp_rate=0)
    visible = _detection_rate(det, _crowd(1.0))
    occluded = _detection_rate(det, _crowd(0.3))
    assert visible == pytest.approx(1 - 0.04, abs=0.02)
    expected = 1 - (0.04 + 0.6 * 0.7**2)
    assert occluded == pytest.approx(expected, abs=0.03)


def test_false_positives_follow_the_rate():
    seq = _crowd(1.0, n_frames=400, people=1)
    det = OracleDetector(miss_rate=0, occlusion_miss=0, fp_rate=2.0)
    det.reset(seq, seed=1)
    counts = [len(det.detect(t, None)) - 1 for t in range(1, 401)]
    assert np.mean(counts) == pytest.approx(2.0, abs=0.25)
    out = det.detect(1, None)
    assert np.all(out[:, 2:4] > 0) and np.all((out[:, 4] > 0) & (out[:, 4] <= 1))


def test_oracle_parameters_validated():
    with pytest.raises(ConfigError, match="miss_rate"):
        plugins.build("detectors", "oracle", ["miss_rate=1.5"])
    with pytest.raises(DatasetFormatError, match="ground truth"):
        OracleDetector().reset(Sequence(SequenceInfo("v", 30, 10, 10, 5, "video")), 0)


def test_file_detector_keeps_source_order():
    dets = Detections(np.array([1, 1, 2]), np.array([[5, 5, 2, 2], [1, 1, 2, 2], [3, 3, 2, 2.0]]), np.array([.2, .9, .5]))
    seq = Sequence(SequenceInfo("s", 30, 20, 20, 2, "test"), detections=dets)
    det = FileDetector()
    det.reset(seq)
    np.testing.assert_array_equal(det.detect(1, None)[:, 0], [5, 1])
    assert len(det.detect(3, None)) == 0
    high = FileDetector(min_score=0.5)
    high.reset(seq)
    assert det.detect(1, None)[1, 4] == 0.9 and len(high.detect(1, None)) == 1
    with pytest.raises(DatasetFormatError, match="no detections"):
        FileDetector().reset(Sequence(SequenceInfo("s", 30, 20, 20, 2, "test")))


def test_hog_finds_people_in_real_footage(mot15_root):
    """OpenCV's HOG people detector on PETS09-S2L1 frames: most detections overlap a GT person."""
    from mot_bench.data.mot import load_mot

    ds: Dataset = load_mot(mot15_root)
    seq = ds["PETS09-S2L1"]
    det, _ = plugins.build("detectors", "hog", ["upscale=1.5"])
    det.reset(seq)
    hits = total = 0
    for t in (1, 100, 200):
        out = det.detect(t, seq.frame(t))
        assert out.ndim == 2 and out.shape[1] == 5
        gt = seq.gt.boxes[seq.gt.rows(t)]
        if len(out):
            hits += int((iou_matrix(out[:, :4], gt).max(axis=1) >= 0.3).sum())
            total += len(out)
    assert total >= 3
    assert hits / total >= 0.5


def test_hog_says_when_the_people_are_too_small_for_its_window(capsys):
    """Issue #17: HOG's default upscale=1 misses people under ~96 px tall; it now says so, once per sequence."""
    def seq(name: str, height: float) -> Sequence:
        gt = GroundTruth(frames=[1, 1, 2], ids=[1, 2, 1], boxes=[[0, 0, height / 2, height]] * 3)
        return Sequence(SequenceInfo(name, 30, 640, 480, 2, "test"), gt=gt)

    small = seq("small", 40.0)
    det, _ = plugins.build("detectors", "hog", [])
    det.reset(small)
    det.reset(small)
    err = capsys.readouterr().err
    assert err.count("mot-bench: warning: hog detector") == 1
    assert "'small' are 40 px tall (median)" in err and "try --detector-param upscale=2.4" in err
    plugins.build("detectors", "hog", ["upscale=2.5"])[0].reset(small)  # large enough now
    plugins.build("detectors", "hog", [])[0].reset(seq("tall", 150.0))
    assert capsys.readouterr().err == ""
    from mot_bench.cli import main

    assert main(["list", "detectors", "hog"]) == 0
    assert "96 px" in capsys.readouterr().out
