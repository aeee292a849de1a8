"""Unlabelled training patches from a detector's boxes: what a self-supervised encoder learns from on raw video.

A ``video:`` dataset has no ground truth, so its patches are crops of detections (HOG, a det file, ...),
taken every ``every`` frames (consecutive frames are near duplicates). The same crop hygiene as the GT
patches of :mod:`mot_bench.reid.data`: boxes mostly outside the frame are dropped (their border-replicated
padding would dominate the crop), as are boxes below ``min_height`` pixels or ``min_score``. Patch ids are
-1 (unknown); cameras are the sequence's index in the dataset's sorted names, as in ``extract_patches``.
"""
from __future__ import annotations

from typing import Any, Callable, Iterable

import numpy as np

from mot_bench.data.patches import PatchSet, crop_patch
from mot_bench.data.sequence import Dataset
from mot_bench.detector import detect_frames, frames_per_chunk
from mot_bench.errors import ConfigError, DatasetFormatError
from mot_bench.reid.data import MIN_INSIDE, inside_fraction

UNKNOWN_PID = -1
DEFAULT_EVERY = 10
DEFAULT_MIN_HEIGHT = 16.0


def _crops(image: np.ndarray, dets: np.ndarray, min_score: float, min_height: float,
           min_inside: float) -> list[np.ndarray]:
    """The usable boxes' crops of one frame (score, height, width, mostly inside it)."""
    h_img, w_img = image.shape[:2]
    keep = (dets[:, 4] >= min_score) & (dets[:, 3] >= min_height) & (dets[:, 2] >= 1.0)
    keep &= inside_fraction(dets[:, :4], w_img, h_img) >= min_inside
    return [crop_patch(image, box) for box in dets[keep, :4]]


def detector_patches(dataset: Dataset, detector: Any, every: int = DEFAULT_EVERY, seed: int = 0,
                     sequences: Iterable[str] | None = None, min_score: float = 0.0,
                     min_height: float = DEFAULT_MIN_HEIGHT, min_inside: float = MIN_INSIDE,
                     log: Callable[[str], None] | None = None) -> PatchSet:
    """Crops of ``detector``'s boxes on frames 1, 1 + every, ... of the chosen sequences (all by default)."""
    if every < 1:
        raise ConfigError(f"--every must be >= 1, got {every}")
    names = sorted(dataset.names())
    chosen = names if sequences is None else sorted(set(sequences))
    unknown = sorted(set(chosen) - set(names))
    if unknown:
        raise ConfigError(f"sequence {unknown[0]!r} is not in {dataset.spec!r}")
    parts: list[PatchSet] = []
    for name in chosen:
        seq = dataset.sequences[name]
        if not seq.has_frames:
            raise DatasetFormatError("detector patches need frames; this sequence has none", name)
        detector.reset(seq, seed)
        crops, frames = [], []
        sampled = list(range(1, int(seq.info.length) + 1, every))
        pixels = bool(getattr(detector, "needs_frames", False))
        chunk = frames_per_chunk(seq.info.width, seq.info.height)
        for start in range(0, len(sampled), chunk):
            numbers = sampled[start:start + chunk]
            images = [seq.frame(k) for k in numbers]
            found = detect_frames(detector, numbers, images if pixels else [None] * len(numbers))
            for k, image, dets in zip(numbers, images, found):
                crops_of_frame = _crops(image, dets, min_score, min_height, min_inside)
                crops.extend(crops_of_frame)
                frames.extend([k] * len(crops_of_frame))
        if log is not None:
            log(f"{name}: {len(crops)} detector patches from {len(range(1, int(seq.info.length) + 1, every))} frames")
        if crops:
            n = len(crops)
            parts.append(PatchSet(np.stack(crops), np.full(n, UNKNOWN_PID), np.full(n, names.index(name)),
                                  sequence=np.full(n, name), frame=np.asarray(frames)))
    patches = PatchSet.concat(parts)
    if len(patches) == 0:
        raise DatasetFormatError(
            "the detector found no usable box (score, size, inside the frame) on the sampled frames; "
            "try another --detector, --detector-param or a smaller --every", dataset.spec)
    return patches
