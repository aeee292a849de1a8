"""The learned detector's working resolution (mot_bench.centernet.resolution): frames scaled to fit the size the
network learned at, boxes mapped back; and the small version of the 4K construction of issue #31 (the embedded
benchmark's frames upscaled, written as P-DESTRE videos): the same AP as at the learned size, where the native
size finds next to nothing."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from mot_bench.centernet.resolution import (
    boxes_to_frame,
    boxes_to_working,
    parse_input_size,
    recorded_input_size,
    to_working,
    working_shape,
)
from mot_bench.errors import ConfigError


def test_sizes_parse_and_bad_ones_name_the_argument():
    assert parse_input_size("640x360") == (640, 360) and parse_input_size(" Native ") is None
    for bad in ("640", "640x", "x360", "640x360x3", "-640x360", "8x8", "auto"):
        with pytest.raises(ConfigError, match="--input-size"):
            parse_input_size(bad, "--input-size")


def test_a_frame_at_the_working_size_is_not_touched_and_others_fit_it_with_their_aspect():
    frame = np.zeros((360, 640, 3), np.uint8)
    same, scale = to_working(frame, (640, 360))
    assert same is frame and scale == 1.0
    assert to_working(frame, None)[0] is frame
    big = np.zeros((2160, 3840, 3), np.uint8)
    small, scale = to_working(big, (640, 360))
    assert small.shape == (360, 640, 3) and scale == pytest.approx(1 / 6)
    pets, scale = to_working(np.zeros((576, 768, 3), np.uint8), (640, 360))  # taller aspect: height decides
    assert pets.shape == (360, 480, 3) and scale == pytest.approx(0.625)
    up, scale = to_working(np.zeros((180, 320, 3), np.uint8), (640, 360))
    assert up.shape == (360, 640, 3) and scale == 2.0
    assert working_shape((3840, 2160), (640, 360)) == (640, 360)
    boxes = np.array([[10.0, 20.0, 30.0, 60.0, 0.9]])
    assert np.allclose(boxes_to_frame(boxes_to_working(boxes[:, :4], 0.25), 0.25), boxes[:, :4])
    assert boxes_to_frame(boxes, 0.5)[0, 4] == 0.9  # the score is kept


def test_the_recorded_size_and_the_one_of_checkpoints_from_before_it():
    assert recorded_input_size({"input_size": "1280x720"}) == (1280, 720)
    assert recorded_input_size({"input_size": "native"}) is None
    legacy = {"dataset": "synthetic", "dataset_meta": {"variant": "default"}}
    assert recorded_input_size(legacy) == (640, 360)  # the embedded benchmark's frames, which they learned at
    assert recorded_input_size({"dataset": "mot:/data/MOT17"}) is None  # never scaled before: still not
    with pytest.raises(ConfigError, match="input_size"):
        recorded_input_size({"input_size": "big"})


def test_the_detector_refuses_a_bad_size_in_one_line():
    from mot_bench.detectors.centernet import CenterNetDetector

    with pytest.raises(ConfigError, match="input_size must be WIDTHxHEIGHT"):
        CenterNetDetector(input_size="large")


FRAMES = 12


def _upscaled_pdestre(root: Path, factor: int):
    """The first frames of two synthetic:tiny videos (320x180) upscaled ``factor`` times as a P-DESTRE folder."""
    from mot_bench.data.pdestre import load_pdestre
    from mot_bench.data.specs import load_dataset
    from mot_bench.testing import upscaled_pdestre

    tiny = load_dataset("synthetic:tiny")
    return load_pdestre(upscaled_pdestre(tiny, sorted(tiny.names())[:2], root, factor, FRAMES))


def test_upscaled_footage_gives_the_learned_sizes_ap_and_the_native_size_does_not(tmp_path):
    """The committed detector learned at 640x360: tiny's frames upscaled 2x (640x360) and 6x (1920x1080, scaled
    back down to fit 640x360 by the detector) score alike; run at 1920x1080 itself, people 3 times taller than it
    has ever seen, it finds next to nothing."""
    from mot_bench.detectors.centernet import CenterNetDetector
    from mot_bench.run.detect import run_detector, score_fold

    def ap(factor: int, input_size: str) -> float:
        dataset = _upscaled_pdestre(tmp_path / f"x{factor}-{input_size}", factor)
        result = run_detector(dataset, CenterNetDetector(fold=0, input_size=input_size), "centernet", None, "all")
        return score_fold(dataset, result)["AP"]

    learned = ap(2, "auto")
    assert learned > 0.5
    assert ap(6, "auto") == pytest.approx(learned, abs=0.05)
    assert ap(6, "native") < learned / 3


def test_regress_maps_boxes_to_the_working_size_and_back():
    """Re-localising on a frame three times the working size gives (in that frame's pixels) three times the boxes
    of the frame at the working size, and the same scores."""
    from mot_bench.data.specs import load_dataset
    from mot_bench.detectors.centernet import CenterNetDetector

    seq = load_dataset("synthetic:tiny")[sorted(load_dataset("synthetic:tiny").names())[0]]
    frame = cv2.resize(seq.frame(5), (640, 360), interpolation=cv2.INTER_LINEAR)
    big = cv2.resize(frame, (1920, 1080), interpolation=cv2.INTER_LINEAR)
    det = CenterNetDetector(fold=0)
    boxes = det.detect(5, frame)
    boxes = boxes[boxes[:, 4] >= 0.5][:5, :4]
    assert len(boxes)
    small_boxes, small_scores = det.regress(5, frame, boxes)
    big_boxes, big_scores = det.regress(6, big, boxes * 3)
    # within 5 % of each box's height (the frame scaled back down is close to, not exactly, the original)
    assert (np.abs(big_boxes / 3 - small_boxes) < 0.05 * small_boxes[:, 3:4]).all()
    assert np.abs(big_scores - small_scores).max() < 0.1


def test_the_onnx_export_carries_the_working_resolution(tmp_path, capsys):
    """``mot-bench export`` records the checkpoint's working size in the model; the onnx detector scales frames
    to it as the PyTorch detector does, so both give the same boxes on a frame twice that size."""
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    from mot_bench.cli import main
    from mot_bench.data.specs import load_dataset
    from mot_bench.detectors.centernet import CenterNetDetector
    from mot_bench.detectors.onnx import OnnxDetector

    out = tmp_path / "det.onnx"
    assert main(["export", "--fold", "0", "--out", str(out)]) == 0, capsys.readouterr().err
    onnx = OnnxDetector(model=str(out))
    assert onnx.layout == "centernet" and onnx.working_size == (640, 360)
    tiny = load_dataset("synthetic:tiny")
    frame = cv2.resize(tiny[sorted(tiny.names())[0]].frame(3), (1280, 720), interpolation=cv2.INTER_LINEAR)
    ours, theirs = CenterNetDetector(fold=0).detect(3, frame), onnx.detect(3, frame)
    assert len(ours) and ours.shape == theirs.shape
    assert np.abs(ours - theirs).max() <= 0.02  # 0.01 px at the working size, mapped back x2


def test_training_validation_keeps_its_frames_at_the_working_size_and_scores_in_frame_pixels(tmp_path):
    """The trainer's validation frames of 1920x1080 footage are kept at 640x360 (a 4K validation set takes what a
    640x360 one does) and score what the predictor scaling each frame itself scores."""
    from mot_bench.centernet.checkpoint import committed_path, load_detector
    from mot_bench.centernet.predict import Predictor
    from mot_bench.centernet.train import Validation
    from mot_bench.metrics.detection import frames_ap

    dataset = _upscaled_pdestre(tmp_path / "x6", 6)
    net, _ = load_detector(committed_path("centernet", 0))
    val = Validation(dataset, sorted(dataset.names()), step=3, input_size=(640, 360))
    kept = val.ap(net)
    assert all(img.shape == (360, 640, 3) for imgs in val._images.values() for img in imgs)
    direct = frames_ap(dataset, val.frames, Predictor(net, input_size=(640, 360)))
    assert kept["AP"] == pytest.approx(direct["AP"], abs=1e-9) and kept["AP"] > 0.5
