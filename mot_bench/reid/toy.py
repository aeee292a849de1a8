"""Procedural person patches for tests, benchmarks and smoke runs that need no dataset on disk.

Each identity has a fixed torso / legs / head colour and a stripe pattern; each sample adds a small
shift, a brightness change and pixel noise. Easy enough that a few epochs separate identities, hard
enough that an untrained network does not.
"""
from __future__ import annotations

import numpy as np

from mot_bench.data.patches import PatchSet
from mot_bench.reid.models import PATCH_HEIGHT, PATCH_WIDTH


def toy_patches(n_ids: int = 8, per_id: int = 20, n_cams: int = 2, seed: int = 0, noise: float = 12.0) -> PatchSet:
    """``n_ids * per_id`` patches (uint8, 64x48 RGB); sample j of an identity is on camera/day j % n_cams."""
    rng = np.random.default_rng(seed)
    h, w = PATCH_HEIGHT, PATCH_WIDTH
    look = rng.integers(30, 226, size=(n_ids, 3, 3))  # head, torso, legs colours per identity
    stripes = rng.integers(0, 3, size=n_ids)  # 0: none, 1: horizontal torso stripes, 2: vertical
    patches = np.empty((n_ids * per_id, h, w, 3), dtype=np.uint8)
    pids = np.repeat(np.arange(1, n_ids + 1, dtype=np.int64), per_id)
    cams = np.tile(np.arange(per_id, dtype=np.int64) % n_cams, n_ids)
    yy, xx = np.mgrid[0:h, 0:w]
    for i in range(n_ids * per_id):
        c = i // per_id
        img = np.empty((h, w, 3), dtype=np.float64)
        img[:] = rng.integers(60, 140, size=3)  # background
        dy, dx = rng.integers(-3, 4, size=2)
        body = (xx >= 12 + dx) & (xx < 36 + dx)
        head = body & (yy >= 2 + dy) & (yy < 14 + dy) & (xx >= 18 + dx) & (xx < 30 + dx)
        torso = body & (yy >= 14 + dy) & (yy < 38 + dy)
        legs = body & (yy >= 38 + dy) & (yy < 62 + dy)
        img[head], img[torso], img[legs] = look[c, 0], look[c, 1], look[c, 2]
        if stripes[c] == 1:
            img[torso & ((yy // 4) % 2 == 0)] *= 0.5
        elif stripes[c] == 2:
            img[torso & ((xx // 4) % 2 == 0)] *= 0.5
        img = img * rng.uniform(0.85, 1.15) + rng.normal(0.0, noise, size=img.shape)
        patches[i] = np.clip(img, 0, 255).astype(np.uint8)
    return PatchSet(patches, pids, cams, day=np.array([f"day{k}" for k in cams]))
