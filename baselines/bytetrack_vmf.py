"""ByteTrack with appearance, BoT-SORT style (Aharon et al. 2022): the fold's vMF tracking encoder's embeddings, an
exponential moving average of each track's, and appearance fused with the IoU cost in the first association.

Written as a user writes a tracker: a subclass of the bundled ByteTrack through its documented steps and the public
building blocks of :mod:`mot_bench.toolkit` (no private name, no copied code). Fusion rules: ``min`` (BoT-SORT's:
the appearance cost 1 - cos counts only where it is below ``appearance_thresh`` and the boxes overlap, IoU cost
below ``proximity_thresh``; the pair's cost is the smaller of the two) and ``weighted`` (``appearance_weight`` x
appearance + the rest x IoU cost, the appearance cost gated the same way). How the defaults were chosen, on fold 0's
validation split only (every setting tried): docs/bytetrack-vmf-validation.md.
"""
from __future__ import annotations

import numpy as np

from baselines.bytetrack import ByteTrackTracker, STrack
from mot_bench.data.sequence import SequenceInfo
from mot_bench.toolkit import EmbeddingCache, embed_boxes, fold_encoder

FUSIONS = ("min", "weighted")


class ByteTrackVMFTracker(ByteTrackTracker):
    """ByteTrack + the fold's vMF appearance (BoT-SORT's fusion, EMA 0.9 of each track's embedding).

    Parameters beyond ByteTrack's: ``encoder`` (a committed tracking encoder, "vmf", of the fold the sequence is
    played in, or a checkpoint folder), ``fusion`` (min | weighted), ``appearance_weight`` (weighted only),
    ``appearance_thresh`` (0.2; BoT-SORT's is 0.25) and ``proximity_thresh`` (0.5) gate the appearance cost, ``ema`` (0.9: a track's
    embedding moves by 1 - ema towards each matched detection's), ``embedding_cache`` (a folder: keep the
    embeddings of a sweep's identical detections), ``threads`` (the encoder's thread policy; 0 adapts).
    """

    needs_frames = True
    uses_fold = True  # the encoder is the fold's: each fold's cells are played

    def __init__(self, track_thresh: float = 0.5, low_thresh: float = 0.1, match_thresh: float = 0.8,
                 track_buffer: int = 30, fuse_score: bool = True, encoder: str = "vmf", fusion: str = "min",
                 appearance_weight: float = 0.5, appearance_thresh: float = 0.2, proximity_thresh: float = 0.5,
                 ema: float = 0.9, embedding_cache: str = "", threads: int = 0) -> None:
        if fusion not in FUSIONS or not 0.0 <= appearance_weight <= 1.0 or not 0.0 <= ema < 1.0:
            raise ValueError(f"fusion must be one of {', '.join(FUSIONS)}, appearance_weight in [0, 1], ema in [0, 1)")
        self.encoder_name, self.fusion, self.appearance_weight = encoder, fusion, float(appearance_weight)
        self.appearance_thresh, self.proximity_thresh, self.ema = float(appearance_thresh), float(proximity_thresh), float(ema)
        self.cache, self.threads, self.encoder, self.model_files = (EmbeddingCache(embedding_cache) if embedding_cache
                                                                     else None), int(threads), None, {}
        super().__init__(track_thresh, low_thresh, match_thresh, track_buffer, fuse_score)

    def reset(self, info: SequenceInfo | None) -> None:
        super().reset(info)
        self.info = info
        if info is not None and (self.encoder is None or self._fold != info.fold):
            self.encoder, self._fold = fold_encoder(info, self.encoder_name, "tracking", self.threads), info.fold
            self.model_files = {"encoder weights": self.encoder.weights_file}  # a run's cell key digests it

    def training_fingerprint(self) -> dict | None:
        return None if self.encoder is None else self.encoder.training_fingerprint()

    def prepare(self, high: list[STrack], low: list[STrack], frame: np.ndarray | None) -> None:
        dets = high + low
        if dets and frame is not None:
            where = (self.info.name, self.frame_id) if self.info is not None else None
            emb, _ = embed_boxes(self.encoder, frame, np.array([d.tlwh for d in dets]), self.cache, where)
            for d, e in zip(dets, emb):
                d.embedding = e  # zero for a box that cannot be cropped: no appearance evidence

    def association_cost(self, tracks: list[STrack], dets: list[STrack], stage: str) -> np.ndarray | None:
        if stage != "first":
            return None  # low-score boxes and unconfirmed tracks: IoU alone, as BoT-SORT
        iou_cost = self.iou_cost(tracks, dets, self.fuse_score)
        app = 1.0 - np.array([t.embedding for t in tracks]) @ np.array([d.embedding for d in dets]).T
        app = np.where((app > self.appearance_thresh) | (iou_cost > self.proximity_thresh), 1.0, app)
        if self.fusion == "min":
            return np.minimum(iou_cost, app)
        return self.appearance_weight * app + (1.0 - self.appearance_weight) * iou_cost

    def on_matched(self, track: STrack, det: STrack) -> None:
        if np.any(det.embedding):
            mixed = self.ema * track.embedding + (1.0 - self.ema) * det.embedding
            track.embedding = mixed / (np.linalg.norm(mixed) or 1.0)
