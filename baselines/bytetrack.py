"""ByteTrack (Zhang et al., ECCV 2022), following the steps of ``BYTETracker.update`` in ifzhang/ByteTrack.

Per frame: detections scored above ``track_thresh`` are "high", those in (``low_thresh``, ``track_thresh``)
"low". Tracked (confirmed) and lost tracks are predicted with the Kalman filter (a lost track's height
velocity is zeroed first) and matched to the high detections on 1 - IoU (times the detection score when
``fuse_score``), at most ``match_thresh``; a matched lost track is re-activated with its old id. Tracked
tracks left over are matched to the low detections (1 - IoU at most 0.5); those still left become lost.
Unconfirmed tracks (started last frame, not yet matched) are matched to the remaining high detections
(cost at most 0.7) or removed. Remaining high detections scored at least ``det_thresh`` (``track_thresh +
0.1``) start unconfirmed tracks (confirmed at once on frame 1). Lost tracks older than
``max_time_lost = int(fps / 30 * track_buffer)`` frames are removed. Finally tracked and lost tracks
that overlap (1 - IoU < 0.15) are de-duplicated, the younger one dropped. Reported: confirmed tracks
matched this frame, with their Kalman-filtered boxes.

The reference's list bookkeeping is kept as it is, including two quirks: a lost track marked removed
still takes part in the next frame's first association (it is dropped from the lost list one frame
later), and a track once removed is dropped at once if it is ever lost again.
"""
from __future__ import annotations

import numpy as np

from baselines.assignment import assign_with_cost_limit
from baselines.common import as_detections, valid_box_mask
from baselines.kalman import ByteTrackBoxModel
from mot_bench.data.sequence import SequenceInfo
from mot_bench.geometry import iou_matrix
from mot_bench.tracker import Tracker

TRACKED, LOST, REMOVED = 1, 2, 3


class _STrack:
    """One track (or, before activation, one detection) with its Kalman state."""

    __slots__ = ("tlwh", "score", "mean", "cov", "track_id", "state", "is_activated", "frame_id", "start_frame",
                 "tracklet_len")

    def __init__(self, tlwh: np.ndarray, score: float) -> None:
        self.tlwh = tlwh
        self.score = score
        self.mean: np.ndarray | None = None
        self.cov: np.ndarray | None = None
        self.track_id = 0
        self.state = 0  # New
        self.is_activated = False
        self.frame_id = 0
        self.start_frame = 0
        self.tracklet_len = 0



def _boxes(tracks: list[_STrack], model: ByteTrackBoxModel) -> np.ndarray:
    """Boxes of a list of tracks (from their Kalman means) or of detections (their own boxes)."""
    if not tracks:
        return np.zeros((0, 4))
    if tracks[0].mean is None:
        return np.array([t.tlwh for t in tracks])
    return model.to_xywh(np.array([t.mean for t in tracks]))


def _joint(a: list[_STrack], b: list[_STrack]) -> list[_STrack]:
    seen = {t.track_id for t in a}
    out = list(a)
    for t in b:
        if t.track_id not in seen:
            seen.add(t.track_id)
            out.append(t)
    return out


def _sub(a: list[_STrack], b_ids: set[int]) -> list[_STrack]:
    out: dict[int, _STrack] = {}
    for t in a:
        out[t.track_id] = t
    for tid in b_ids:
        out.pop(tid, None)
    return list(out.values())


