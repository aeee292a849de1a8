"""Detection scores: AP@0.5 with the project's VOC AP (:mod:`mot_bench.metrics.ap`), AP by person height and by
visibility, and Precision / Recall over all the detector's boxes (the last point of the PR curve, as the
MOTChallenge detection evaluation reports Rcll / Prcn).

AP by height (bins < 32, 32-64, > 64 px, the issue's "small / medium / large" for 20-75 px drone pedestrians):
GT rows of the other bins become "difficult" (a detection matching one is neither TP nor FP, as the VOC devkit
treats difficult boxes), and a detection whose own height is outside the bin is dropped unless it overlaps an
in-bin GT box at IoU >= 0.5 -- COCO's area ranges (Lin et al. 2014) applied to height. AP by visibility (bins
< 0.5 "occluded", >= 0.5 "visible" of the GT visibility; only for data that has it): other-bin GT rows are
difficult; detections cannot be binned (a box does not know how occluded its person is), so a detection that
matches no GT box is a false positive in both bins.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from mot_bench.data.sequence import Dataset, Detections, GroundTruth
from mot_bench.geometry import iou_matrix
from mot_bench.metrics.ap import detection_ap

HEIGHT_BINS = ("AP_small", "AP_medium", "AP_large")  # h < 32, 32 <= h <= 64, h > 64 px
VISIBILITY_BINS = {"AP_occluded": (0.0, 0.5), "AP_visible": (0.5, np.inf)}


def concat_sequences(parts: list[tuple[GroundTruth, Detections]]) -> tuple[GroundTruth, Detections]:
    """Many sequences as one: frame numbers offset so frames of different sequences never meet."""
    gts, dets, offset = [], [], 0
    for gt, det in parts:
        last = max(int(gt.frames.max()) if len(gt) else 0, int(det.frames.max()) if len(det) else 0)
        gts.append(GroundTruth(gt.frames + offset, gt.ids, gt.boxes, gt.visibility, gt.evaluated, gt.distractor,
                               gt.classes, _shift_regions(gt.ignore_regions, offset)))
        dets.append(Detections(det.frames + offset, det.boxes, det.scores))
        offset += last + 1
    gt = GroundTruth(np.concatenate([g.frames for g in gts]), np.concatenate([g.ids for g in gts]),
                     np.concatenate([g.boxes for g in gts]).reshape(-1, 4),
                     np.concatenate([g.visibility for g in gts]), np.concatenate([g.evaluated for g in gts]),
                     np.concatenate([g.distractor for g in gts]), np.concatenate([g.classes for g in gts]),
                     np.concatenate([g.ignore_regions for g in gts]).reshape(-1, 5))
    det = Detections(np.concatenate([d.frames for d in dets]), np.concatenate([d.boxes for d in dets]).reshape(-1, 4),
                     np.concatenate([d.scores for d in dets]))
    return gt, det


def _shift_regions(regions: np.ndarray, offset: int) -> np.ndarray:
    out = regions.copy()
    out[:, 0] += offset
    return out


def height_bin(heights: np.ndarray, key: str) -> np.ndarray:
    """Mask of ``heights`` in bin ``key``: small < 32 px, medium 32-64 px (both ends included), large > 64 px."""
    if key == "AP_small":
        return heights < 32.0
    if key == "AP_medium":
        return (heights >= 32.0) & (heights <= 64.0)
    return heights > 64.0


def _with_evaluated(gt: GroundTruth, evaluated: np.ndarray) -> GroundTruth:
    return GroundTruth(gt.frames, gt.ids, gt.boxes, gt.visibility, evaluated, gt.distractor, gt.classes,
                       gt.ignore_regions)


def _matches_any(det: Detections, gt: GroundTruth, rows: np.ndarray, iou: float) -> np.ndarray:
    """Per detection: does it overlap one of GT ``rows`` (a mask) of its frame at IoU >= ``iou``?"""
    out = np.zeros(len(det), dtype=bool)
    from mot_bench.data.sequence import group_rows_by_frame

    for frame, idx in group_rows_by_frame(det.frames).items():
        g = gt.rows(frame)
        g = g[rows[g]]
        if len(g):
            out[idx] = (iou_matrix(det.boxes[idx], gt.boxes[g]) >= iou).any(axis=1)
    return out


def detection_scores(gt: GroundTruth, det: Detections, iou: float = 0.5) -> dict[str, Any]:
    """AP, AP by height and visibility, Precision, Recall and the PR curve of ``det`` against ``gt``."""
    full = detection_ap(gt, det, iou)
    out: dict[str, Any] = {
        "AP": full["AP"],
        "Precision": float(full["precision"][-1]) if len(full["precision"]) else 0.0,
        "Recall": float(full["recall"][-1]) if len(full["recall"]) else 0.0,
        "num_gt": full["num_gt"], "num_detections": full["num_detections"], "tp": full["tp"], "fp": full["fp"],
        "curve": {"precision": full["precision"], "recall": full["recall"]},
    }
    for key in HEIGHT_BINS:
        in_bin = height_bin(gt.boxes[:, 3], key)
        sub_gt = _with_evaluated(gt, gt.evaluated & in_bin)
        keep = height_bin(det.boxes[:, 3], key) | _matches_any(det, gt, gt.evaluated & in_bin, iou)
        res = detection_ap(sub_gt, Detections(det.frames[keep], det.boxes[keep], det.scores[keep]), iou)
        out[key] = res["AP"] if res["num_gt"] else None
        out[f"num_gt_{key[3:]}"] = res["num_gt"]
    has_visibility = bool(len(gt)) and not np.all(gt.visibility == 1.0)
    for key, (lo, hi) in VISIBILITY_BINS.items():
        if not has_visibility:
            out[key] = None
            continue
        in_bin = (gt.visibility >= lo) & (gt.visibility < hi)
        res = detection_ap(_with_evaluated(gt, gt.evaluated & in_bin), det, iou)
        out[key] = res["AP"] if res["num_gt"] else None
    return out


def frames_ap(dataset: Dataset, frames: Mapping[str, list[int]], predictor: Any,
              images: Mapping[str, list[np.ndarray]] | None = None, batch: int = 4,
              scales: Mapping[str, float] | None = None) -> dict[str, Any]:
    """AP@0.5 (and Precision / Recall) of ``predictor`` on the given frames of each sequence; GT of other frames
    is left out. ``images`` (same layout as ``frames``) saves re-rendering; ``scales[name]``, where given, is the
    factor those images were scaled by (the predictor's boxes are divided by it, back to the GT's pixels), so they
    may be kept at a model's working size rather than at the frames' own."""
    parts = []
    for name, fr in frames.items():
        seq = dataset[name]
        assert seq.gt is not None
        rows, boxes, scores = [], [], []
        for start in range(0, len(fr), batch):
            chunk = fr[start:start + batch]
            imgs = images[name][start:start + batch] if images else [seq.frame(f) for f in chunk]
            scale = scales.get(name, 1.0) if scales else 1.0
            for f, d in zip(chunk, predictor(imgs)):
                rows.append(np.full(len(d), f))
                boxes.append(d[:, :4] / scale if scale != 1.0 else d[:, :4])
                scores.append(d[:, 4])
        det = Detections(np.concatenate(rows) if rows else np.zeros(0), np.concatenate(boxes) if boxes else
                         np.zeros((0, 4)), np.concatenate(scores) if scores else np.zeros(0))
        parts.append((seq.gt.select(np.isin(seq.gt.frames, fr)), det))
    gt, det = concat_sequences(parts)
    full = detection_ap(gt, det)
    return {"AP": full["AP"], "Precision": float(full["precision"][-1]) if len(full["precision"]) else 0.0,
            "Recall": float(full["recall"][-1]) if len(full["recall"]) else 0.0}
