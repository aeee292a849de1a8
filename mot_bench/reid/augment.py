"""Seeded training augmentation: horizontal flip and small brightness/contrast jitter.

Every random draw comes from the ``torch.Generator`` passed in, so a run (and a resumed run) sees the
same augmented batches. Deliberately mild: hue stays, since clothing colour is identity evidence.
"""
from __future__ import annotations

import torch


def augment_batch(x: torch.Tensor, generator: torch.Generator, flip: bool = True, jitter: float = 0.2) -> torch.Tensor:
    """x: (B, 3, H, W) in [0, 1]. Flip with p=0.5; brightness and contrast factors in [1-j, 1+j]."""
    b = x.shape[0]
    flip_draw = torch.rand(b, generator=generator)
    factors = torch.rand(b, 2, generator=generator)
    out = x
    if flip:
        mask = flip_draw < 0.5
        out = torch.where(mask[:, None, None, None], out.flip(-1), out)
    if jitter > 0:
        brightness = (1.0 - jitter + 2.0 * jitter * factors[:, 0])[:, None, None, None]
        contrast = (1.0 - jitter + 2.0 * jitter * factors[:, 1])[:, None, None, None]
        mean = out.mean(dim=(1, 2, 3), keepdim=True)
        out = ((out - mean) * contrast + mean) * brightness
        out = out.clamp(0.0, 1.0)
    return out
