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
        element, so the values are bit for bit those of the per-frame call), and the rules are applied to the
        whole sequence at once (:meth:`_kept_tracks`), frame by frame only where a distractor has a conflict to
        resolve or a frame has ignore regions."""
        gt = self.gt
        frames = frames_to_score(gt, tracks)
        g_order = np.argsort(gt.frames, kind="stable")  # rows by frame, file order within a frame
        t_order = np.lexsort((tracks.ids, tracks.frames))  # rows by frame, then id
        g_frames, t_frames = gt.frames[g_order], tracks.frames[t_order]
        g_lo, g_hi = np.searchsorted(g_frames, frames, "left"), np.searchsorted(g_frames, frames, "right")
        t_lo, t_hi = np.searchsorted(t_frames, frames, "left"), np.searchsorted(t_frames, frames, "right")
        n_gt, n_tr = g_hi - g_lo, t_hi - t_lo
        sizes = n_gt * n_tr
        starts = np.cumsum(sizes) - sizes
        # the pairs, row-major per frame: each sorted GT row once per tracker row of its frame (g_pos), and those
        # tracker rows in order (t_pos); frame_of: the index of the pair's frame in ``frames``
        row_frame = np.searchsorted(frames, g_frames)
        per_row = n_tr[row_frame]
        g_pos = np.repeat(np.arange(len(g_order)), per_row)
        frame_of = row_frame[g_pos]
        row_start = np.cumsum(per_row) - per_row  # the first pair of each GT row
        t_pos = np.arange(int(sizes.sum())) - np.repeat(row_start - t_lo[row_frame], per_row)
        g_boxes, t_boxes = gt.boxes[g_order], tracks.boxes[t_order]
        ious = iou_pairs(g_boxes, t_boxes, g_pos, t_pos)
        g_ids, t_ids = gt.ids[g_order], tracks.ids[t_order]
        frame_list = frames.tolist()
        if self._plain:  # nothing to remove or drop: every frame is a view of the sorted rows
            bounds = zip(frame_list, g_lo.tolist(), g_hi.tolist(), t_lo.tolist(), t_hi.tolist(), starts.tolist(),
                         sizes.tolist())
            return [PreparedFrame(frame=f, gt_ids=g_ids[a:b], gt_boxes=g_boxes[a:b], track_ids=t_ids[c:d],
                                  track_boxes=t_boxes[c:d], iou=ious[p:p + n].reshape(b - a, d - c), removed=0)
                    for f, a, b, c, d, p, n in bounds]
        keep = self._kept_tracks(frames, g_order, g_lo, g_hi, t_lo, t_hi, t_boxes, ious, starts, sizes, g_pos,
                                 t_pos, frame_of)
        evaluated = gt.evaluated[g_order]
        pair_kept = evaluated[g_pos] & keep[t_pos]
        kept_ious = ious[pair_kept]
        g_eval, t_kept = np.flatnonzero(evaluated), np.flatnonzero(keep)
        e_lo, e_hi = np.searchsorted(g_eval, g_lo), np.searchsorted(g_eval, g_hi)  # evaluated rows of each frame
        k_lo, k_hi = np.searchsorted(t_kept, t_lo), np.searchsorted(t_kept, t_hi)  # kept tracker rows
        n_eval, n_kept = e_hi - e_lo, k_hi - k_lo
        kept_sizes = n_eval * n_kept
        kept_starts = np.cumsum(kept_sizes) - kept_sizes
        eg_ids, eg_boxes = g_ids[g_eval], g_boxes[g_eval]
        kt_ids, kt_boxes = t_ids[t_kept], t_boxes[t_kept]
        bounds = zip(frame_list, e_lo.tolist(), e_hi.tolist(), k_lo.tolist(), k_hi.tolist(), kept_starts.tolist(),
                     kept_sizes.tolist(), (n_tr - n_kept).tolist())
        return [PreparedFrame(frame=f, gt_ids=eg_ids[a:b], gt_boxes=eg_boxes[a:b], track_ids=kt_ids[c:d],
                              track_boxes=kt_boxes[c:d], iou=kept_ious[p:p + n].reshape(b - a, d - c), removed=r)
                for f, a, b, c, d, p, n, r in bounds]

    def _kept_tracks(self, frames: np.ndarray, g_order: np.ndarray, g_lo: np.ndarray, g_hi: np.ndarray,
                     t_lo: np.ndarray, t_hi: np.ndarray, t_boxes: np.ndarray, ious: np.ndarray, starts: np.ndarray,
                     sizes: np.ndarray, g_pos: np.ndarray, t_pos: np.ndarray, frame_of: np.ndarray) -> np.ndarray:
        """Which tracker rows (in the sorted order of :meth:`sequence`) the distractor and ignore-region rules keep.

        Distractors, in the frames where no GT row and no tracker box has two candidate pairs (IoU >= 0.5 - eps):
        the Hungarian step would match exactly the candidate pairs (each pair's score is > eps, and taking all of
        them is the only optimum), so a box is removed when its one candidate is a distractor row. The other frames
        with a distractor are solved one by one, as :meth:`_prepare` does."""
        gt = self.gt
        keep = np.ones(len(t_boxes), dtype=bool)
        distractor = gt.distractor[g_order]
        if distractor.any() and len(ious):
            candidate = ious >= DISTRACTOR_IOU - _EPS
            per_row = np.bincount(g_pos[candidate], minlength=len(g_order))
            per_box = np.bincount(t_pos[candidate], minlength=len(t_boxes))
            conflict = np.zeros(len(frames), dtype=bool)
            conflict[frame_of[candidate & ((per_row[g_pos] > 1) | (per_box[t_pos] > 1))]] = True
            keep[t_pos[candidate & distractor[g_pos] & ~conflict[frame_of]]] = False
            running = np.concatenate([[0], np.cumsum(distractor)])
            has_distractor = running[g_hi] > running[g_lo]
            for k in np.flatnonzero(conflict & has_distractor).tolist():
                a, b, c, d = int(g_lo[k]), int(g_hi[k]), int(t_lo[k]), int(t_hi[k])
                all_iou = ious[starts[k]:starts[k] + sizes[k]].reshape(b - a, d - c)
                scores = np.where(all_iou < DISTRACTOR_IOU - _EPS, 0.0, all_iou)
                r, col = linear_sum_assignment(-scores)
                matched = scores[r, col] > _EPS
                r, col = r[matched], col[matched]
                keep[c + col[distractor[a:b][r]]] = False
        if self._region_rows:
            for k, frame in enumerate(frames.tolist()):
                regions = self.regions(frame)
                c, d = int(t_lo[k]), int(t_hi[k])
                if len(regions) and d > c:
                    covered = (ioa_matrix(t_boxes[c:d], regions) >= IGNORE_REGION_COVERAGE - _EPS).any(axis=1)
                    keep[c:d] &= ~covered
        return keep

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
