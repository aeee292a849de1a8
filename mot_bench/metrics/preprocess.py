"""Per-frame preprocessing shared by every tracking metric (CLEAR, identity, HOTA) and both scoring paths.

The rules follow TrackEval's MOTChallenge preprocessing (``MotChallenge2DBox.get_preprocessed_seq_data``),
generalised to the roles a :class:`~mot_bench.data.sequence.GroundTruth` row can have:

1. Distractors: when the frame has a ``distractor`` GT row and tracker boxes, the tracker boxes are matched
   to *all* GT rows of the frame (evaluated, distractor and ignored alike, as TrackEval matches against every
   GT box regardless of class) by the Hungarian algorithm on IoU, pairs with IoU below ``0.5 - eps`` being
   forbidden. Tracker boxes matched to a distractor row are removed.
2. Ignore regions (VisDrone): remaining tracker boxes with half or more of their area inside one ignore
   region of the frame (intersection over the box's area >= 0.5) are removed.
3. GT rows that are not ``evaluated`` are dropped; what is left is scored.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mot_bench.data.sequence import GroundTruth, Tracks, group_rows_by_frame
from mot_bench.geometry import ioa_matrix, iou_matrix, iou_pairs
from mot_bench.lsap import linear_sum_assignment

DISTRACTOR_IOU = 0.5  # TrackEval: matching_scores < 0.5 - eps are zeroed before the assignment
IGNORE_REGION_COVERAGE = 0.5  # VisDrone: dropped when half or more of the box lies in an ignored region
_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class PreparedFrame:
    """One frame after preprocessing: the evaluated GT, the kept tracker boxes and their IoU matrix."""

    frame: int
    gt_ids: np.ndarray  # (N,) int64, evaluated GT rows only
    gt_boxes: np.ndarray  # (N, 4)
    track_ids: np.ndarray  # (M,) int64, tracker boxes kept
    track_boxes: np.ndarray  # (M, 4)
    iou: np.ndarray  # (N, M)
    removed: int  # tracker boxes removed by the distractor and ignore-region rules


def frames_to_score(gt: GroundTruth, tracks: Tracks) -> np.ndarray:
    """Every frame that has a GT row or a tracker row, ascending."""
    return np.union1d(np.unique(gt.frames), np.unique(tracks.frames)).astype(np.int64)


class FramePreprocessor:
    """Applies the rules above to one sequence's GT, frame by frame (ignore regions indexed once)."""

    def __init__(self, gt: GroundTruth) -> None:
        self.gt = gt
        regions = gt.ignore_regions
        self._regions = regions
        self._region_rows = group_rows_by_frame(regions[:, 0].astype(np.int64)) if len(regions) else {}
        self._plain = bool(gt.evaluated.all() and not gt.distractor.any() and not len(regions))

    def regions(self, frame: int) -> np.ndarray:
        """The (K, 4) ignore-region boxes of ``frame``."""
        rows = self._region_rows.get(int(frame))
        if rows is None:
            return np.zeros((0, 4), dtype=np.float64)
        return self._regions[rows, 1:5]

    def __call__(self, frame: int, track_ids: np.ndarray, track_boxes: np.ndarray) -> PreparedFrame:
        rows = self.gt.rows(frame)
        ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
        boxes = np.asarray(track_boxes, dtype=np.float64).reshape(-1, 4)
        gt_boxes = self.gt.boxes[rows]
        return self._prepare(int(frame), rows, gt_boxes, ids, boxes, iou_matrix(gt_boxes, boxes))

    def sequence(self, tracks: Tracks) -> list[PreparedFrame]:
        """Every frame of GT ∪ ``tracks`` (:func:`frames_to_score`), each as ``self(frame, ids, boxes)`` gives it
        with the frame's tracker rows in id order (the scorer's order). The IoU of every frame's (GT, track) pairs
        is computed in one vectorised call (:func:`~mot_bench.geometry.iou_pairs`: the same arithmetic, element by
        element, so the values are bit for bit those of the per-frame call)."""
        gt = self.gt
        frames = frames_to_score(gt, tracks)
        g_order = np.argsort(gt.frames, kind="stable")  # rows by frame, file order within a frame
        t_order = np.lexsort((tracks.ids, tracks.frames))  # rows by frame, then id
        g_frames, t_frames = gt.frames[g_order], tracks.frames[t_order]
        g_lo, g_hi = np.searchsorted(g_frames, frames, "left"), np.searchsorted(g_frames, frames, "right")
        t_lo, t_hi = np.searchsorted(t_frames, frames, "left"), np.searchsorted(t_frames, frames, "right")
        n_gt, n_tr = g_hi - g_lo, t_hi - t_lo
        sizes = n_gt * n_tr
        # pair p of frame k: GT row g_lo[k] + p // n_tr[k], track row t_lo[k] + p % n_tr[k] (row-major per frame)
        starts = np.cumsum(sizes) - sizes
        frame_of = np.repeat(np.arange(len(frames)), sizes)
        local = np.arange(int(sizes.sum())) - starts[frame_of]
        cols = n_tr[frame_of]
        g_pos = g_lo[frame_of] + local // np.maximum(cols, 1)
        t_pos = t_lo[frame_of] + local % np.maximum(cols, 1)
        ious = iou_pairs(gt.boxes[g_order[g_pos]], tracks.boxes[t_order[t_pos]])
        t_ids, t_boxes = tracks.ids[t_order], tracks.boxes[t_order]
        out = []
        for k, frame in enumerate(frames.tolist()):
            rows = g_order[g_lo[k]:g_hi[k]]
            iou = ious[starts[k]:starts[k] + sizes[k]].reshape(n_gt[k], n_tr[k])
            out.append(self._prepare(frame, rows, gt.boxes[rows], t_ids[t_lo[k]:t_hi[k]], t_boxes[t_lo[k]:t_hi[k]],
                                     iou))
        return out

    def _prepare(self, frame: int, rows: np.ndarray, gt_boxes: np.ndarray, ids: np.ndarray, boxes: np.ndarray,
                 all_iou: np.ndarray) -> PreparedFrame:
        """The rules above applied to one frame: GT ``rows``, tracker ``ids``/``boxes`` and their IoU."""
        gt = self.gt
        if self._plain:  # every row evaluated, no distractor, no ignore region: nothing to remove or drop
            return PreparedFrame(frame=frame, gt_ids=gt.ids[rows], gt_boxes=gt_boxes, track_ids=ids,
                                 track_boxes=boxes, iou=all_iou, removed=0)
        keep = np.ones(len(ids), dtype=bool)

        distractor = gt.distractor[rows]
        if distractor.any() and len(ids):
            scores = np.where(all_iou < DISTRACTOR_IOU - _EPS, 0.0, all_iou)
            r, c = linear_sum_assignment(-scores)
            matched = scores[r, c] > _EPS
            r, c = r[matched], c[matched]
            keep[c[distractor[r]]] = False

        regions = self.regions(frame)
        if len(regions) and keep.any():
            covered = (ioa_matrix(boxes, regions) >= IGNORE_REGION_COVERAGE - _EPS).any(axis=1)
            keep &= ~covered

        evaluated = gt.evaluated[rows]
        return PreparedFrame(
            frame=int(frame),
            gt_ids=gt.ids[rows][evaluated],
            gt_boxes=gt_boxes[evaluated],
            track_ids=ids[keep],
            track_boxes=boxes[keep],
            iou=all_iou[evaluated][:, keep],
            removed=int((~keep).sum()),
        )
