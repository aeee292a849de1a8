"""The IOU tracker (Bochinski, Eiselein, Sikora, AVSS 2017), with output identical to the reference.

Reference: ``track_iou`` in ``iou_tracker.py`` of the public iou-tracker repository. Per frame it drops
detections scored below ``sigma_l``; then, for each active track in order (tracks kept from the previous
frame first, in their order, then the tracks started there), it takes the remaining detection with the
highest IoU to the track's last box (ties: the first in detection order, as Python's ``max`` does) and
extends the track when that IoU is at least ``sigma_iou``, removing the detection; otherwise the track ends
and is kept only if its best score is at least ``sigma_h`` and it has at least ``t_min`` boxes. Leftover
detections start new tracks, in detection order. At the end of the sequence the same test is applied to
the tracks still active. Tracks have no gaps.

Online form: every frame reports the current box of each active track; when a track ends and fails the
test, revisions (keep=0) delete all its earlier boxes, so the stored result is exactly the reference's set
of tracks. Ids are given when a track starts (1, 2, ... per sequence), so the ids of kept tracks can have
gaps; the reference numbers tracks in the order they finish, which an online tracker cannot know.

Speed: every active track's last box is one of the previous frame's detections (no motion model, no
gaps), so one :func:`~mot_bench.geometry.iou_matrix` call between consecutive frames' detections gives
every IoU the frame needs; the greedy sequential pick is then plain Python over that matrix's rows.
"""
from __future__ import annotations

import numpy as np

from baselines.common import as_detections, revision_rows
from mot_bench.data.sequence import SequenceInfo
from mot_bench.geometry import iou_matrix
from mot_bench.tracker import Tracker, TrackUpdate


class _Track:
    """One IOU track: id, first frame, best score, and its detection's row index in each frame."""

    __slots__ = ("tid", "start", "max_score", "rows")

    def __init__(self, tid: int, start: int, score: float, row: int) -> None:
        self.tid = tid
        self.start = start
        self.max_score = score
        self.rows = [row]


class IOUTracker(Tracker):
    """IOU tracker (Bochinski et al. 2017): greedy IoU overlap, no motion, no appearance; exact reference output.

    Hyper-parameters (defaults are those of the reference ``demo.py``):

    - ``sigma_l`` (0.0): detections scored below this are ignored.
    - ``sigma_h`` (0.5): a finished track is kept only if one of its detections scores at least this.
    - ``sigma_iou`` (0.5): minimum IoU between a track's last box and the detection that extends it.
    - ``t_min`` (2): a finished track is kept only if it has at least this many boxes (frames).

    The reference repository's tuned MOT17 values, for comparison: DPM -0.5/0.5/0.4/4,
    FRCNN 0.0/0.9/0.3/3, SDP 0.4/0.5/0.2/2 (sigma_l/sigma_h/sigma_iou/t_min).
    """

    def __init__(self, sigma_l: float = 0.0, sigma_h: float = 0.5, sigma_iou: float = 0.5, t_min: float = 2) -> None:
        self.sigma_l = float(sigma_l)
        self.sigma_h = float(sigma_h)
        self.sigma_iou = float(sigma_iou)
        self.t_min = float(t_min)
        self.reset(None)

    def reset(self, info: SequenceInfo | None) -> None:
        """Forget all tracks; the next ``update`` is frame 1 of a new sequence."""
        self._frame = 0
        self._next_id = 1
        self._active: list[_Track] = []  # in the reference's order; active[i] holds detection prev_rows[i]
        self._prev_rows: list[int] = []
        self._prev_boxes = np.zeros((0, 4), dtype=np.float64)
        self._history: list[np.ndarray] = []  # kept detections of every frame (to write deletion rows)

    def _passes(self, track: _Track) -> bool:
        return track.max_score >= self.sigma_h and len(track.rows) >= self.t_min

    def _delete(self, track: _Track) -> np.ndarray:
        """Revision rows removing every box of ``track``."""
        frames = np.arange(track.start, track.start + len(track.rows))
        boxes = np.array([self._history[f - 1][r, :4] for f, r in zip(frames, track.rows)])
        return revision_rows(frames, track.tid, boxes, keep=0)

    @staticmethod
    def _greedy(iou: np.ndarray, sigma_iou: float) -> tuple[list[int], list[bool]]:
        """The reference's rule: each track in order takes the best detection still free, if IoU >= sigma_iou.

        A track's first maximum over *all* detections is also its first maximum over the free ones unless an
        earlier track took it, so the row scan (the reference's ``max``) is needed only on such conflicts.
        """
        rows = iou.tolist()
        best = iou.argmax(axis=1).tolist()  # first maximum in detection order, as the reference's max()
        free = [True] * iou.shape[1]
        choice, good = [], []
        for row, j in zip(rows, best):
            if not free[j]:
                remaining = [k for k, f in enumerate(free) if f]
                if not remaining:
                    choice.append(-1)
                    good.append(False)
                    continue
                j = max(remaining, key=row.__getitem__)
            ok = row[j] >= sigma_iou
            if ok:
                free[j] = False
            choice.append(j)
            good.append(ok)
        return choice, good

    def update(self, detections: np.ndarray, frame: np.ndarray | None = None) -> np.ndarray | TrackUpdate:
        """Extend, end and start tracks for one frame; returns ``(M, 5) id x y w h`` of the active tracks."""
        self._frame += 1
        dets = as_detections(detections)
        scores = dets[:, 4].tolist()
        sigma_l = self.sigma_l
        if scores and min(scores) < sigma_l:
            keep = [j for j, s in enumerate(scores) if s >= sigma_l]
            dets = dets[keep]
            scores = [scores[j] for j in keep]
        self._history.append(dets)
        n = len(scores)
        boxes = dets[:, :4]

        active, prev_rows = self._active, self._prev_rows
        ids = [0] * n
        kept: list[_Track] = []
        kept_rows: list[int] = []
        deletions: list[np.ndarray] = []
        sigma_iou = self.sigma_iou
        taken = [False] * n
        if active and n:
            iou = iou_matrix(self._prev_boxes, boxes)[prev_rows]  # row i: track active[i]
            choice, good = self._greedy(iou, sigma_iou)
            for track, j, ok in zip(active, choice, good):
                if ok:
                    track.rows.append(j)
                    if scores[j] > track.max_score:
                        track.max_score = scores[j]
                    taken[j] = True
                    ids[j] = track.tid
                    kept.append(track)
                    kept_rows.append(j)
                elif not self._passes(track):
                    deletions.append(self._delete(track))
        else:
            deletions = [self._delete(t) for t in active if not self._passes(t)]
        remaining = [j for j in range(n) if not taken[j]]
        for j in remaining:
            track = _Track(self._next_id, self._frame, scores[j], j)
            self._next_id += 1
            ids[j] = track.tid
            kept.append(track)
            kept_rows.append(j)
        self._active, self._prev_rows, self._prev_boxes = kept, kept_rows, boxes

        out = np.empty((n, 5), dtype=np.float64)
        out[:, 0] = ids
        out[:, 1:] = boxes
        if deletions:
            return TrackUpdate(tracks=out, revisions=np.concatenate(deletions))
        return out

    def finish(self) -> TrackUpdate | None:
        """End of sequence: delete the still-active tracks that fail the sigma_h / t_min test."""
        deletions = [self._delete(t) for t in self._active if not self._passes(t)]
        self._active, self._prev_rows = [], []
        if not deletions:
            return None
        return TrackUpdate(revisions=np.concatenate(deletions))
