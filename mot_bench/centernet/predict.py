"""Running a trained network on whole frames: input checks, the working resolution
(:mod:`mot_bench.centernet.resolution`), padding to a multiple of 16, decoding, NMS, boxes back in frame pixels."""
from __future__ import annotations

import numpy as np
import torch

from mot_bench.centernet.decode import MIN_SCORE, NMS_IOU, TOP_K, nms, peaks
from mot_bench.centernet.model import PAD_MULTIPLE, CenterNetSmall
from mot_bench.centernet.resolution import Size, boxes_to_frame, to_working
from mot_bench.errors import ConfigError


def check_frames(frames: list[np.ndarray]) -> None:
    """RGB uint8 (H, W, 3) frames of one size, at least 8x8; anything else is a one-line ConfigError."""
    first = frames[0]
    for f in frames:
        if not isinstance(f, np.ndarray) or f.ndim != 3 or f.shape[2] != 3:
            shape = getattr(f, "shape", type(f).__name__)
            raise ConfigError(f"the detector needs RGB frames of shape (H, W, 3), got {shape}")
        if f.dtype != np.uint8:
            raise ConfigError(f"the detector needs uint8 frames, got {f.dtype}")
        if f.shape != first.shape:
            raise ConfigError(f"frames of one batch must share a size, got {first.shape} and {f.shape}")
    h, w = first.shape[:2]
    if h < 8 or w < 8:
        raise ConfigError(f"frame of {w}x{h} px is too small for the detector (at least 8x8)")


def frames_to_tensor(frames: list[np.ndarray]) -> torch.Tensor:
    """RGB uint8 (H, W, 3) frames of one size -> (B, 3, H', W') float in [0, 1], zero-padded right and bottom
    to multiples of 16. A frame of another dtype, channel count or size is a one-line ConfigError."""
    check_frames(frames)
    h, w = frames[0].shape[:2]
    ph, pw = -h % PAD_MULTIPLE, -w % PAD_MULTIPLE
    x = torch.from_numpy(np.stack(frames)).permute(0, 3, 1, 2).to(torch.float32).div_(255.0)
    if ph or pw:
        x = torch.nn.functional.pad(x, (0, pw, 0, ph))
    return x.contiguous()


class Predictor:
    """A network in eval mode plus its decoding settings and working size (``input_size``: (W, H) the frames are
    scaled to fit, None for their native size); ``__call__(frames)`` -> one (N, 5) array per frame, in the frames'
    own pixels."""

    def __init__(self, model: CenterNetSmall, min_score: float = MIN_SCORE, nms_iou: float = NMS_IOU,
                 top_k: int = TOP_K, input_size: Size | None = None) -> None:
        if not 0.0 <= min_score <= 1.0:
            raise ConfigError(f"min_score must be in [0, 1], got {min_score}")
        if not 0.0 < nms_iou <= 1.0:
            raise ConfigError(f"nms_iou must be in (0, 1] (1 = no NMS), got {nms_iou}")
        if top_k < 1:
            raise ConfigError(f"top_k must be >= 1, got {top_k}")
        self.model = model.eval()
        self.min_score, self.nms_iou, self.top_k = float(min_score), float(nms_iou), int(top_k)
        self.input_size = input_size

    def prepare(self, frames: list[np.ndarray]) -> tuple[list[np.ndarray], float]:
        """The frames at the working size (one size, so one scale) and that scale."""
        check_frames(frames)  # before any resize, so a bad frame is named as it came
        scaled = [to_working(f, self.input_size) for f in frames]
        return [f for f, _ in scaled], scaled[0][1]

    @torch.inference_mode()
    def dense(self, frames: list[np.ndarray]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The network's outputs on CPU for frames as given (already at the working size: :meth:`prepare`):
        heatmap logits (B, 1, h, w), log sizes and offsets (B, 2, h, w)."""
        device = next(self.model.parameters()).device
        heat, size, offset = self.model(frames_to_tensor(frames).to(device))
        return heat.cpu(), size.cpu(), offset.cpu()

    def decode(self, dense: tuple[torch.Tensor, torch.Tensor, torch.Tensor], scale: float = 1.0) -> list[np.ndarray]:
        """Dense outputs -> one (N, 5) ``x y w h score`` array per frame (peaks, then NMS), mapped back by
        ``scale`` (the working scale :meth:`prepare` used) to the frames' pixels."""
        dets = peaks(*dense, self.top_k, self.min_score)
        return [boxes_to_frame(nms(d, self.nms_iou), scale) for d in dets]

    def __call__(self, frames: list[np.ndarray]) -> list[np.ndarray]:
        if not frames:
            return []
        working, scale = self.prepare(frames)
        return self.decode(self.dense(working), scale)
