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

import math

import numpy as np

from baselines.assignment import assign_with_cost_limit
from baselines.common import as_detections
from baselines.kalman import ByteTrackBoxModel
from mot_bench.data.sequence import SequenceInfo
from mot_bench.geometry import box_corners, iou_lists, iou_matrix
from mot_bench.tracker import Tracker

TRACKED, LOST, REMOVED = 1, 2, 3


class STrack:
    """One track (or, before it starts, one detection) with its Kalman state. A subclass of the tracker may hang
    attributes of its own on it (``track.embedding = ...``): a detection that starts a track *is* that track, so
    what it carried stays with it (``__dict__`` beside the slots of the fields every step reads)."""

    __slots__ = ("tlwh", "score", "mean", "cov", "box", "corners", "track_id", "state", "is_activated", "frame_id",
                 "start_frame", "tracklet_len", "__dict__")

    def __init__(self, tlwh: list[float], score: float) -> None:
        self.tlwh = tlwh
        self.box = tlwh  # x y w h: the detection's own box, then the Kalman mean's (set with every new mean)
        self.corners = _corners(*tlwh)
        self.score = score
        self.mean: np.ndarray | None = None
        self.cov: np.ndarray | None = None
        self.track_id = 0
        self.state = 0  # New
        self.is_activated = False
        self.frame_id = 0
        self.start_frame = 0
        self.tracklet_len = 0



#: Matrices of at most this many pairs are computed in plain Python (identical values; see geometry.iou_lists).
PYTHON_PAIRS = 256


def _boxes(tracks: list[STrack]) -> list[list[float]]:
    return [t.box for t in tracks]


def _corners(x: float, y: float, w: float, h: float) -> tuple[float, float, float, float, float] | None:
    """``geometry.box_corners`` of one box (None unless all finite), kept with each box: the three
    associations and the duplicate check of a frame read the same tracks' corners."""
    x2, y2 = x + w, y + h
    area = (x2 - x) * (y2 - y)
    total = x + y + x2 + y2 + area
    return (x, y, x2, y2, area) if total - total == 0.0 else None  # a sum beyond float range: numpy's way


def _all_corners(tracks: list[STrack]) -> list[tuple] | None:
    out = [t.corners for t in tracks]
    return None if None in out else out


def _set_states(tracks: list[STrack], mean: np.ndarray, cov: np.ndarray) -> None:
    """Give each track its row of the stacked Kalman state and the box of that mean, computed as
    ``ByteTrackBoxModel.to_xywh`` does (same operations in Python, so the same values)."""
    for t, m, c, (cx, cy, a, h) in zip(tracks, mean, cov, mean[:, :4].tolist()):
        t.mean, t.cov = m, c
        w = a * h
        t.box = [cx - w / 2.0, cy - h / 2.0, w, h]
        t.corners = _corners(*t.box)


def _iou(a: list[list[float]], b: list[list[float]]) -> np.ndarray:
    """:func:`~mot_bench.geometry.iou_matrix` of two lists of boxes: plain Python for small ones."""
    if len(a) * len(b) <= PYTHON_PAIRS:
        ca, cb = box_corners(a), box_corners(b)
        if ca is not None and cb is not None:
            return np.array(iou_lists(ca, cb), dtype=np.float64).reshape(len(a), len(b))
    return iou_matrix(np.array(a, dtype=np.float64).reshape(-1, 4), np.array(b, dtype=np.float64).reshape(-1, 4))


def _joint(a: list[STrack], b: list[STrack]) -> list[STrack]:
    seen = {t.track_id for t in a}
    out = list(a)
    for t in b:
        if t.track_id not in seen:
            seen.add(t.track_id)
            out.append(t)
    return out


def _sub(a: list[STrack], b_ids: set[int]) -> list[STrack]:
    out: dict[int, STrack] = {}
    for t in a:
        out[t.track_id] = t
    for tid in b_ids:
        out.pop(tid, None)
    return list(out.values())


