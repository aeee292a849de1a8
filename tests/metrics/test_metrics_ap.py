"""Detection AP@0.5 (PASCAL VOC 2012 devkit style) against hand-computed cases and a brute-force reference."""
from __future__ import annotations


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mot_bench.data.mot import read_mot_detections, read_mot_gt
from mot_bench.data.sequence import Detections, GroundTruth
from mot_bench.metrics import detection_ap
from paths import SHARED_DATA

SHARED = SHARED_DATA / "mot15"


def _scalar_iou(a, b) -> float:
    iw = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def _brute_force_ap(gt_rows, evaluated, det_rows, thr=0.5) -> float:
    """Straight loops over the VOC rules; AP as the sum over recall steps of the best precision at or beyond."""
    order = sorted(range(len(det_rows)), key=lambda k: -det_rows[k][5])  # stable: ties keep input order
    taken = [False] * len(gt_rows)
    marks = []
    for k in order:
        f, box = det_rows[k][0], det_rows[k][1:5]
        best, best_j = -1.0, -1
        for j, g in enumerate(gt_rows):
            if g[0] == f:
                o = _scalar_iou(box, g[1:5])
                if o > best:
                    best, best_j = o, j
        if best_j >= 0 and best >= thr:
            if not evaluated[best_j]:
                continue
            if not taken[best_j]:
                taken[best_j] = True
                marks.append(1)
            else:
                marks.append(0)
        else:
            marks.append(0)
    npos = sum(evaluated)
    if npos == 0:
        return 0.0
    tp = fp = 0
    points = []
    for m in marks:
        tp += m
        fp += 1 - m
        points.append((tp / npos, tp / (tp + fp)))
    ap, prev_r = 0.0, 0.0
    for i, (r, _) in enumerate(points):
        if r > prev_r:
            ap += (r - prev_r) * max(p for rr, p in points[i:])
            prev_r = r
    return ap


def _gt(rows, evaluated=None) -> GroundTruth:
    a = np.array(rows, dtype=np.float64).reshape(-1, 5)
    return GroundTruth(a[:, 0], np.arange(len(a)), a[:, 1:5], evaluated=evaluated)


def _dets(rows) -> Detections:
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return Detections(a[:, 0], a[:, 1:5], a[:, 5])


def test_hand_computed_curve() -> None:
    gt = _gt([(1, 0, 0, 10, 10), (1, 50, 0, 10, 10)])
    dets = _dets([(1, 0, 0, 10, 10, 0.9), (1, 200, 0, 10, 10, 0.8), (1, 50, 0, 10, 10, 0.7)])
    r = detection_ap(gt, dets)
    np.testing.assert_allclose(r["recall"], [0.5, 0.5, 1.0])
    np.testing.assert_allclose(r["precision"], [1.0, 0.5, 2 / 3])
    assert r["AP"] == pytest.approx(0.5 * 1.0 + 0.5 * 2 / 3)
    assert (r["tp"], r["fp"], r["num_gt"]) == (2, 1, 2)


def test_duplicates_difficult_and_ignore_regions() -> None:
    gt = GroundTruth(np.array([1, 1]), np.array([1, 2]), np.array([[0, 0, 10, 10], [50, 0, 10, 10.0]]),
                     evaluated=np.array([True, False]), ignore_regions=np.array([[1, 300, 0, 100, 100.0]]))
    dets = _dets([
        (1, 0, 0, 10, 10, 0.9),    # TP
        (1, 0.5, 0, 10, 10, 0.8),  # duplicate of the same GT: FP
        (1, 50, 0, 10, 10, 0.7),   # matches a not-evaluated ("difficult") GT: ignored
        (1, 320, 0, 10, 10, 0.95),  # inside an ignore region: ignored
        (2, 0, 0, 10, 10, 0.6),    # a frame without GT: FP
    ])
    r = detection_ap(gt, dets)
    assert (r["tp"], r["fp"], r["ignored"], r["num_gt"]) == (1, 2, 2, 1)
    assert r["AP"] == 1.0  # full recall reached at precision 1 before any FP
    assert detection_ap(_gt([]), dets)["AP"] == 0.0


@st.composite
def _case(draw):
    gt_rows, det_rows, evaluated = [], [], []
    for f in range(1, draw(st.integers(1, 4)) + 1):
        for _ in range(draw(st.integers(0, 4))):
            gt_rows.append((f, draw(st.integers(0, 60)), draw(st.integers(0, 60)),
                            draw(st.integers(5, 30)), draw(st.integers(5, 30))))
            evaluated.append(draw(st.booleans()) or draw(st.booleans()))
        for _ in range(draw(st.integers(0, 6))):
            det_rows.append((f, draw(st.integers(0, 60)) + draw(st.floats(0, 1)), draw(st.integers(0, 60)),
                             draw(st.integers(5, 30)), draw(st.integers(5, 30)),
                             draw(st.sampled_from([0.1, 0.5, 0.5, 0.9]) | st.floats(0, 1))))
    return gt_rows, evaluated, det_rows


@settings(max_examples=150, deadline=None)
@given(_case())
def test_equals_brute_force_reference(case) -> None:
    gt_rows, evaluated, det_rows = case
    gt = _gt(gt_rows, evaluated=np.array(evaluated, dtype=bool))
    r = detection_ap(gt, _dets(det_rows))
    assert r["AP"] == pytest.approx(_brute_force_ap(gt_rows, evaluated, det_rows), abs=1e-12)
    assert 0.0 <= r["AP"] <= 1.0
    assert np.all(np.diff(r["recall"]) >= 0) and np.all((r["precision"] >= 0) & (r["precision"] <= 1))


def test_real_detections_are_scored() -> None:
    if not SHARED.is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    gt = read_mot_gt(SHARED / "TUD-Campus" / "gt" / "gt.txt")
    r = detection_ap(gt, read_mot_detections(SHARED / "TUD-Campus" / "det" / "det.txt"))
    assert 0.5 < r["AP"] <= 1.0 and r["num_gt"] == 359 and r["tp"] + r["fp"] == 321
