"""How the harness asks any detection source for several frames at once (the detector protocol itself is in
:mod:`mot_bench.detectors.base`).

Below the models on purpose: the learned encoders' patch extraction asks a detector for boxes too, and must not
climb to the detector plug-ins to do so.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from mot_bench.errors import PluginError

#: frames the harness hands :func:`detect_frames` at once, at most ...
FRAMES_AT_ONCE = 8
#: ... and at most this many bytes of pixels (but two frames), so memory stays bounded whatever the frame size:
#: 8 frames of 640x360 are 5.5 MB, 8 of 3840x2160 would be 200 MB
CHUNK_BYTES = 64 * 1024 * 1024


def frames_per_chunk(width: int, height: int) -> int:
    """How many ``width`` x ``height`` RGB frames the harness asks for at once (:data:`FRAMES_AT_ONCE` when the size
    is unknown, 0)."""
    if width <= 0 or height <= 0:
        return FRAMES_AT_ONCE
    return max(2, min(FRAMES_AT_ONCE, CHUNK_BYTES // (3 * width * height)))


def detect_frames(detector: Any, frame_numbers: Sequence[int], frames: Sequence[np.ndarray | None]) -> list[np.ndarray]:
    """``detector``'s ``(N, 5)`` boxes of each frame: its ``detect_frames`` where it has one, else ``detect`` per
    frame in order (any detector, a plain class included)."""
    if len(frame_numbers) != len(frames):
        raise ValueError(f"{len(frame_numbers)} frame numbers for {len(frames)} frames")
    batch = getattr(detector, "detect_frames", None)
    found = batch(list(frame_numbers), list(frames)) if batch is not None else [
        detector.detect(k, image) for k, image in zip(frame_numbers, frames)]
    out = [np.asarray(d, dtype=np.float64).reshape(-1, 5) for d in found]
    if len(out) != len(frames):
        raise PluginError(f"{type(detector).__name__}.detect_frames returned {len(out)} results for {len(frames)} frames")
    return out
