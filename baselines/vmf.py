"""The vMF tracker of the thesis (section 5.2): appearance on the unit sphere times position, Hungarian
assignment, and re-identification of unmatched detections by their nearest learned mean direction.

Per frame: crop and resize the detections to 64x48 patches, embed them in one batch with the vMF encoder,
score every (previous-frame track, detection) pair by equation 14

    s = (cos(d_t, d_{t-1}) + 1) / 2  *  (Max_d - ||c_t - c_{t-1}||) / (Max_d - Min_d)

(c = box centres in pixels, Max_d / Min_d the largest / smallest centre distance between the two sets), assign
with the Hungarian algorithm and reject pairs below the threshold T. A detection left unmatched is
re-identified by equation 13 (the identity whose mean direction is nearest); if a recently lost track carries
that identity, the track resumes, so a person hidden behind an occluder gets their id back. Otherwise the
detection starts a new track.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from mot_bench.data.patches import crop_patch
from mot_bench.data.sequence import SequenceInfo
from mot_bench.errors import ConfigError
from mot_bench.tracker import Tracker


@dataclass
class _Track:
    tid: int
    box: np.ndarray
    embedding: np.ndarray  # embedding of the last matched detection (what eq. 14 compares with)
    appearance_sum: np.ndarray  # sum of all its embeddings: its identity is the nearest mean to this
    last_frame: int
    identity: int = -1
    identity_cos: float = -1.0
    history: list[int] = field(default_factory=list)


def tracking_model_path(model: str, fold: int) -> Path:
    """``vmf`` -> the committed encoder trained on tracking fold ``fold``'s learning videos; else a path."""
    from mot_bench.reid.embed import DEFAULT_MODELS_DIR

    if model == "vmf":
        path = DEFAULT_MODELS_DIR / "tracking" / "vmf" / f"fold{fold}"
        if not (path / "model.pt").is_file():
            raise ConfigError(
                f"no committed vMF tracking model for fold {fold} ({path}); train one with "
                f"'mot-bench train --model vmf --protocol tracking --fold {fold} --out DIR' and pass --param model=DIR"
            )
        return path
    return Path(model)


