"""The learned pedestrian detector's network: a small CNN with CenterNet-style heads at output stride 4.

Design (Zhou et al. 2019, "Objects as Points", section 4): one output map at stride 4 with three heads,
a per-pixel centre heatmap (sigmoid, one class: person), the box size ``w, h`` and the offset from the
heatmap cell to the box centre, each head a 3x3 conv + ReLU + 1x1 conv (the 3x3 made depthwise-separable here,
for speed); the heatmap's last bias starts at -2.19 (a prior of 0.1, as the paper's code initialises it).
The backbone is not one of the paper's (ResNet-18/101, DLA-34, Hourglass-104: far too slow for >= 15 fps on 2
CPU cores at 640x360); it is four strided 3x3 conv stages (strides 2, 4, 8, 16) of conv + batch norm + ReLU
and a feature-pyramid-style top-down path (Lin et al. 2017: 1x1 lateral convs, nearest-neighbour upsampling,
addition) back to stride 4, so a stride-4 cell sees the stride-16 context that a 75 px person needs.

The size head predicts log(w), log(h) (in cells; its bias starts at log 10) instead of CenterNet's raw sizes:
trained from scratch with Adam for a few hundred steps, a raw-size head (targets 5-25 cells) moved too slowly
(fold 0 pilot: validation AP@0.3 71 % but AP@0.5 25 % after 3 epochs, the boxes' sizes being off by ~3 cells),
while log sizes are well scaled from the first step (as in FCOS-style detectors' exp() size outputs).

Offsets here point from the peak's cell to the centre of the *full* box and are not limited to [0, 1): the peak
of a person cut by the frame border sits at the centre of the visible part (a cell inside the frame) while the
box, as annotated, extends beyond the frame (11 % of the embedded benchmark's evaluated boxes have their centre
outside the frame, so CenterNet's in-frame-centre assumption would lose them).
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from mot_bench.centernet.settings import PAD_MULTIPLE  # noqa: F401  (inputs: multiples of the deepest stride)

STRIDE = 4
HEATMAP_PRIOR_BIAS = -2.19  # sigmoid(-2.19) ~= 0.1 (CenterNet's code, after RetinaNet's prior initialisation)
SIZE_PRIOR_LOG = 2.3  # log(10 cells): a 40 px person, the start of the log-size head (ours)
WIDTHS = {"small": (16, 32, 64, 96, 48)}  # stem, stride 4, 8, 16, neck channels


def _cbr(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


def _head(c_in: int, c_mid: int, c_out: int) -> nn.Sequential:
    """CenterNet's head (3x3 conv, ReLU, 1x1 conv) with the 3x3 conv made depthwise-separable (MobileNet,
    Howard et al. 2017): the three full 3x3 heads at stride 4 cost more than the whole backbone on a CPU."""
    return nn.Sequential(nn.Conv2d(c_in, c_in, 3, 1, 1, groups=c_in), nn.Conv2d(c_in, c_mid, 1), nn.ReLU(inplace=True),
                         nn.Conv2d(c_mid, c_out, 1))


class CenterNetSmall(nn.Module):
    """RGB ``(B, 3, H, W)`` in [0, 1] (H, W multiples of 16) -> heatmap logits ``(B, 1, H/4, W/4)``,
    log size ``(B, 2, H/4, W/4)`` (log of w, h in stride-4 cells) and offset ``(B, 2, H/4, W/4)`` (cells)."""

    def __init__(self, width: str = "small") -> None:
        super().__init__()
        if width not in WIDTHS:
            raise ValueError(f"width must be one of {', '.join(WIDTHS)}, got {width!r}")
        c1, c2, c3, c4, cn = WIDTHS[width]
        self.stem = _cbr(3, c1, 2)
        self.stage4 = nn.Sequential(_cbr(c1, c2, 2), _cbr(c2, c2))
        self.stage8 = nn.Sequential(_cbr(c2, c3, 2), _cbr(c3, c3))
        self.stage16 = nn.Sequential(_cbr(c3, c4, 2), _cbr(c4, c4), _cbr(c4, c4))
        self.lat16 = nn.Conv2d(c4, cn, 1)
        self.lat8 = nn.Conv2d(c3, cn, 1)
        self.lat4 = nn.Conv2d(c2, cn, 1)
        self.smooth = _cbr(cn, cn)
        self.heatmap = _head(cn, cn, 1)
        self.size = _head(cn, cn, 2)
        self.offset = _head(cn, cn, 2)
        nn.init.constant_(self.heatmap[-1].bias, HEATMAP_PRIOR_BIAS)
        nn.init.constant_(self.size[-1].bias, SIZE_PRIOR_LOG)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = (x - 0.5) / 0.25
        f4 = self.stage4(self.stem(x))
        f8 = self.stage8(f4)
        f16 = self.stage16(f8)
        p = self.lat16(f16)
        p = F.interpolate(p, size=f8.shape[-2:], mode="nearest") + self.lat8(f8)
        p = F.interpolate(p, size=f4.shape[-2:], mode="nearest") + self.lat4(f4)
        p = self.smooth(p)
        return self.heatmap(p), self.size(p), self.offset(p)
