"""SORT (Bewley, Ge, Ott, Ramos, Upcroft, ICIP 2016), following the steps of abewley/sort's ``sort.py``.

Per frame: every track's Kalman filter predicts (tracks whose prediction is not finite are dropped); IoU
between detections and predicted boxes; when every detection and every track has at most one candidate
above ``iou_threshold`` those pairs are the matches, else the assignment maximising total IoU (Hungarian)
is taken and pairs below ``iou_threshold`` are undone; matched tracks are corrected with their detection;
every unmatched detection starts a track; a track is reported (its filtered box) when it was matched this
frame and has ``min_hits`` consecutive matches, or while the sequence is in its first ``min_hits`` frames;
tracks unmatched for more than ``max_age`` frames are deleted. Detections are used whatever their score,
as in the reference demo.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from baselines.common import as_detections, valid_box_mask
from baselines.kalman import SortBoxModel
from mot_bench.data.sequence import SequenceInfo
from mot_bench.geometry import iou_matrix
from mot_bench.tracker import Tracker


def sort_associate(iou: np.ndarray, iou_threshold: float) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """``associate_detections_to_trackers`` on a (detections, tracks) IoU matrix.

    Returns (matches (det, track), unmatched detections, unmatched tracks) in the reference's order:
    unmatched ones first in index order, then those of undone low-IoU pairs.
    """
    n_det, n_trk = iou.shape
    if n_trk == 0:
        return [], list(range(n_det)), []
    if n_det == 0:
        return [], [], list(range(n_trk))
    above = iou > iou_threshold
    if above.sum(axis=1).max() == 1 and above.sum(axis=0).max() == 1:
        pairs = np.argwhere(above)
    else:
        rows, cols = linear_sum_assignment(-iou)
        pairs = np.column_stack([rows, cols])
    matched_d, matched_t = set(pairs[:, 0].tolist()), set(pairs[:, 1].tolist())
    unmatched_d = [d for d in range(n_det) if d not in matched_d]
    unmatched_t = [t for t in range(n_trk) if t not in matched_t]
    matches = []
    for d, t in pairs.tolist():
        if iou[d, t] < iou_threshold:
            unmatched_d.append(d)
            unmatched_t.append(t)
        else:
            matches.append((d, t))
    return matches, unmatched_d, unmatched_t


class SORTTracker(Tracker):
    """SORT (Bewley et al. 2016): Kalman-filter motion prediction plus Hungarian IoU matching.

    Hyper-parameters (defaults of the reference ``sort.py``):

    - ``max_age`` (1): frames a track survives without a matched detection.
    - ``min_hits`` (3): consecutive matches before a track is reported (after the first ``min_hits`` frames).
    - ``iou_threshold`` (0.3): minimum IoU of a detection and a predicted box to be matched.

    Kalman filter: state (cx, cy, area, aspect, v_cx, v_cy, v_area) with the reference's noise
    (see :class:`baselines.kalman.SortBoxModel`). Ids: 1, 2, ... per sequence in creation order (the
    reference's counter is global across sequences and wraps at 10000; ours is reset by ``reset``).
    """

    def __init__(self, max_age: int = 1, min_hits: int = 3, iou_threshold: float = 0.3) -> None:
        if max_age < 0 or min_hits < 0:
            raise ValueError("max_age and min_hits must be >= 0")
        self.max_age = int(max_age)
        self.min_hits = int(min_hits)
        self.iou_threshold = float(iou_threshold)
        self.model = SortBoxModel()
        self.reset(None)

    def reset(self, info: SequenceInfo | None) -> None:
        """Forget all tracks; ids restart at 1."""
        self.frame_count = 0
        self._next_id = 1
        self.mean = np.zeros((0, 7))
        self.cov = np.zeros((0, 7, 7))
        self.ids = np.zeros(0, dtype=np.int64)
        self.time_since_update = np.zeros(0, dtype=np.int64)
        self.hit_streak = np.zeros(0, dtype=np.int64)
        self.hits = np.zeros(0, dtype=np.int64)
        self.age = np.zeros(0, dtype=np.int64)

    def _keep(self, mask: np.ndarray) -> None:
        for name in ("mean", "cov", "ids", "time_since_update", "hit_streak", "hits", "age"):
            setattr(self, name, getattr(self, name)[mask])

    def update(self, detections: np.ndarray, frame: np.ndarray | None = None) -> np.ndarray:
        """One SORT step; returns ``(M, 5) id x y w h`` of the tracks reported this frame."""
        self.frame_count += 1
        dets = as_detections(detections)
        model = self.model

        if len(self.ids):
            self.mean, self.cov = model.predict(self.mean, self.cov)
            self.age += 1
            self.hit_streak[self.time_since_update > 0] = 0
            self.time_since_update += 1
            predicted = model.to_xywh(self.mean)
            finite = np.isfinite(predicted).all(axis=1)
            if not finite.all():
                self._keep(finite)
                predicted = predicted[finite]
        else:
            predicted = np.zeros((0, 4))

        iou = iou_matrix(dets[:, :4], predicted)
        matches, unmatched_dets, _ = sort_associate(iou, self.iou_threshold)

        if matches:
            d_idx = np.array([d for d, _ in matches])
            t_idx = np.array([t for _, t in matches])
            self.mean[t_idx], self.cov[t_idx] = model.update(self.mean[t_idx], self.cov[t_idx], dets[d_idx, :4])
            self.time_since_update[t_idx] = 0
            self.hits[t_idx] += 1
            self.hit_streak[t_idx] += 1

        if unmatched_dets:
            new = np.array(unmatched_dets)
            mean, cov = model.initiate(dets[new, :4])
            n = len(new)
            self.mean = np.concatenate([self.mean, mean])
            self.cov = np.concatenate([self.cov, cov])
            self.ids = np.concatenate([self.ids, np.arange(self._next_id, self._next_id + n)])
            self._next_id += n
            zeros = np.zeros(n, dtype=np.int64)
            self.time_since_update = np.concatenate([self.time_since_update, zeros])
            self.hit_streak = np.concatenate([self.hit_streak, zeros])
            self.hits = np.concatenate([self.hits, zeros])
            self.age = np.concatenate([self.age, zeros])

        boxes = model.to_xywh(self.mean)
        report = (self.time_since_update < 1) & (
            (self.hit_streak >= self.min_hits) | (self.frame_count <= self.min_hits))
        report &= valid_box_mask(boxes)
        out = np.column_stack([self.ids[report].astype(np.float64), boxes[report]])
        self._keep(self.time_since_update <= self.max_age)
        return out
