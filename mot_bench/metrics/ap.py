"""Detection average precision at IoU 0.5, PASCAL VOC 2012 devkit style (``VOCevaldet`` + ``VOCap``).

- Detections of all frames are sorted by descending score (stable: ties keep file order, as MATLAB's
  ``sort`` does in the devkit).
- Each detection takes the GT box of its frame with the largest IoU (all GT rows of the frame compete).
  If that IoU >= ``iou``: a GT row that is not evaluated ("difficult": MOTChallenge flag 0 or non-pedestrian
  classes, distractors) makes the detection ignored (neither TP nor FP); an evaluated one not yet taken makes
  a TP and is taken; an already taken one makes an FP (duplicate). Otherwise the detection is an FP.
- Detections with half or more of their area inside an ignore region of their frame are ignored (VisDrone).
- Recall = TP / (evaluated GT rows); precision = TP / (TP + FP); AP is the area under the precision
  envelope (all-point interpolation, VOC 2010+), ``sum (r[i+1] - r[i]) * max_{r' >= r[i+1]} p(r')``.

Differences from the devkit, on purpose: IoU uses continuous coordinates (no "+1" pixel), as the rest of
the project; AP is 0 when there is no evaluated GT box.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from mot_bench.data.sequence import Detections, GroundTruth, group_rows_by_frame
from mot_bench.geometry import ioa_matrix, iou_matrix
from mot_bench.metrics.preprocess import IGNORE_REGION_COVERAGE, FramePreprocessor


def voc_ap(recall: np.ndarray, precision: np.ndarray) -> float:
    """All-point interpolated AP from a recall/precision curve (``VOCap`` of the VOC 2012 devkit)."""
    mrec = np.concatenate([[0.0], np.asarray(recall, dtype=np.float64), [1.0]])
    mpre = np.concatenate([[0.0], np.asarray(precision, dtype=np.float64), [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    changes = np.nonzero(mrec[1:] != mrec[:-1])[0] + 1
    return float(np.sum((mrec[changes] - mrec[changes - 1]) * mpre[changes]))


def detection_ap(gt: GroundTruth, detections: Detections, iou: float = 0.5) -> dict[str, Any]:
    """AP of ``detections`` against ``gt``: ``{"AP", "precision", "recall", "tp", "fp", "num_gt", ...}``.

    ``precision`` and ``recall`` are the curves over the scored (not ignored) detections in descending
    score order; ``tp``/``fp`` are the final counts.
    """
    num_gt = int(gt.evaluated.sum())
    order = np.argsort(-detections.scores, kind="stable")
    is_tp = np.zeros(len(order), dtype=bool)
    is_fp = np.zeros(len(order), dtype=bool)
    prep = FramePreprocessor(gt)
    taken = np.zeros(len(gt), dtype=bool)

    # Per frame, the IoU of each of its detections with each of its GT rows (computed once).
    best_row = np.full(len(detections), -1, dtype=np.int64)
    best_iou = np.zeros(len(detections))
    ignored = np.zeros(len(detections), dtype=bool)
    for frame, det_idx in group_rows_by_frame(detections.frames).items():
        boxes = detections.boxes[det_idx]
        regions = prep.regions(int(frame))
        if len(regions):
            coverage = ioa_matrix(boxes, regions)
            ignored[det_idx] = (coverage >= IGNORE_REGION_COVERAGE - np.finfo(float).eps).any(axis=1)
        rows = gt.rows(int(frame))
        if len(rows):
            ious = iou_matrix(boxes, gt.boxes[rows])
            arg = np.argmax(ious, axis=1)  # first maximum, like the devkit's max()
            best_row[det_idx] = rows[arg]
            best_iou[det_idx] = ious[np.arange(len(det_idx)), arg]

    for rank, d in enumerate(order):
        if ignored[d]:
            continue
        row = best_row[d]
        if row >= 0 and best_iou[d] >= iou:
            if not gt.evaluated[row]:
                continue  # matched a "difficult" box: neither TP nor FP
            if not taken[row]:
                taken[row] = True
                is_tp[rank] = True
            else:
                is_fp[rank] = True
        else:
            is_fp[rank] = True

    scored = is_tp | is_fp
    tp_cum = np.cumsum(is_tp[scored]).astype(np.float64)
    fp_cum = np.cumsum(is_fp[scored]).astype(np.float64)
    recall = tp_cum / num_gt if num_gt else np.zeros_like(tp_cum)
    denom = tp_cum + fp_cum
    precision = np.divide(tp_cum, denom, out=np.zeros_like(tp_cum), where=denom > 0)
    ap = voc_ap(recall, precision) if num_gt else 0.0
    return {
        "AP": ap,
        "precision": precision,
        "recall": recall,
        "scores": detections.scores[order][scored],
        "tp": int(is_tp.sum()),
        "fp": int(is_fp.sum()),
        "ignored": int(len(order) - scored.sum()),
        "num_gt": num_gt,
        "num_detections": int(len(detections)),
        "iou": float(iou),
    }
