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

import math

import numpy as np

from baselines.assignment import linear_sum_assignment
from baselines.common import as_detections
from baselines.kalman import SortBoxModel
from mot_bench.data.sequence import SequenceInfo
from mot_bench.geometry import box_corners, iou_lists, iou_matrix
from mot_bench.tracker import Tracker


#: Frames with at most this many (detection, track) pairs compute IoU in plain Python (identical values).
PYTHON_PAIRS = 256


def sort_associate(iou: np.ndarray | list[list[float]], iou_threshold: float
                   ) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """``associate_detections_to_trackers`` on a (detections, tracks) IoU matrix (array or nested lists).

    Returns (matches (det, track), unmatched detections, unmatched tracks) in the reference's order:
    unmatched ones first in index order, then those of undone low-IoU pairs. Plain Python but for the
    Hungarian step (frames hold a few boxes: numpy's per-call cost would dominate).
    """
    if isinstance(iou, np.ndarray):
        n_det, n_trk = iou.shape
        rows = iou.tolist()
    else:
        rows = iou
        n_det, n_trk = len(rows), len(rows[0]) if rows else 0
    if n_trk == 0:
        return [], list(range(n_det)), []
    if n_det == 0:
        return [], [], list(range(n_trk))
    candidates = [[t for t, v in enumerate(row) if v > iou_threshold] for row in rows]
    per_track = [0] * n_trk
    for cand in candidates:
        for t in cand:
            per_track[t] += 1
    if max(map(len, candidates)) == 1 and max(per_track) == 1:
        pairs = [(d, cand[0]) for d, cand in enumerate(candidates) if cand]  # np.argwhere's row-major order
    else:
        det_idx, trk_idx = linear_sum_assignment(-np.array(rows, dtype=np.float64))
        pairs = list(zip(det_idx.tolist(), trk_idx.tolist()))
    matched_d = {d for d, _ in pairs}
    matched_t = {t for _, t in pairs}
    unmatched_d = [d for d in range(n_det) if d not in matched_d]
    unmatched_t = [t for t in range(n_trk) if t not in matched_t]
    matches = []
    for d, t in pairs:
        if rows[d][t] < iou_threshold:
            unmatched_d.append(d)
            unmatched_t.append(t)
        else:
            matches.append((d, t))
    return matches, unmatched_d, unmatched_t


def _sort_boxes(mean: np.ndarray) -> list[list[float] | None]:
    """:meth:`SortBoxModel.to_xywh` of each state in plain Python (same operations: identical values), None
    where the box is not finite (a non-positive area: numpy's NaN or inf)."""
    out: list[list[float] | None] = []
    isfinite, sqrt = math.isfinite, math.sqrt
    for cx, cy, s, r, *_ in mean.tolist():
        p = s * r
        if not p > 0.0:  # numpy: sqrt of a negative is NaN; w = 0 gives h = s / 0, inf or NaN
            out.append(None)
            continue
        w = sqrt(p)
        h = s / w
        x, y = cx - w / 2.0, cy - h / 2.0
        out.append([x, y, w, h] if isfinite(x) and isfinite(y) and isfinite(w) and isfinite(h) else None)
    return out


