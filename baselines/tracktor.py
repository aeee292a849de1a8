"""Tracktor (Bergmann, Meinhardt and Leal-Taixe, ICCV 2019, "Tracking without bells and whistles").

The detector is the tracker: every active track is re-localised in the new frame by the detector itself
(``regress`` of the cell's detector, handed over through ``attach_detector``: for the learned centre-heatmap
detector, the heatmap peak near the track's previous box and the box regressed there,
:func:`mot_bench.detection.decode.relocalise`). Per frame, in the reference code's order (``Tracker.step`` of
phil-bergmann/tracking_wo_bnw):

1. camera motion compensation: the previous frame is aligned to this one with ECC (``cv2.findTransformECC``,
   :mod:`baselines.cmc`) and every track box is warped accordingly (with re-ID, the inactive tracks' too);
2. regression: each active track's box is re-localised; a track whose score is at most ``sigma_active`` is
   deactivated, and NMS at IoU ``lambda_active`` among the survivors (by their regressed scores) deactivates the
   covered ones (two tracks that slid onto one person);
3. new tracks: detections scoring above ``sigma_new``, after NMS among themselves at ``lambda_new``, that do not
   overlap any active track by more than IoU ``lambda_new``;
4. Tracktor++ re-identification (with an ``encoder``): a new detection is first matched (Hungarian) to the tracks
   deactivated in the last ``inactive_patience`` frames, by appearance (the mean of a track's last
   ``max_features_num`` embeddings) among pairs whose boxes overlap by IoU >= ``reid_iou_threshold``; a matched
   track resumes with its old id; the rest start new tracks.

Reported each frame: the active tracks' boxes (ids from 1). Two small departures from the reference, both ours: a
deactivated track keeps its box motion-compensated into the frame it died in (the reference keeps the box of the
frame before, uncompensated), and regressed boxes are not clipped to the image (the benchmark's boxes of people cut
by the frame extend beyond it, and so do the learned detector's). The bundled detections (the environment's ``detections``) are the
cell's detector's own output on the frame ("private" detections, the reference's ``public_detections: False``);
they are not re-regressed.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines.cmc import WARP_MODES, estimate_warp, to_gray, warp_boxes
from baselines.common import as_detections
from mot_bench.data.sequence import SequenceInfo
from mot_bench.errors import ConfigError
from mot_bench.geometry import iou_matrix
from mot_bench.toolkit import COMMITTED_ENCODERS, embed_boxes, fold_encoder
from mot_bench.tracker import Tracker

NO_ENCODER = "none"


@dataclass
class _Track:
    tid: int
    box: np.ndarray  # x y w h
    score: float
    features: list[np.ndarray] = field(default_factory=list)  # the last max_features_num unit embeddings
    inactive_for: int = 0  # frames since it was deactivated (inactive tracks only)

    def appearance(self) -> np.ndarray:
        """The unit direction of the mean of its kept embeddings (what re-ID compares a detection with)."""
        mean = np.mean(self.features, axis=0)
        return mean / max(float(np.linalg.norm(mean)), 1e-12)


def _nms_keep(boxes: np.ndarray, scores: np.ndarray, iou: float) -> np.ndarray:
    """Indices kept by greedy NMS (by descending score; cv2.dnn.NMSBoxes, the detector's own NMS), ascending."""
    import cv2

    if not len(boxes):
        return np.zeros(0, dtype=np.int64)
    keep = cv2.dnn.NMSBoxes(boxes.tolist(), scores.tolist(), 0.0, float(iou))
    return np.sort(np.asarray(keep, dtype=np.int64).reshape(-1))


class TracktorTracker(Tracker):
    """Tracktor (Bergmann et al. 2019): the detector re-localises each track; CMC by ECC; Tracktor++ re-ID as an option.

    Needs a detector that re-localises boxes (``regress``: ``--detector centernet``). Defaults are those of the
    reference code's experiments/cfgs/tracktor.yaml (github.com/phil-bergmann/tracking_wo_bnw at 0aab1f8, the Tracktor++ MOT17
    configuration; the paper's sigma / lambda names) unless marked "ours".

    Parameters:
        sigma_active: a track whose re-localised score is at most this is deactivated
            (``regression_person_thresh: 0.5``).
        lambda_active: IoU of the NMS among the re-localised tracks (``regression_nms_thresh: 0.6``).
        sigma_new: detections scoring above this may start tracks (``detection_person_thresh: 0.5``).
        lambda_new: IoU of the NMS among new detections and against the active tracks
            (``detection_nms_thresh: 0.3``).
        do_align: camera motion compensation by ECC image alignment (``do_align: True``).
        warp_mode: ECC's motion model, translation | euclidean | affine (``warp_mode: cv2.MOTION_EUCLIDEAN``).
        number_of_iterations: ECC's iteration limit (``number_of_iterations: 100``).
        termination_eps: ECC's convergence threshold (``termination_eps: 0.00001``).
        encoder: "none" (default: plain Tracktor, no re-ID; ours, so the tracker needs no trained encoder), "vmf"
            or "simclr" (the committed tracking encoder of the cell's fold, as the vmf tracker loads it), or a
            checkpoint folder / model.pt: Tracktor++'s re-identification with that encoder's embeddings (the
            reference uses a siamese ResNet-50 of its own, ``do_reid: True``).
        fold: the fold whose committed encoder to use; unset (the default), the fold the sequence is played in
            (``info.fold`` at ``reset``), as the vmf tracker.
        inactive_patience: frames a deactivated track can be re-identified (``inactive_patience: 10``).
        max_features_num: embeddings kept per track (``max_features_num: 10``).
        reid_min_cos: minimum cosine between a track's mean appearance and a detection's embedding (ours, 0.7 as
            the vmf tracker's reid_min_cos; the reference's ``reid_sim_threshold: 2.0`` is a Euclidean distance
            between its network's unnormalised features and has no meaning for unit embeddings, between which
            every distance is at most 2).
        reid_iou_threshold: minimum IoU between an inactive track's (motion-compensated) box and a detection for
            re-ID to consider the pair (``reid_iou_threshold: 0.2``).
    """

    needs_frames = True
    needs_detector = True
    uses_fold = True  # with re-ID, the committed encoder is the fold's (loaded at reset from info.fold)
    detector_methods = ("regress",)

    def __init__(
        self,
        sigma_active: float = 0.5,
        lambda_active: float = 0.6,
        sigma_new: float = 0.5,
        lambda_new: float = 0.3,
        do_align: bool = True,
        warp_mode: str = "euclidean",
        number_of_iterations: int = 100,
        termination_eps: float = 1e-5,
        encoder: str = NO_ENCODER,
        fold: int | None = None,
        inactive_patience: int = 10,
        max_features_num: int = 10,
        reid_min_cos: float = 0.7,
        reid_iou_threshold: float = 0.2,
    ) -> None:
        for name, value in {"sigma_active": sigma_active, "sigma_new": sigma_new,
                            "reid_iou_threshold": reid_iou_threshold}.items():
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1], got {value}")
        for name, value in {"lambda_active": lambda_active, "lambda_new": lambda_new}.items():
            if not 0.0 < value <= 1.0:
                raise ConfigError(f"{name} must be an IoU in (0, 1], got {value}")
        if warp_mode not in WARP_MODES:
            raise ConfigError(f"warp_mode={warp_mode!r}: expected one of {', '.join(WARP_MODES)}")
        if number_of_iterations < 1 or not termination_eps > 0:
            raise ConfigError("number_of_iterations must be >= 1 and termination_eps > 0, got "
                              f"{number_of_iterations} and {termination_eps}")
        if inactive_patience < 0 or max_features_num < 1:
            raise ConfigError(f"inactive_patience must be >= 0 and max_features_num >= 1, got {inactive_patience} "
                              f"and {max_features_num}")
        if not -1.0 <= reid_min_cos <= 1.0:
            raise ConfigError(f"reid_min_cos must be a cosine in [-1, 1], got {reid_min_cos}")
        self.sigma_active, self.lambda_active = float(sigma_active), float(lambda_active)
        self.sigma_new, self.lambda_new = float(sigma_new), float(lambda_new)
        self.do_align, self.warp_mode = bool(do_align), warp_mode
        self.number_of_iterations, self.termination_eps = int(number_of_iterations), float(termination_eps)
        self.encoder_ref, self.fold = encoder, None if fold is None else int(fold)
        self.inactive_patience, self.max_features_num = int(inactive_patience), int(max_features_num)
        self.reid_min_cos, self.reid_iou_threshold = float(reid_min_cos), float(reid_iou_threshold)
        self.encoder: Any = None
        self.model_files: dict[str, Any] = {}
        if encoder != NO_ENCODER and (self.fold is not None or encoder not in COMMITTED_ENCODERS):
            self._use_encoder_of(self.fold)  # a fixed fold or a checkpoint of the user's: its problems are said now
        self.detector = None
        self._clear(None)

    def _use_encoder_of(self, fold: int | None) -> None:
        """The re-ID encoder of ``fold`` (the fixed ``fold`` wins), unless it is the one loaded."""

        fold = self.fold if self.fold is not None else fold
        if self.encoder_ref == NO_ENCODER or (self.encoder is not None and fold == self._encoder_fold):
            return
        self.encoder, self._encoder_fold = fold_encoder(fold, self.encoder_ref, "tracking"), fold
        self.model_files = {"encoder weights": self.encoder.weights_file}  # digested into a run's cell keys

    def training_fingerprint(self) -> dict | None:
        """What the re-ID encoder learned from (None without one; the detector says its own)."""
        return None if self.encoder is None else self.encoder.training_fingerprint()

    def reset(self, info: SequenceInfo | None) -> None:
        """Forget the last sequence; with re-ID, load the encoder of the fold ``info`` is played in."""
        self._clear(info)
        if info is not None or self.encoder is None:
            self._use_encoder_of(None if info is None else info.fold)

    def _clear(self, info: SequenceInfo | None) -> None:
        self._frame = 0
        self._next_id = 1
        self._active: list[_Track] = []
        self._inactive: list[_Track] = []
        self._previous_gray: np.ndarray | None = None
        self._sequence = info.name if info is not None else "the sequence"
        self.align_failures = 0  # frames whose ECC did not converge (no compensation there)

    def finish(self) -> None:
        """Say on stderr on how many frames ECC failed (those were tracked without camera motion compensation)."""
        if self.align_failures:
            print(f"tracktor: ECC alignment did not converge on {self.align_failures} of {self._frame} frames of "
                  f"{self._sequence}; they were tracked without camera motion compensation", file=sys.stderr)

    # --- steps ---------------------------------------------------------------------------------------

    def _align(self, gray: np.ndarray) -> None:
        """Warp the active (and, with re-ID, the inactive) track boxes by the camera motion since last frame."""
        if self._previous_gray is None or self._previous_gray.shape != gray.shape:
            return
        warp, converged = estimate_warp(self._previous_gray, gray, self.warp_mode, self.number_of_iterations,
                                        self.termination_eps)
        if not converged:
            self.align_failures += 1
            return
        moved = self._active + (self._inactive if self.encoder is not None else [])
        if moved:
            boxes = warp_boxes(np.stack([tr.box for tr in moved]), warp)
            for tr, box in zip(moved, boxes):
                tr.box = box

    def _deactivate(self, tracks: list[_Track]) -> None:
        if self.encoder is not None:  # without re-ID a deactivated track can never come back
            for tr in tracks:
                tr.inactive_for = 0
            self._inactive.extend(tracks)

    def _regress(self, frame: np.ndarray) -> None:
        """Re-localise the active tracks; deactivate those scoring <= sigma_active or covered after NMS."""
        if not self._active:
            return
        if self.detector is None:
            raise RuntimeError("tracktor: no detector attached (the harness calls attach_detector before reset)")
        previous = np.stack([tr.box for tr in self._active])
        boxes, scores = self.detector.regress(self._frame, frame, previous)
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        scores = np.asarray(scores, dtype=np.float64).reshape(-1)
        if len(boxes) != len(previous) or len(scores) != len(previous):
            raise ValueError(f"detector.regress returned {len(boxes)} boxes and {len(scores)} scores for "
                             f"{len(previous)} tracks")
        alive = (scores > self.sigma_active) & np.isfinite(boxes).all(axis=1) & (boxes[:, 2] > 0) & (boxes[:, 3] > 0)
        survivors, dead = [], []
        for tr, box, score, ok in zip(self._active, boxes, scores, alive):
            if ok:
                tr.box, tr.score = box, float(score)
                survivors.append(tr)
            else:
                dead.append(tr)  # keeps its (motion-compensated) box of before the regression
        keep = set(_nms_keep(np.stack([tr.box for tr in survivors]) if survivors else np.zeros((0, 4)),
                             np.array([tr.score for tr in survivors]), self.lambda_active).tolist())
        dead += [tr for k, tr in enumerate(survivors) if k not in keep]
        self._active = [tr for k, tr in enumerate(survivors) if k in keep]
        self._deactivate(dead)

    def _new_detections(self, dets: np.ndarray) -> np.ndarray:
        """Detections above sigma_new, NMS'd at lambda_new, not covering an active track by IoU > lambda_new."""
        dets = dets[dets[:, 4] > self.sigma_new]
        if not len(dets):
            return dets
        dets = dets[_nms_keep(dets[:, :4], dets[:, 4], self.lambda_new)]
        if self._active and len(dets):
            overlap = iou_matrix(dets[:, :4], np.stack([tr.box for tr in self._active]))
            dets = dets[overlap.max(axis=1) <= self.lambda_new]
        return dets

    def _embed(self, frame: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Unit embeddings of the boxes' patches (a box wholly outside the frame gets a zero vector)."""

        if self.encoder is None:
            self._use_encoder_of(None)  # update before any reset: data without folds
        return embed_boxes(self.encoder, frame, boxes)[0]

    def _add_features(self, track: _Track, embedding: np.ndarray) -> None:
        if np.any(embedding):
            track.features = (track.features + [embedding])[-self.max_features_num:]

    def _reidentify(self, dets: np.ndarray, emb: np.ndarray) -> list[int]:
        """Tracktor++: give inactive tracks back the new detections that look like them; returns the rest."""
        from baselines.assignment import linear_sum_assignment

        rest = list(range(len(dets)))
        candidates = [tr for tr in self._inactive if tr.features]
        if not candidates or not len(dets):
            return rest
        cos = np.stack([tr.appearance() for tr in candidates]) @ emb.T
        iou = iou_matrix(np.stack([tr.box for tr in candidates]), dets[:, :4])
        allowed = (iou >= self.reid_iou_threshold) & (cos >= self.reid_min_cos) & np.any(emb, axis=1)[None, :]
        cost = np.where(allowed, 1.0 - cos, 1000.0)  # a forbidden pair: as the reference, a prohibitive cost
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows.tolist(), cols.tolist()):
            if allowed[r, c]:
                track = candidates[r]
                self._inactive.remove(track)
                track.box, track.score, track.inactive_for = dets[c, :4].copy(), float(dets[c, 4]), 0
                self._add_features(track, emb[c])
                self._active.append(track)
                rest.remove(c)
        return rest

    def update(self, detections: np.ndarray, frame: np.ndarray | None) -> np.ndarray:
        if frame is None:
            raise ValueError("the tracktor tracker needs frames (needs_frames = True)")
        self._frame += 1  # the harness plays a sequence's frames in order from 1: this is the frame number
        dets = as_detections(detections)
        gray = to_gray(frame) if self.do_align else None
        if self.do_align and self._active:
            self._align(gray)
        self._regress(frame)
        if self.encoder is not None and self._active:
            emb = self._embed(frame, np.stack([tr.box for tr in self._active]))
            for tr, e in zip(self._active, emb):
                self._add_features(tr, e)
        new = self._new_detections(dets)
        rest = list(range(len(new)))
        emb_new = None
        if self.encoder is not None and len(new):
            emb_new = self._embed(frame, new[:, :4])
            rest = self._reidentify(new, emb_new)
        for k in rest:
            track = _Track(self._next_id, new[k, :4].copy(), float(new[k, 4]))
            if emb_new is not None:
                self._add_features(track, emb_new[k])
            self._next_id += 1
            self._active.append(track)
        for tr in self._inactive:
            tr.inactive_for += 1
        self._inactive = [tr for tr in self._inactive if tr.inactive_for <= self.inactive_patience]
        self._previous_gray = gray
        return np.array([[tr.tid, *tr.box] for tr in self._active], dtype=np.float64).reshape(-1, 5)
