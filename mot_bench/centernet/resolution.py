"""The detector's working resolution: every frame is scaled, aspect kept, to fit the input size the network learned
at, and its boxes are mapped back to the frame's pixels (what YOLO pipelines call letterboxing; a fully
convolutional network needs no padding bars, only the multiple-of-16 padding of
:func:`mot_bench.centernet.predict.frames_to_tensor`).

Why: the network learns people at the pixel sizes of its training frames (the embedded benchmark's: 35-74 px at
640x360). Run at a 4K frame's native size, the same people are 6 times taller than anything it has seen (AP 0 on the
embedded benchmark upscaled to 3840x2160, at 0.3 fps and 1.8 GB), and memory grows with the frame. Scaled to the
working size first, a frame costs what a 640x360 frame costs plus its resize, whatever its size. Training scales its
frames the same way, so a model trained on 4K frames learns at its working size too.

The size is ``WxH`` (the box the frame must fit: scale ``min(W / w, H / h)``, up or down) or ``native`` (never
scaled). A frame whose scale is 1 is not touched, so a 640x360 frame at 640x360 gives the bits it gave before the
working resolution existed.
"""
from __future__ import annotations

import cv2
import numpy as np

from mot_bench.errors import ConfigError

NATIVE = "native"
#: the working size of checkpoints written before it was recorded: all were trained on the embedded benchmark's
#: default variant, whose frames are 640x360 (:func:`recorded_input_size`)
LEGACY_SYNTHETIC = "640x360"
Size = tuple[int, int]  # (width, height)


def parse_input_size(text: str, what: str = "input_size") -> Size | None:
    """``"WxH"`` -> (W, H); ``"native"`` -> None; anything else is a one-line ConfigError naming ``what``."""
    value = str(text).strip().lower()
    if value == NATIVE:
        return None
    parts = value.split("x")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise ConfigError(f"{what} must be WIDTHxHEIGHT (e.g. 640x360) or {NATIVE}, got {text!r}")
    w, h = int(parts[0]), int(parts[1])
    if w < 16 or h < 16:
        raise ConfigError(f"{what} must be at least 16x16, got {text!r}")
    return w, h


def format_input_size(size: Size | None) -> str:
    return NATIVE if size is None else f"{size[0]}x{size[1]}"


def working_scale(frame_wh: Size, size: Size | None) -> float:
    """The factor a ``frame_wh`` (width, height) frame is scaled by to fit ``size`` (1 for native)."""
    if size is None:
        return 1.0
    return min(size[0] / frame_wh[0], size[1] / frame_wh[1])


def working_shape(frame_wh: Size, size: Size | None) -> Size:
    """The (width, height) a ``frame_wh`` frame has at the working size (at least 1 px each way)."""
    scale = working_scale(frame_wh, size)
    return max(1, int(round(frame_wh[0] * scale))), max(1, int(round(frame_wh[1] * scale)))


def to_working(frame: np.ndarray, size: Size | None) -> tuple[np.ndarray, float]:
    """``frame`` at the working size and the scale used; the frame itself when the scale is 1. Down-scaling
    averages pixels (``INTER_AREA``, no aliasing), up-scaling interpolates (``INTER_LINEAR``)."""
    h, w = frame.shape[:2]
    target = working_shape((w, h), size)
    if target == (w, h):
        return frame, 1.0
    scale = working_scale((w, h), size)
    inter = cv2.INTER_AREA if scale < 1.0 else cv2.INTER_LINEAR
    return cv2.resize(frame, target, interpolation=inter), scale


def boxes_to_frame(boxes: np.ndarray, scale: float) -> np.ndarray:
    """``(N, >=4)`` ``x y w h ...`` boxes at the working size -> the frame's pixels (other columns kept)."""
    if scale == 1.0:
        return boxes
    out = np.array(boxes, dtype=np.float64, copy=True)
    out[:, :4] /= scale
    return out


def boxes_to_working(boxes: np.ndarray, scale: float) -> np.ndarray:
    """``(N, 4)`` boxes in the frame's pixels -> the working size's."""
    if scale == 1.0:
        return np.asarray(boxes, dtype=np.float64)
    return np.asarray(boxes, dtype=np.float64) * scale


def recorded_input_size(config: dict) -> Size | None:
    """A checkpoint's working size: the recorded one, else (written before it was recorded) 640x360 for a model
    trained on the embedded benchmark's default variant, else native (what such a checkpoint always ran at)."""
    if "input_size" in config:
        return parse_input_size(config["input_size"], "the checkpoint's input_size")
    meta = config.get("dataset_meta") or {}
    if config.get("dataset") == "synthetic" and meta.get("variant", "default") == "default":
        return parse_input_size(LEGACY_SYNTHETIC)
    return None
