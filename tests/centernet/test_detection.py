"""The learned detector: targets, loss, decoding round trip, input checks, AP by height, training + resume."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from mot_bench.data.sequence import Detections, GroundTruth
from mot_bench.centernet.decode import nms, peaks
from mot_bench.metrics.detection import concat_sequences, detection_scores
from mot_bench.centernet.loss import cell_boxes, detection_loss, focal_loss, giou_loss
from mot_bench.centernet.model import STRIDE, CenterNetSmall
from mot_bench.centernet.predict import Predictor, frames_to_tensor
from mot_bench.centernet.targets import ALPHA, BatchTargets, encode, gaussian_radii
from mot_bench.errors import ConfigError
from mot_bench.metrics.ap import detection_ap


def _logit(p: np.ndarray) -> torch.Tensor:
    p = np.clip(p, 1e-6, 1 - 1e-6)
    return torch.from_numpy(np.log(p / (1 - p))).float()


def _dense(t, shape):
    """(Log-)size / offset maps holding the targets at their cells (zero elsewhere)."""
    ho, wo = shape
    size = np.zeros((2, ho * wo), np.float32)
    off = np.zeros((2, ho * wo), np.float32)
    size[:, t.index] = np.log(t.size.T)  # the head predicts log sizes
    off[:, t.index] = t.offset.T
    return torch.from_numpy(size.reshape(1, 2, ho, wo)), torch.from_numpy(off.reshape(1, 2, ho, wo))


def _exact_heads(t, shape):
    """(Log-)size / offset maps under which every regression cell decodes to the box it learns."""
    ho, wo = shape
    size = np.zeros((2, ho * wo), np.float32)
    off = np.zeros((2, ho * wo), np.float32)
    b = t.reg_box
    size[:, t.reg_index] = np.log(np.stack([b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]]))
    off[0, t.reg_index] = (b[:, 0] + b[:, 2]) / 2 - t.reg_index % wo
    off[1, t.reg_index] = (b[:, 1] + b[:, 3]) / 2 - t.reg_index // wo
    return torch.from_numpy(size.reshape(1, 2, ho, wo)), torch.from_numpy(off.reshape(1, 2, ho, wo))


def test_gaussian_radii_follow_the_box_aspect_and_are_zero_for_tiny_boxes():
    assert gaussian_radii(0.5, 0.5, ALPHA) == (0, 0)
    ry, rx = gaussian_radii(16, 6, ALPHA)
    assert ry > rx > 0  # a standing person's heatmap is tall (TTFNet), not round (CornerNet)
    radii = [gaussian_radii(h, h / 2, ALPHA) for h in (4, 8, 16, 32)]
    assert radii == sorted(radii) and radii[-1] > radii[0]


def test_every_person_has_regression_cells_weighted_to_its_log_area_and_the_smaller_wins_overlaps():
    boxes = np.array([[100.0, 40.0, 40.0, 100.0], [110.0, 60.0, 16.0, 40.0], [300.0, 200.0, 20.0, 48.0]])
    t = encode(boxes, (368, 640))
    owners = {tuple(np.round(b * 4, 3)) for b in t.reg_box}
    assert owners == {(x, y, x + w, y + h) for x, y, w, h in boxes}  # each box is learnt somewhere
    assert set(t.index) <= set(t.reg_index)  # the peak cells regress their own box ...
    small_peak = t.index[1]
    np.testing.assert_allclose(t.reg_box[t.reg_index == small_peak][0] * 4, [110, 60, 126, 100])  # ... smaller wins
    third = np.all(np.isclose(t.reg_box * 4, [300, 200, 320, 248]), axis=1)
    assert t.reg_weight[third].sum() == pytest.approx(np.log(20 * 48), rel=1e-5)  # sum of G / sum(G) * log(area)
    assert np.all(t.reg_weight > 0)


def test_giou_is_zero_for_equal_boxes_and_grows_with_the_gap():
    a = torch.tensor([[0.0, 0.0, 2.0, 4.0]] * 3)
    b = torch.tensor([[0.0, 0.0, 2.0, 4.0], [1.0, 0.0, 3.0, 4.0], [10.0, 0.0, 12.0, 4.0]])
    loss = giou_loss(a, b)
    assert float(loss[0]) == pytest.approx(0.0, abs=1e-6)
    assert 0 < float(loss[1]) < 1 < float(loss[2]) < 2


def test_targets_decode_back_to_the_boxes_including_ones_cut_by_the_border():
    boxes = np.array([[100.5, 40.25, 30.0, 70.0],  # inside
                      [-40.0, 100.0, 60.0, 50.0],  # centre left of the image
                      [600.0, 300.0, 80.0, 90.0]])  # cut at the right and bottom
    t = encode(boxes, (368, 640))
    ho, wo = 368 // STRIDE, 640 // STRIDE
    assert t.heatmap.shape == (ho, wo) and t.heatmap.max() == 1.0 and (t.heatmap == 1.0).sum() == 3
    assert np.all((t.offset[0] >= 0) & (t.offset[0] < 1))  # CenterNet's sub-cell offset inside the image
    assert t.offset[1, 0] < -1  # the cut box's centre lies outside, left of its peak
    size, off = _dense(t, (ho, wo))
    dets = peaks(_logit(t.heatmap[None, None]), size, off, min_score=0.5)[0]
    order = np.argsort(dets[:, 0])
    np.testing.assert_allclose(dets[order, :4], boxes[np.argsort(boxes[:, 0])], atol=1e-4)


def test_boxes_without_a_visible_part_give_no_target():
    t = encode(np.array([[-100.0, 10.0, 50.0, 50.0], [10.0, 400.0, 20.0, 20.0]]), (368, 640))
    assert len(t.index) == 0 and t.heatmap.max() == 0.0


def test_focal_loss_is_small_for_the_right_map_and_large_for_a_wrong_one():
    t = encode(np.array([[100.0, 40.0, 30.0, 70.0]]), (128, 256))
    target = torch.from_numpy(t.heatmap)[None, None]
    right = focal_loss(_logit(t.heatmap[None, None] * 0.999), target)
    wrong = focal_loss(torch.full_like(target, -2.19), target)
    assert 0 < float(right) < float(wrong) / 10
    size, off = _exact_heads(t, t.heatmap.shape)
    batch = BatchTargets.collate([t])
    total, parts = detection_loss(_logit(t.heatmap[None, None]), size, off, batch)
    assert parts["box"] == pytest.approx(0.0, abs=1e-5)
    assert float(total) == pytest.approx(parts["heatmap"], abs=1e-4)
    np.testing.assert_allclose(cell_boxes(size, off, batch.reg_batch, batch.reg_index).numpy(), t.reg_box, atol=1e-4)
    _, worse = detection_loss(_logit(t.heatmap[None, None]), size + 0.3, off, batch)
    assert worse["box"] > 0.1


def test_nms_keeps_the_best_of_near_duplicates_and_distinct_boxes():
    dets = np.array([[10, 10, 20, 40, 0.9], [11, 10, 20, 40, 0.8], [100, 10, 20, 40, 0.7]], dtype=float)
    kept = nms(dets, 0.6)
    np.testing.assert_array_equal(kept[:, 4], [0.9, 0.7])
    assert len(nms(dets, 1.0)) == 3


@pytest.mark.parametrize("frame, message", [
    (np.zeros((64, 64), np.uint8), r"shape \(H, W, 3\)"),
    (np.zeros((64, 64, 4), np.uint8), r"shape \(H, W, 3\)"),
    (np.zeros((64, 64, 3), np.float32), "uint8"),
    (np.zeros((4, 64, 3), np.uint8), "too small"),
])
def test_bad_frames_are_one_line_errors(frame, message):
    with pytest.raises(ConfigError, match=message):
        frames_to_tensor([frame])


def test_frames_are_padded_to_a_multiple_of_16_and_the_predictor_returns_boxes():
    x = frames_to_tensor([np.full((90, 100, 3), 255, np.uint8)])
    assert x.shape == (1, 3, 96, 112) and float(x[0, :, :90, :100].min()) == 1.0 and float(x[0, :, 90:].max()) == 0.0
    torch.manual_seed(0)
    dets = Predictor(CenterNetSmall(), min_score=0.0)([np.zeros((90, 100, 3), np.uint8)] * 2)
    assert len(dets) == 2 and all(d.shape[1] == 5 for d in dets)
    with pytest.raises(ConfigError, match="nms_iou"):
        Predictor(CenterNetSmall(), nms_iou=0.0)


def _gt_and_dets():
    gt = GroundTruth(frames=[1, 1, 1, 2], ids=[1, 2, 3, 1],
                     boxes=[[0, 0, 10, 20], [50, 0, 20, 50], [100, 0, 40, 90], [0, 0, 10, 20]],
                     visibility=[1.0, 0.3, 0.9, 1.0])
    det = Detections(frames=[1, 1, 1, 2, 2], boxes=[[0, 0, 10, 20], [50, 0, 20, 50], [300, 0, 40, 90],
                                                    [0, 0, 10, 20], [200, 0, 10, 20]],
                     scores=[0.9, 0.8, 0.95, 0.7, 0.6])
    return gt, det


def test_ap_by_height_scores_each_bin_on_its_own_people_and_boxes():
    gt, det = _gt_and_dets()
    s = detection_scores(gt, det)
    assert s["AP"] == pytest.approx(detection_ap(gt, det)["AP"])
    # small (< 32 px): two GT boxes, two hits (0.9, 0.7) and one small false positive (0.6) ranked last: AP 1
    assert s["AP_small"] == pytest.approx(1.0) and s["num_gt_small"] == 2
    # medium: one GT, found at 0.8; the medium box at 0.95 is large-sized: not in this bin's ranking
    assert s["AP_medium"] == pytest.approx(1.0)
    # large: one GT, missed; the large false positive (0.95) counts
    assert s["AP_large"] == 0.0
    # visibility: the occluded person (0.3) is found, but every unmatched box is a false positive in each bin
    # occluded: ranked 0.95 (FP), 0.9 (visible person: ignored), 0.8 (TP): precision 1/2 at recall 1
    assert s["AP_occluded"] == pytest.approx(0.5) and s["AP_visible"] < 1.0
    assert s["Recall"] == pytest.approx(3 / 4) and s["Precision"] == pytest.approx(3 / 5)


def test_concatenated_sequences_score_as_one_and_frames_never_meet():
    gt, det = _gt_and_dets()
    g2, d2 = concat_sequences([(gt, det), (gt, det)])
    assert len(g2) == 2 * len(gt) and len(np.intersect1d(g2.frames[:4], g2.frames[4:])) == 0
    assert detection_ap(g2, d2)["AP"] == pytest.approx(detection_ap(gt, det)["AP"])


def test_the_settings_module_names_the_network_widths():
    from mot_bench.centernet import model, settings

    assert tuple(model.WIDTHS) == settings.WIDTHS


def test_fold_summary_is_mean_and_sample_std_and_none_where_a_fold_lacks_a_value():
    from mot_bench.run.detect import summarise

    folds = {"fold0": {"AP": 0.6, "AP_small": None, "AP_medium": 0.5, "AP_large": 0.7, "AP_occluded": 0.1,
                       "AP_visible": 0.8, "Precision": 0.3, "Recall": 0.7, "fps": 20.0},
             "fold1": {"AP": 0.8, "AP_small": 0.4, "AP_medium": 0.7, "AP_large": 0.9, "AP_occluded": 0.3,
                       "AP_visible": 0.9, "Precision": 0.5, "Recall": 0.9, "fps": 30.0}}
    out = summarise(folds)
    assert out["AP"] == pytest.approx(0.7) and out["AP_std"] == pytest.approx(np.std([0.6, 0.8], ddof=1))
    assert out["AP_small"] is None and out["fps"] == pytest.approx(25.0)
    assert "AP_std" not in summarise({"fold0": folds["fold0"]})


# --- the detection cache's code digest --------------------------------------------------------------------------

def test_code_digest_ignores_the_trainer_and_follows_the_box_code(tmp_path, monkeypatch):
    """Editing train.py (or another training module) keeps the cached boxes; editing decoding or the detect engine
    makes them again. The excluded modules exist, and none of them is imported by the modules that make boxes."""
    import ast
    import shutil
    from pathlib import Path

    import mot_bench
    from mot_bench.run import detection_cache as cache

    package = Path(mot_bench.__file__).resolve().parent
    for name in cache.TRAINING_MODULES:
        assert (package / "centernet" / name).is_file(), name
    left_out = {Path(n).stem for n in cache.TRAINING_MODULES}
    box_code = [p for p in (package / "centernet").glob("*.py") if p.stem not in left_out]
    box_code += [*(package / "detectors").glob("*.py"), package / "run" / "detect.py", package / "run" / "detection_cache.py"]
    for path in box_code:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("mot_bench.centernet"):
                imported = {node.module.rsplit(".", 1)[-1]} | {a.name for a in node.names}
                assert not imported & left_out, f"{path.name} imports a module the digest leaves out: {node.module}"

    copy = tmp_path / "mot_bench"
    for sub in ("centernet", "detectors"):
        shutil.copytree(package / sub, copy / sub)
    (copy / "run").mkdir()
    for name in ("detect.py", "detection_cache.py"):
        shutil.copy(package / "run" / name, copy / "run" / name)
    monkeypatch.setattr(mot_bench, "__file__", str(copy / "__init__.py"))
    before = cache.code_digest()
    (copy / "centernet" / "train.py").write_text((copy / "centernet" / "train.py").read_text() + "\n# edited\n")
    assert cache.code_digest() == before
    (copy / "centernet" / "decode.py").write_text((copy / "centernet" / "decode.py").read_text() + "\n# edited\n")
    edited = cache.code_digest()
    assert edited != before
    (copy / "run" / "detect.py").write_text((copy / "run" / "detect.py").read_text() + "\n# edited\n")
    assert cache.code_digest() != edited
