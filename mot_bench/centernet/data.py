"""Training and validation samples for the detector from a tracking fold's videos.

Training frames: every ``frame_step``-th annotated frame of the fold's learning videos, starting at offset
``epoch % frame_step`` so successive epochs see different frames. Each sample is one random crop with
CenterNet's augmentation (Zhou et al. 2019, section 4 "Training"; their code's defaults): random scale in
[0.6, 1.4], random crop position, horizontal flip with probability 0.5, and colour jitter of brightness,
contrast and saturation with strength 0.4 (their PCA lighting noise is left out). All draws come from a
generator seeded by (seed, epoch, sample), so a sample is the same whatever order or process makes it.
Positives are the evaluated GT rows (visibility >= the dataset's evaluation threshold); don't-care rows are
neither positive nor masked.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mot_bench.data.sequence import Dataset, Sequence

SCALE_RANGE = (0.6, 1.4)
COLOUR_STRENGTH = 0.4
FLIP_PROBABILITY = 0.5


@dataclass(frozen=True)
class FrameRef:
    sequence: str
    frame: int


def annotated_frames(seq: Sequence, step: int, offset: int = 0) -> list[int]:
    """Every ``step``-th frame of ``seq`` that has evaluated GT, from ``offset % step``."""
    assert seq.gt is not None
    frames = np.unique(seq.gt.frames[seq.gt.evaluated])
    return [int(f) for f in frames[offset % step::step]]


def frame_refs(dataset: Dataset, names: list[str], step: int, offset: int = 0) -> list[FrameRef]:
    return [FrameRef(n, f) for n in names for f in annotated_frames(dataset[n], step, offset)]


def decode_in_order(dataset: Dataset, refs: list[FrameRef], input_size: tuple[int, int] | None = None,
                    ) -> tuple[list[np.ndarray], list[float]]:
    """The frames of ``refs`` (in video, then frame order, as :func:`frame_refs` makes them), decoded up front and
    scaled to the working size (:mod:`mot_bench.centernet.resolution`; a 4K epoch is then no larger than a
    640x360 one), with each frame's scale: a video decodes (a synthetic one renders) fast forwards and slowly at
    random positions (fold 0: about 3 ms a frame in order, 60 ms shuffled), and an epoch visits its frames
    shuffled. An epoch's frames at the default ``--frame-step`` 7 take about 640 MB."""
    from mot_bench.centernet.resolution import to_working

    scaled = [to_working(dataset[r.sequence].frame(r.frame), input_size) for r in refs]
    return [f for f, _ in scaled], [k for _, k in scaled]


def sample_generator(seed: int, epoch: int, index: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(epoch), int(index)])))


def gt_boxes(seq: Sequence, frame: int) -> np.ndarray:
    assert seq.gt is not None
    rows = seq.gt.rows(frame)
    rows = rows[seq.gt.evaluated[rows]]
    return seq.gt.boxes[rows].copy()


def augmented_crop(image: np.ndarray, boxes: np.ndarray, crop_hw: tuple[int, int], rng: np.random.Generator,
                   augment: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """A ``crop_hw`` crop of the rescaled (and flipped, colour-jittered) image and its boxes in crop pixels.
    Where the rescaled image is smaller than the crop, the rest is zero (as the inference padding is)."""
    ch, cw = crop_hw
    h, w = image.shape[:2]
    s = float(rng.uniform(*SCALE_RANGE)) if augment else 1.0
    sh, sw = max(int(round(h * s)), 1), max(int(round(w * s)), 1)
    scaled = cv2.resize(image, (sw, sh), interpolation=cv2.INTER_LINEAR) if s != 1.0 else image
    y0 = int(rng.integers(0, sh - ch + 1)) if sh > ch else 0
    x0 = int(rng.integers(0, sw - cw + 1)) if sw > cw else 0
    crop = np.zeros((ch, cw, 3), dtype=np.uint8)
    part = scaled[y0:y0 + ch, x0:x0 + cw]
    crop[:part.shape[0], :part.shape[1]] = part
    b = boxes * s
    b[:, 0] -= x0
    b[:, 1] -= y0
    if augment and rng.random() < FLIP_PROBABILITY:
        crop = crop[:, ::-1].copy()
        b[:, 0] = cw - b[:, 0] - b[:, 2]
    if augment:
        crop = colour_jitter(crop, rng)
    return crop, b


def colour_jitter(image: np.ndarray, rng: np.random.Generator, strength: float = COLOUR_STRENGTH) -> np.ndarray:
    """Brightness, contrast and saturation, each scaled by 1 + U(-strength, strength), in a random order."""
    x = image.astype(np.float32)
    gray = x @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    factors = 1.0 + rng.uniform(-strength, strength, size=3)
    for which in rng.permutation(3):
        f = np.float32(factors[which])
        if which == 0:
            x = x * f
        elif which == 1:
            x = (x - gray.mean()) * f + gray.mean()
        else:
            x = gray[..., None] + (x - gray[..., None]) * f
        gray = x @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    return np.clip(x, 0, 255).astype(np.uint8)