class VMFTracker(Tracker):
    """vMF appearance x position tracker with mean-direction re-identification (thesis, section 5.2).

    Parameters (thesis defaults where it gives one):
        model: "vmf" (the committed encoder of the cell's tracking fold) or a checkpoint folder / model.pt.
        fold: protocol fold; the harness sets it per cell, so each fold uses the model trained on its own
            learning videos.
        threshold: T, minimum equation-14 similarity of a match (thesis 5.3.2: 0.2).
        min_score: detections scoring below this are ignored (thesis 5.3.1, detector inference threshold 0.3).
        reid: re-identify unmatched detections against lost tracks by equation 13 (default on).
        reid_min_cos: minimum cosine between a detection and its nearest mean direction for equation 13 to
            be trusted (ours, 0.7: below it the person is more likely someone the model never saw).
        memory: frames a lost track stays available for re-identification (ours, 90 = 3 s at 30 fps).
        lost_matching: before equation 13, match the detections left over to recently lost tracks by equation 14
            against each track's last box and embedding (ours: the thesis keeps only frame t-1, so every missed
            detection would end a track; set false for the thesis' exact scheme).
        lost_threshold: minimum equation-14 similarity for that second stage (ours, 0.6).
    """

    needs_frames = True

    def __init__(
        self,
        model: str = "vmf",
        fold: int = 0,
        threshold: float = 0.2,
        min_score: float = 0.3,
        reid: bool = True,
        reid_min_cos: float = 0.7,
        memory: int = 90,
        lost_matching: bool = True,
        lost_threshold: float = 0.6,
    ) -> None:
        if not 0.0 <= threshold <= 1.0:
            raise ValueError(f"threshold must be in [0, 1], got {threshold}")
        if memory < 0:
            raise ValueError(f"memory must be >= 0, got {memory}")
        from mot_bench.reid.embed import load_encoder

        self.model, self.fold = model, int(fold)
        self.threshold = float(threshold)
        self.min_score = float(min_score)
        self.reid = bool(reid)
        self.reid_min_cos = float(reid_min_cos)
        self.memory = int(memory)
        self.lost_matching = bool(lost_matching)
        self.lost_threshold = float(lost_threshold)
        self.encoder = load_encoder(tracking_model_path(model, self.fold))
        self.reset(None)

    def reset(self, info: SequenceInfo | None) -> None:
        self._frame = 0
        self._next_id = 1
        self._active: list[_Track] = []  # tracks matched in the previous frame
        self._lost: list[_Track] = []  # recently lost tracks, kept for re-identification

    # --- steps ---------------------------------------------------------------------------------------

    def _patches(self, frame: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        return np.stack([crop_patch(frame, box) for box in boxes]) if len(boxes) else np.zeros((0, 64, 48, 3), np.uint8)

    @staticmethod
    def similarity(det_emb: np.ndarray, det_boxes: np.ndarray, trk_emb: np.ndarray, trk_boxes: np.ndarray) -> np.ndarray:
        """Equation 14 for every (detection, track) pair: (N, P) in [0, 1]."""
        appearance = (det_emb @ trk_emb.T + 1.0) / 2.0
        dc = det_boxes[:, :2] + det_boxes[:, 2:4] / 2
        tc = trk_boxes[:, :2] + trk_boxes[:, 2:4] / 2
        dist = np.sqrt(((dc[:, None, :] - tc[None, :, :]) ** 2).sum(axis=2))
        span = dist.max() - dist.min()
        position = (dist.max() - dist) / span if span > 0 else np.ones_like(dist)
        return appearance * position

    def _new_track(self, box: np.ndarray, emb: np.ndarray) -> _Track:
        track = _Track(self._next_id, box, emb, emb.copy(), self._frame)
        self._next_id += 1
        return track

    def update(self, detections: np.ndarray, frame: np.ndarray | None) -> np.ndarray:
        if frame is None:
            raise ValueError("the vmf tracker needs frames")
        self._frame += 1
        t = self._frame
        dets = np.asarray(detections, dtype=np.float64).reshape(-1, 5)
        h, w = frame.shape[:2]
        # at least a pixel and a half inside the frame, so the rounded crop is never empty
        inside = ((dets[:, 0] < w - 1.5) & (dets[:, 1] < h - 1.5)
                  & (dets[:, 0] + dets[:, 2] > 1.5) & (dets[:, 1] + dets[:, 3] > 1.5))
        dets = dets[(dets[:, 4] >= self.min_score) & (dets[:, 2] > 0) & (dets[:, 3] > 0) & inside]
        boxes = dets[:, :4]
        emb = self.encoder.embed(self._patches(frame, boxes)).astype(np.float64)

        matched_det: dict[int, _Track] = {}
        previous = self._active
        if previous and len(dets):
            sim = self.similarity(emb, boxes, np.stack([p.embedding for p in previous]),
                                  np.stack([p.box for p in previous]))
            rows, cols = linear_sum_assignment(-sim)
            for r, c in zip(rows, cols):
                if sim[r, c] >= self.threshold:
                    matched_det[int(r)] = previous[int(c)]
        continuing = {id(tr) for tr in matched_det.values()}
        self._lost.extend(tr for tr in previous if id(tr) not in continuing)
        self._lost = [tr for tr in self._lost if t - tr.last_frame <= self.memory]

        unmatched = [i for i in range(len(dets)) if i not in matched_det]
        if self.lost_matching and unmatched and self._lost:
            # second stage: equation 14 between the detections left over and the recently lost tracks, so a
            # person missed by the detector for a few frames continues their track
            lost = self._lost
            sim = self.similarity(emb[unmatched], boxes[unmatched], np.stack([tr.embedding for tr in lost]),
                                  np.stack([tr.box for tr in lost]))
            rows, cols = linear_sum_assignment(-sim)
            taken = []
            for r, c in zip(rows, cols):
                if sim[r, c] >= self.lost_threshold:
                    matched_det[unmatched[int(r)]] = lost[int(c)]
                    taken.append(lost[int(c)])
            self._lost = [tr for tr in lost if all(tr is not x for x in taken)]
            unmatched = [i for i in range(len(dets)) if i not in matched_det]
        if self.reid and unmatched and self._lost:
            pids, cosines = self.encoder.nearest_identity(emb[unmatched])
            order = np.argsort(-cosines, kind="stable")
            for k in order:
                if cosines[k] < self.reid_min_cos:
                    continue
                candidates = [tr for tr in self._lost if tr.identity == int(pids[k])]
                if candidates:
                    track = max(candidates, key=lambda tr: tr.last_frame)
                    self._lost.remove(track)
                    matched_det[unmatched[k]] = track
        active = []
        for i in range(len(dets)):
            track = matched_det.get(i)
            if track is None:
                track = self._new_track(boxes[i], emb[i])
            else:
                track.box, track.embedding, track.last_frame = boxes[i], emb[i], t
                track.appearance_sum = track.appearance_sum + emb[i]
            active.append(track)
        if active:  # eq. 13 for every active track at once: nearest mean to its summed appearance
            sums = np.stack([tr.appearance_sum for tr in active])
            pids, cosines = self.encoder.nearest_identity(sums / np.linalg.norm(sums, axis=1, keepdims=True))
            for tr, pid, cos in zip(active, pids, cosines):
                tr.identity, tr.identity_cos = int(pid), float(cos)
        self._active = active
        if not active:
            return np.zeros((0, 5))
        return np.array([[tr.tid, *tr.box] for tr in active], dtype=np.float64)
