"""A seeded detector model built from ground truth: misses, false positives, box jitter and score noise.

It stands in for a trained detector (the thesis fine-tunes YOLOv4, which cannot be trained here) while
keeping what makes tracking hard: detections go missing under occlusion and for small people, duplicates
and clutter appear, boxes wobble. Every number is a parameter, so a user can sweep detector quality.
"""
from __future__ import annotations

import numpy as np

from mot_bench.data.sequence import Sequence
from mot_bench.detectors.base import Detector, sequence_rng
from mot_bench.errors import DatasetFormatError


class OracleDetector(Detector):
    """Ground truth through a seeded noise model (misses under occlusion, false positives, jitter).

    Per GT box (evaluated rows only) of visibility v and height h (pixels), the miss probability is
    ``miss_rate + occlusion_miss * (1 - v) ** 2`` plus ``small_miss`` when ``h < small_height``, capped at
    ``max_miss``; boxes with ``v < min_visibility`` are never detected. A detected box's centre moves by
    normal noise of std ``jitter`` x (w, h) and its size by ``jitter`` x (w, h) / 2. True-positive scores
    are ``0.55 + 0.4 * v`` plus normal noise of std ``score_noise``. False positives: a Poisson number per
    frame (mean ``fp_rate``), half of them displaced duplicates of a true box (double detections), half
    clutter of a plausible size anywhere in the frame, scored uniformly in [0.05, ``fp_max_score``].
    Output order is shuffled per frame (GT file order would leak identities). Defaults give roughly the
    recall/precision of a good modern pedestrian detector on aerial footage (~90% recall on visible people).
    """

    def __init__(
        self,
        miss_rate: float = 0.04,
        occlusion_miss: float = 0.6,
        small_height: float = 24.0,
        small_miss: float = 0.1,
        max_miss: float = 0.95,
        min_visibility: float = 0.1,
        jitter: float = 0.04,
        score_noise: float = 0.08,
        fp_rate: float = 1.0,
        fp_max_score: float = 0.7,
    ) -> None:
        for name, value in {
            "miss_rate": miss_rate, "occlusion_miss": occlusion_miss, "small_miss": small_miss,
            "max_miss": max_miss, "min_visibility": min_visibility,
        }.items():
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        for name, value in {"jitter": jitter, "score_noise": score_noise, "fp_rate": fp_rate,
                            "small_height": small_height}.items():
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        self.miss_rate = miss_rate
        self.occlusion_miss = occlusion_miss
        self.small_height = small_height
        self.small_miss = small_miss
        self.max_miss = max_miss
        self.min_visibility = min_visibility
        self.jitter = jitter
        self.score_noise = score_noise
        self.fp_rate = fp_rate
        self.fp_max_score = fp_max_score

    def reset(self, sequence: Sequence, seed: int = 0) -> None:
        if sequence.gt is None:
            raise DatasetFormatError("the oracle detector needs ground truth; this sequence has none", sequence.name)
        super().reset(sequence, seed)
        gt = sequence.gt
        self._gt = gt.select(gt.evaluated)
        heights = self._gt.boxes[:, 3]
        self._typical = np.median(self._gt.boxes[:, 2:4], axis=0) if len(self._gt) else np.array([20.0, 50.0])
        self._typical_spread = float(np.std(heights) / max(np.mean(heights), 1e-9)) if len(self._gt) else 0.2

    def detect(self, frame_number: int, frame: np.ndarray | None) -> np.ndarray:
        gt = self._gt
        rng = sequence_rng(self.seed, self.sequence.name, frame_number)
        rows = gt.rows(frame_number)
        boxes = gt.boxes[rows]
        vis = np.clip(gt.visibility[rows], 0.0, 1.0)
        n = len(rows)
        p_miss = self.miss_rate + self.occlusion_miss * (1.0 - vis) ** 2
        p_miss = p_miss + np.where(boxes[:, 3] < self.small_height, self.small_miss, 0.0)
        p_miss = np.minimum(p_miss, self.max_miss)
        u_miss = rng.random(n)
        noise = rng.normal(size=(n, 4))
        u_score = rng.normal(size=n)
        keep = (u_miss >= p_miss) & (vis >= self.min_visibility)
        wh = boxes[:, 2:4]
        centre = boxes[:, 0:2] + wh / 2 + noise[:, 0:2] * self.jitter * wh
        size = np.maximum(wh * (1.0 + noise[:, 2:4] * self.jitter / 2), 1.0)
        tp = np.column_stack([centre - size / 2, size, np.clip(0.55 + 0.4 * vis + self.score_noise * u_score, 0.01, 1.0)])
        tp = tp[keep]

        n_fp = int(rng.poisson(self.fp_rate)) if self.fp_rate > 0 else 0
        fps = np.zeros((n_fp, 5))
        width = self.sequence.info.width or 640
        height = self.sequence.info.height or 480
        for i in range(n_fp):
            if len(tp) and rng.random() < 0.5:  # double detection: a displaced, resized copy of a true box
                src = tp[rng.integers(len(tp))]
                w, h = src[2] * rng.uniform(0.6, 1.3), src[3] * rng.uniform(0.5, 1.2)
                x = src[0] + src[2] * rng.uniform(-0.5, 0.5)
                y = src[1] + src[3] * rng.uniform(-0.5, 0.5)
            else:  # clutter of a plausible pedestrian size
                scale = float(np.exp(rng.normal(0.0, self._typical_spread)))
                w, h = self._typical[0] * scale, self._typical[1] * scale
                x, y = rng.uniform(0, max(width - w, 1)), rng.uniform(0, max(height - h, 1))
            fps[i] = (x, y, max(w, 2.0), max(h, 2.0), rng.uniform(0.05, self.fp_max_score))
        dets = np.concatenate([tp, fps]) if n_fp else tp
        return dets[rng.permutation(len(dets))]
