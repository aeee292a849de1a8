"""Procedural P-DESTRE look-alike: drone videos of walking people, rendered on demand.

Entry point :func:`load_synthetic`; the model and its parameters are described in docs/synthetic.md.
"""
from __future__ import annotations

from mot_bench.data.synthetic.config import GENERATOR_VERSION, VARIANTS, VariantConfig
from mot_bench.data.synthetic.dataset import default_cache_dir, ensure_built, load_synthetic, variant_dir
from mot_bench.data.synthetic.render import SyntheticFrames

__all__ = [
    "GENERATOR_VERSION", "VARIANTS", "VariantConfig", "SyntheticFrames", "default_cache_dir", "ensure_built",
    "load_synthetic", "variant_dir",
]