class SORTTracker(Tracker):
    """SORT (Bewley et al. 2016): Kalman-filter motion prediction plus Hungarian IoU matching.

    Hyper-parameters (defaults of the reference ``sort.py``):

    - ``max_age`` (1): frames a track survives without a matched detection.
    - ``min_hits`` (3): consecutive matches before a track is reported (after the first ``min_hits`` frames).
    - ``iou_threshold`` (0.3): minimum IoU of a detection and a predicted box to be matched.

    Kalman filter: state (cx, cy, area, aspect, v_cx, v_cy, v_area) with the reference's noise
    (see :class:`baselines.kalman.SortBoxModel`). Ids: 1, 2, ... per sequence in creation order (the
    reference's counter is global across sequences and wraps at 10000; ours is reset by ``reset``).

    Built to be extended (the defaults give the reference's tracks bit for bit): :meth:`prepare` (this frame's
    detections and frame, before association: compute what your similarity needs), :meth:`association_similarity`
    (the (detections, tracks) matrix assigned instead of IoU), :meth:`on_matched` and :meth:`on_started`; each live
    track has a dict of its own in :attr:`track_data` (same order as :attr:`ids`) for what a subclass keeps on it.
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
        # per track, in track order (Python lists: a few tracks per frame)
        self.ids: list[int] = []
        self.time_since_update: list[int] = []
        self.hit_streak: list[int] = []
        self.hits: list[int] = []
        self.age: list[int] = []
        self.track_data: list[dict] = []  # a subclass's own per-track values (embeddings, ...)

    # --- the steps a subclass may override ---------------------------------------------------------------

    def prepare(self, detections: np.ndarray, frame: np.ndarray | None) -> None:
        """This frame's ``(N, 5)`` detections (all of them, as the reference uses) before association. Default:
        nothing."""

    def association_similarity(self, detections: np.ndarray, predicted: list[list[float]],
                               iou: np.ndarray | list[list[float]]) -> np.ndarray | None:
        """The ``(N detections, M tracks)`` similarity the assignment maximises, given the IoU with the tracks'
        predicted boxes (``predicted``, ``x y w h``); pairs whose similarity is below ``iou_threshold`` are undone after
        it. Default: None, the IoU itself."""
        return None

    def on_matched(self, track: int, detection: int) -> None:
        """Track ``track`` (an index into :attr:`ids` and :attr:`track_data`) took detection ``detection``."""

    def on_started(self, track: int, detection: int) -> None:
        """Detection ``detection`` started track ``track`` (its :attr:`track_data` entry is an empty dict)."""

    def _keep(self, keep: list[int]) -> None:
        """Keep the tracks at these indices (ascending)."""
        if len(keep) == len(self.ids):
            return
        self.mean, self.cov = self.mean[keep], self.cov[keep]
        for name in ("ids", "time_since_update", "hit_streak", "hits", "age", "track_data"):
            values = getattr(self, name)
            setattr(self, name, [values[i] for i in keep])

    def update(self, detections: np.ndarray, frame: np.ndarray | None = None) -> np.ndarray:
        """One SORT step; returns ``(M, 5) id x y w h`` of the tracks reported this frame."""
        self.frame_count += 1
        dets = as_detections(detections)
        model = self.model
        self.prepare(dets, frame)

        if self.ids:
            self.mean, self.cov = model.predict(self.mean, self.cov)
            self.age = [a + 1 for a in self.age]
            self.hit_streak = [0 if t > 0 else k for t, k in zip(self.time_since_update, self.hit_streak)]
            self.time_since_update = [t + 1 for t in self.time_since_update]
            predicted = _sort_boxes(self.mean)
            if None in predicted:
                self._keep([i for i, b in enumerate(predicted) if b is not None])
                predicted = [b for b in predicted if b is not None]
        else:
            predicted = []

        det_rows = dets.tolist()
        if not det_rows:
            matches, unmatched_dets = [], []
        elif not predicted:
            matches, unmatched_dets = [], list(range(len(det_rows)))
        else:
            a = b = None
            if len(det_rows) * len(predicted) <= PYTHON_PAIRS:
                a, b = box_corners(det_rows), box_corners(predicted)
            if a is not None and b is not None:
                iou: np.ndarray | list[list[float]] = iou_lists(a, b)
            else:  # many pairs, or corners beyond float range: numpy's own arithmetic
                iou = iou_matrix(dets[:, :4], np.array(predicted, dtype=np.float64))
            similarity = self.association_similarity(dets, predicted, iou)
            matches, unmatched_dets, _ = sort_associate(iou if similarity is None else similarity, self.iou_threshold)

        if matches:
            d_idx = [d for d, _ in matches]
            t_idx = [t for _, t in matches]
            self.mean[t_idx], self.cov[t_idx] = model.update_z(self.mean[t_idx], self.cov[t_idx],
                                                               model.z_rows([det_rows[d] for d in d_idx]))
            tsu, hits, streak = self.time_since_update, self.hits, self.hit_streak
            for t in t_idx:
                tsu[t] = 0
                hits[t] += 1
                streak[t] += 1
            for d, t in matches:
                self.on_matched(t, d)

        if unmatched_dets:
            mean, cov = model.initiate(dets[unmatched_dets, :4])
            n = len(unmatched_dets)
            self.mean = np.concatenate([self.mean, mean])
            self.cov = np.concatenate([self.cov, cov])
            self.ids.extend(range(self._next_id, self._next_id + n))
            self._next_id += n
            for values in (self.time_since_update, self.hit_streak, self.hits, self.age):
                values.extend([0] * n)
            first = len(self.track_data)
            self.track_data.extend({} for _ in range(n))
            for k, d in enumerate(unmatched_dets):
                self.on_started(first + k, d)

        rows = []
        early = self.frame_count <= self.min_hits
        for tid, t, k, box in zip(self.ids, self.time_since_update, self.hit_streak, _sort_boxes(self.mean)):
            if t < 1 and (k >= self.min_hits or early) and box is not None and box[2] > 0 and box[3] > 0:
                rows.append([float(tid), *box])
        out = np.array(rows, dtype=np.float64) if rows else np.zeros((0, 5))
        self._keep([i for i, t in enumerate(self.time_since_update) if t <= self.max_age])
        return out