class ByteTrackTracker(Tracker):
    """ByteTrack (Zhang et al. 2022): Kalman motion plus two-stage IoU matching that also uses low-score boxes.

    Built to be extended (a subclass overrides these steps, each documented where it is defined; the defaults
    give the reference's tracks bit for bit): :meth:`prepare` (this frame's detections as :class:`STrack`, after
    the high / low split: attach what your cost needs, e.g. embeddings), :meth:`predict` (Kalman prediction of
    tracks), :meth:`association_cost` (the cost matrix of one of the three stages, ``"first"``, ``"second"``,
    ``"unconfirmed"``; None keeps ByteTrack's 1 - IoU), :meth:`on_matched` (a track took a detection: update what
    you keep on it) and :meth:`on_started` (a detection started a track).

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
        self.tracked: list[STrack] = []
        self.lost: list[STrack] = []
        self.removed_ids: set[int] = set()

    # --- the steps a subclass may override ---------------------------------------------------------------

    def prepare(self, high: list[STrack], low: list[STrack], frame: np.ndarray | None) -> None:
        """This frame's detections, split into ``high`` (above ``track_thresh``) and ``low`` (above ``low_thresh``)
        :class:`STrack` objects, before any association: the place to attach what :meth:`association_cost` reads
        (appearance embeddings of their boxes ``d.tlwh``, from ``frame``). Default: nothing."""

    def association_cost(self, tracks: list[STrack], dets: list[STrack], stage: str) -> np.ndarray | None:
        """The ``(len(tracks), len(dets))`` cost matrix of a stage (``"first"``: confirmed and lost tracks against the
        high detections, threshold ``match_thresh``; ``"second"``: tracked leftovers against the low ones, 0.5;
        ``"unconfirmed"``: tracks started last frame against the high ones left, 0.7), assigned with a cost limit at
        the stage's threshold. Default: None, ByteTrack's own 1 - IoU (fused with the scores in the first and last
        stage when ``fuse_score``), computed by :meth:`iou_cost` with its fast paths."""
        return None

    def on_matched(self, track: STrack, det: STrack) -> None:
        """``track`` took ``det`` this frame (its box and score are updated already). Default: nothing."""

    def on_started(self, track: STrack) -> None:
        """A detection started ``track`` this frame (it carries what :meth:`prepare` attached). Default: nothing."""

    def iou_cost(self, tracks: list[STrack], dets: list[STrack], fuse: bool) -> np.ndarray:
        """ByteTrack's 1 - IoU of every (track, detection) pair, times the detection score when ``fuse`` (what a
        subclass's cost usually starts from)."""
        cost = 1.0 - _iou(_boxes(tracks), _boxes(dets))
        if fuse and len(dets):
            cost = 1.0 - (1.0 - cost) * np.array([d.score for d in dets])[None, :]
        return cost

    # --- the steps of the reference, one helper each -------------------------------------------------

    def _associate(self, tracks: list[STrack], dets: list[STrack], fuse: bool, thresh: float, stage: str
                   ) -> tuple[list[tuple[int, int]], list[int], list[int]]:
        """The stage's cost (:meth:`association_cost`, else 1 - IoU fused with the detection scores), then
        ``assign_with_cost_limit``.

        Small matrices are built in plain Python (the same operations as the numpy form, so the same
        values); when every track and every detection has at most one pair below ``thresh`` those pairs are
        the assignment (it is then the unique optimum of ``lapjv`` with ``cost_limit``: dropping any of them
        raises the total), so the solver runs only on real conflicts.
        """
        n, m = len(tracks), len(dets)
        if n == 0 or m == 0:
            return [], list(range(n)), list(range(m))
        custom = self.association_cost(tracks, dets, stage)
        if custom is not None:
            matches, free_t, free_d = assign_with_cost_limit(np.asarray(custom, dtype=np.float64).reshape(n, m), thresh)
            return [tuple(p) for p in matches.tolist()], free_t.tolist(), free_d.tolist()
        ca = cb = None
        if n * m <= PYTHON_PAIRS:
            ca, cb = _all_corners(tracks), _all_corners(dets)
        if ca is None or cb is None:
            a, b = _boxes(tracks), _boxes(dets)
            cost = 1.0 - iou_matrix(np.array(a, dtype=np.float64), np.array(b, dtype=np.float64))
            if fuse:
                cost = 1.0 - (1.0 - cost) * np.array([d.score for d in dets])[None, :]
            matches, free_t, free_d = assign_with_cost_limit(cost, thresh)
            return [tuple(p) for p in matches.tolist()], free_t.tolist(), free_d.tolist()
        cost = [[1.0 - v for v in row] for row in iou_lists(ca, cb)]
        if fuse:
            scores = [d.score for d in dets]
            cost = [[1.0 - (1.0 - c) * sc for c, sc in zip(row, scores)] for row in cost]
        candidates = [[j for j, c in enumerate(row) if c < thresh] for row in cost]
        per_det = [0] * m
        for cand in candidates:
            for j in cand:
                per_det[j] += 1
        if max(map(len, candidates)) <= 1 and max(per_det) <= 1:
            matches = [(i, cand[0]) for i, cand in enumerate(candidates) if cand]
            return (matches, [i for i, cand in enumerate(candidates) if not cand],
                    [j for j in range(m) if not per_det[j]])
        matches_a, free_t, free_d = assign_with_cost_limit(np.array(cost, dtype=np.float64), thresh)
        return [tuple(p) for p in matches_a.tolist()], free_t.tolist(), free_d.tolist()

    def predict(self, tracks: list[STrack]) -> None:
        """Kalman prediction of ``tracks`` in one batch (a lost track's height velocity zeroed first)."""
        self._multi_predict(tracks)

    def _multi_predict(self, tracks: list[STrack]) -> None:
        if not tracks:
            return
        mean = np.array([t.mean for t in tracks])
        cov = np.array([t.cov for t in tracks])
        not_tracked = [i for i, t in enumerate(tracks) if t.state != TRACKED]
        if not_tracked:
            mean[not_tracked, 7] = 0.0
        mean, cov = self.model.predict(mean, cov)
        _set_states(tracks, mean, cov)

    def _correct(self, pairs: list[tuple[STrack, STrack]]) -> None:
        """Kalman update of each track with its detection (batched)."""
        if not pairs:
            return
        mean = np.array([t.mean for t, _ in pairs])
        cov = np.array([t.cov for t, _ in pairs])
        z = np.array([[x + w / 2.0, y + h / 2.0, w / h, h] for x, y, w, h in (d.tlwh for _, d in pairs)])
        mean, cov = self.model.update_z(mean, cov, z)  # z as ByteTrackBoxModel.to_z computes it
        _set_states([t for t, _ in pairs], mean, cov)

    def _apply_matches(self, pairs: list[tuple[STrack, STrack]], activated: list[STrack],
                       refind: list[STrack], corrections: list[tuple[STrack, STrack]]) -> None:
        """``STrack.update`` for tracked tracks, ``re_activate`` for the others; their Kalman corrections are
        queued in ``corrections`` (no later association step reads a matched track's mean, so the three steps'
        corrections are done as one batch, row by row the same arithmetic)."""
        corrections.extend(pairs)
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
            self.on_matched(track, det)

    def update(self, detections: np.ndarray, frame: np.ndarray | None = None) -> np.ndarray:
        """One ByteTrack step; returns ``(M, 5) id x y w h`` of the confirmed tracks matched this frame."""
        self.frame_id += 1
        dets = as_detections(detections)
        track_thresh, low_thresh = self.track_thresh, self.low_thresh
        high, low = [], []
        for x, y, w, h, s in dets.tolist():
            if s > track_thresh:
                high.append(STrack([x, y, w, h], s))
            elif s > low_thresh and s < track_thresh:
                low.append(STrack([x, y, w, h], s))
        self.prepare(high, low, frame)

        activated: list[STrack] = []
        refind: list[STrack] = []
        corrections: list[tuple[STrack, STrack]] = []
        lost_now: list[STrack] = []
        removed_now: list[STrack] = []
        unconfirmed = [t for t in self.tracked if not t.is_activated]
        confirmed = [t for t in self.tracked if t.is_activated]

        # first association: confirmed + lost tracks with the high detections
        pool = _joint(confirmed, self.lost)
        self._multi_predict(pool)
        matches, u_track, u_det = self._associate(pool, high, self.fuse_score, self.match_thresh, "first")
        self._apply_matches([(pool[i], high[j]) for i, j in matches], activated, refind, corrections)

        # second association: still-tracked leftovers with the low detections
        remaining = [pool[i] for i in u_track if pool[i].state == TRACKED]
        matches, u_remaining, _ = self._associate(remaining, low, False, 0.5, "second")
        self._apply_matches([(remaining[i], low[j]) for i, j in matches], activated, refind, corrections)
        for i in u_remaining:
            track = remaining[i]
            if track.state != LOST:
                track.state = LOST
                lost_now.append(track)

        # unconfirmed tracks with the high detections left over
        left = [high[j] for j in u_det]
        matches, u_unconfirmed, u_left = self._associate(unconfirmed, left, self.fuse_score, 0.7, "unconfirmed")
        self._apply_matches([(unconfirmed[i], left[j]) for i, j in matches], activated, refind, corrections)
        for i in u_unconfirmed:
            unconfirmed[i].state = REMOVED
            removed_now.append(unconfirmed[i])

        self._correct(corrections)

        # new tracks
        starting = [left[j] for j in u_left if left[j].score >= self.det_thresh]
        if starting:
            mean, cov = self.model.initiate(np.array([d.tlwh for d in starting]))
            _set_states(starting, mean, cov)
            for track in starting:
                track.track_id = self._next_id
                self._next_id += 1
                track.tracklet_len = 0
                track.state = TRACKED
                track.is_activated = self.frame_id == 1
                track.frame_id = track.start_frame = self.frame_id
                activated.append(track)
                self.on_started(track)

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
        rows = []
        isfinite = math.isfinite
        for t, (x, y, w, h) in zip(out_tracks, _boxes(out_tracks)):
            if w > 0 and h > 0 and isfinite(x) and isfinite(y) and isfinite(w) and isfinite(h):
                rows.append([float(t.track_id), x, y, w, h])
        return np.array(rows, dtype=np.float64) if rows else np.zeros((0, 5))

    def _remove_duplicates(self, a: list[STrack], b: list[STrack]) -> tuple[list[STrack], list[STrack]]:
        """Of a tracked and a lost track overlapping with 1 - IoU < 0.15, drop the one tracked for less time."""
        if not a or not b:
            return a, b
        ca = cb = None
        if len(a) * len(b) <= PYTHON_PAIRS:
            ca, cb = _all_corners(a), _all_corners(b)
        if ca is not None and cb is not None:
            pairs = [(p, q) for p, row in enumerate(iou_lists(ca, cb)) for q, v in enumerate(row) if 1.0 - v < 0.15]
        else:
            dist = 1.0 - _iou(_boxes(a), _boxes(b))
            pairs = list(zip(*np.nonzero(dist < 0.15)))
        drop_a, drop_b = set(), set()
        for p, q in pairs:
            if a[p].frame_id - a[p].start_frame > b[q].frame_id - b[q].start_frame:
                drop_b.add(int(q))
            else:
                drop_a.add(int(p))
        return ([t for i, t in enumerate(a) if i not in drop_a], [t for i, t in enumerate(b) if i not in drop_b])
