"""Where mot-bench keeps what it makes once and reuses: ``$MOT_BENCH_CACHE``, else ``~/.cache/mot-bench``.

The embedded benchmark is built there (``synthetic/<variant>-seed<seed>-v<version>``), and each dataset's derived
files (re-ID patches, cached detections) go under :func:`cache_root`: the folder its loader names (the synthetic
variant's own folder), else the default one. On a cluster, point ``$MOT_BENCH_CACHE`` at a shared file system, or
let each node build its own from the benchmark's seed.
"""
from __future__ import annotations

import os
from pathlib import Path

from mot_bench.data.sequence import Dataset

CACHE_ENV = "MOT_BENCH_CACHE"


def default_cache_dir() -> Path:
    env = os.environ.get(CACHE_ENV)
    return Path(env).expanduser() if env else Path.home() / ".cache" / "mot-bench"


def cache_root(dataset: Dataset) -> Path:
    """The folder for files derived from ``dataset``: its loader's (``meta["cache_dir"]`` / ``["cache_root"]``), else
    :func:`default_cache_dir`."""
    explicit = dataset.meta.get("cache_dir") or dataset.meta.get("cache_root")
    return Path(explicit) if explicit else default_cache_dir()