class ByteTrackTracker(Tracker):
    """ByteTrack (Zhang et al. 2022): Kalman motion plus two-stage IoU matching that also uses low-score boxes.

    Hyper-parameters (defaults of the reference demo, ``tools/demo_track.py``):

    - ``track_thresh`` (0.5): detections above this are "high"; new tracks need ``track_thresh + 0.1``.
    - ``low_thresh`` (0.1): detections above this and below ``track_thresh`` are used in the second stage
      (a constant in the reference).
    - ``match_thresh`` (0.8): largest cost (1 - IoU, fused with the score) of a first-stage match.
    - ``track_buffer`` (30): frames a lost track is kept, at 30 fps; scaled by the sequence's fps.
    - ``fuse_score`` (True): multiply IoU by the detection score in the first stage and for unconfirmed
      tracks; the reference does so unless run with ``--mot20`` (MOT17 setting: on).

    The reference's MOT17 evaluation script (``tools/track.py``) uses ``track_thresh 0.6``,
    ``match_thresh 0.9``. IoU is the project's continuous one (the reference's ``cython_bbox`` adds one pixel
    to widths and heights). Ids: 1, 2, ... per sequence, given when a track starts (also to tracks never
    confirmed, so reported ids can have gaps).
    """

    def __init__(self, track_thresh: float = 0.5, low_thresh: float = 0.1, match_thresh: float = 0.8,
                 track_buffer: int = 30, fuse_score: bool = True) -> None:
        if track_buffer < 0:
            raise ValueError("track_buffer must be >= 0")
        self.track_thresh = float(track_thresh)
        self.low_thresh = float(low_thresh)
        self.match_thresh = float(match_thresh)
        self.track_buffer = int(track_buffer)
        self.fuse_score = bool(fuse_score)
        self.det_thresh = self.track_thresh + 0.1
        self.model = ByteTrackBoxModel()
        self.reset(None)

    def reset(self, info: SequenceInfo | None) -> None:
        """Forget all tracks; ``max_time_lost`` from the sequence's fps (30 when unknown)."""
        fps = float(info.fps) if info is not None and info.fps and info.fps > 0 else 30.0
        self.max_time_lost = int(fps / 30.0 * self.track_buffer)
        self.frame_id = 0
        self._next_id = 1
        self.tracked: list[_STrack] = []
        self.lost: list[_STrack] = []
        self.removed_ids: set[int] = set()

    # --- the steps of the reference, one helper each -------------------------------------------------

    def _distance(self, tracks: list[_STrack], dets: list[_STrack], fuse: bool) -> np.ndarray:
        cost = 1.0 - iou_matrix(_boxes(tracks, self.model), _boxes(dets, self.model))
        if fuse and cost.size:
            scores = np.array([d.score for d in dets])
            cost = 1.0 - (1.0 - cost) * scores[None, :]
        return cost

    def _multi_predict(self, tracks: list[_STrack]) -> None:
        if not tracks:
            return
        mean = np.array([t.mean for t in tracks])
        cov = np.array([t.cov for t in tracks])
        not_tracked = np.array([t.state != TRACKED for t in tracks])
        mean[not_tracked, 7] = 0.0
        mean, cov = self.model.predict(mean, cov)
        for i, t in enumerate(tracks):
            t.mean, t.cov = mean[i], cov[i]

    def _correct(self, pairs: list[tuple[_STrack, _STrack]]) -> None:
        """Kalman update of each track with its detection (batched)."""
        if not pairs:
            return
        mean = np.array([t.mean for t, _ in pairs])
        cov = np.array([t.cov for t, _ in pairs])
        z = np.array([d.tlwh for _, d in pairs])
        mean, cov = self.model.update(mean, cov, z)
        for i, (t, _) in enumerate(pairs):
            t.mean, t.cov = mean[i], cov[i]

    def _apply_matches(self, pairs: list[tuple[_STrack, _STrack]], activated: list[_STrack],
                       refind: list[_STrack]) -> None:
        """``STrack.update`` for tracked tracks, ``re_activate`` for the others."""
        self._correct(pairs)
        for track, det in pairs:
            if track.state == TRACKED:
                track.tracklet_len += 1
                activated.append(track)
            else:
                track.tracklet_len = 0
                refind.append(track)
            track.state = TRACKED
            track.is_activated = True
            track.frame_id = self.frame_id
            track.score = det.score

    def update(self, detections: np.ndarray, frame: np.ndarray | None = None) -> np.ndarray:
        """One ByteTrack step; returns ``(M, 5) id x y w h`` of the confirmed tracks matched this frame."""
        self.frame_id += 1
        dets = as_detections(detections)
        scores = dets[:, 4]
        high_mask = scores > self.track_thresh
        low_mask = (scores > self.low_thresh) & (scores < self.track_thresh)
        high = [_STrack(b, float(s)) for b, s in zip(dets[high_mask, :4], scores[high_mask])]
        low = [_STrack(b, float(s)) for b, s in zip(dets[low_mask, :4], scores[low_mask])]

        activated: list[_STrack] = []
        refind: list[_STrack] = []
        lost_now: list[_STrack] = []
        removed_now: list[_STrack] = []
        unconfirmed = [t for t in self.tracked if not t.is_activated]
        confirmed = [t for t in self.tracked if t.is_activated]

        # first association: confirmed + lost tracks with the high detections
        pool = _joint(confirmed, self.lost)
        self._multi_predict(pool)
        cost = self._distance(pool, high, self.fuse_score)
        matches, u_track, u_det = assign_with_cost_limit(cost, self.match_thresh)
        self._apply_matches([(pool[i], high[j]) for i, j in matches.tolist()], activated, refind)

        # second association: still-tracked leftovers with the low detections
        remaining = [pool[i] for i in u_track.tolist() if pool[i].state == TRACKED]
        cost = self._distance(remaining, low, False)
        matches, u_remaining, _ = assign_with_cost_limit(cost, 0.5)
        self._apply_matches([(remaining[i], low[j]) for i, j in matches.tolist()], activated, refind)
        for i in u_remaining.tolist():
            track = remaining[i]
            if track.state != LOST:
                track.state = LOST
                lost_now.append(track)

        # unconfirmed tracks with the high detections left over
        left = [high[j] for j in u_det.tolist()]
        cost = self._distance(unconfirmed, left, self.fuse_score)
        matches, u_unconfirmed, u_left = assign_with_cost_limit(cost, 0.7)
        self._apply_matches([(unconfirmed[i], left[j]) for i, j in matches.tolist()], activated, refind)
        for i in u_unconfirmed.tolist():
            unconfirmed[i].state = REMOVED
            removed_now.append(unconfirmed[i])

        # new tracks
        starting = [left[j] for j in u_left.tolist() if left[j].score >= self.det_thresh]
        if starting:
            mean, cov = self.model.initiate(np.array([d.tlwh for d in starting]))
            for i, track in enumerate(starting):
                track.track_id = self._next_id
                self._next_id += 1
                track.mean, track.cov = mean[i], cov[i]
                track.tracklet_len = 0
                track.state = TRACKED
                track.is_activated = self.frame_id == 1
                track.frame_id = track.start_frame = self.frame_id
                activated.append(track)

        # lost tracks too old
        for track in self.lost:
            if self.frame_id - track.frame_id > self.max_time_lost:
                track.state = REMOVED
                removed_now.append(track)

        # list bookkeeping, as the reference (removed ids of earlier frames only: see the module docstring)
        tracked = [t for t in self.tracked if t.state == TRACKED]
        tracked = _joint(tracked, activated)
        tracked = _joint(tracked, refind)
        lost = _sub(self.lost, {t.track_id for t in tracked})
        lost.extend(lost_now)
        lost = _sub(lost, self.removed_ids)
        self.removed_ids.update(t.track_id for t in removed_now)
        self.tracked, self.lost = self._remove_duplicates(tracked, lost)

        out_tracks = [t for t in self.tracked if t.is_activated]
        if not out_tracks:
            return np.zeros((0, 5))
        boxes = _boxes(out_tracks, self.model)
        ids = np.array([t.track_id for t in out_tracks], dtype=np.float64)
        ok = valid_box_mask(boxes)
        return np.column_stack([ids[ok], boxes[ok]])

    def _remove_duplicates(self, a: list[_STrack], b: list[_STrack]) -> tuple[list[_STrack], list[_STrack]]:
        """Of a tracked and a lost track overlapping with 1 - IoU < 0.15, drop the one tracked for less time."""
        if not a or not b:
            return a, b
        dist = 1.0 - iou_matrix(_boxes(a, self.model), _boxes(b, self.model))
        drop_a, drop_b = set(), set()
        for p, q in zip(*np.nonzero(dist < 0.15)):
            if a[p].frame_id - a[p].start_frame > b[q].frame_id - b[q].start_frame:
                drop_b.add(int(q))
            else:
                drop_a.add(int(p))
        return ([t for i, t in enumerate(a) if i not in drop_a], [t for i, t in enumerate(b) if i not in drop_b])
