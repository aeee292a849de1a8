"""Patches of one long-term re-ID fold: learning / gallery / query PatchSets, cached as ``.npz``.

Patches are cropped once per dataset (all sequences; :func:`mot_bench.data.patches.extract_patches`),
at most ``per_identity`` per identity and video, evenly spaced in time, and cached in
``<cache>/reid-patches/<name>.npz``. The cache name hashes the dataset kind and spec, its ground truth
(frames, ids, boxes of every sequence) and the extraction settings, so a changed dataset or setting is
a new file; rendering (synthetic) or decoding (video) happens only on a cache miss. The cache folder is
``dataset.meta["cache_dir"]`` or ``["cache_root"]`` (the synthetic variant folder) when the loader names one,
else ``$MOT_BENCH_CACHE``, else ``~/.cache/mot-bench``. Fold membership then comes from :func:`mot_bench.data.splits.reid_split` by
(identity, day) tracklet.

Crop hygiene (the same for every model): only GT rows with visibility >= ``MIN_VISIBILITY`` and at least
``MIN_INSIDE`` of the box inside the frame are cropped. Boxes cut by the frame edge are padded by border
replication in ``crop_patch``, which turns them into stripes, and mostly hidden people show the occluder:
neither shows the person whose label the patch carries.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mot_bench.data.patches import PatchSet, extract_patches, load_patchset_npz, save_patchset_npz
from mot_bench.data.cache import cache_root
from mot_bench.data.sequence import Dataset, Sequence
from mot_bench.data.splits import DEFAULT_PROTOCOL, ReidSplit, reid_split
from mot_bench.errors import ConfigError, DatasetFormatError

DEFAULT_PER_IDENTITY = 16  # patches per identity and video: consecutive frames are near duplicates
MIN_VISIBILITY = 0.5
MIN_INSIDE = 0.8
CACHE_VERSION = 2


@dataclass
class FoldPatches:
    """The three re-ID parts of one fold as PatchSets, and the split they came from."""

    learning: PatchSet
    gallery: PatchSet
    query: PatchSet
    split: ReidSplit
    cache_path: Path | None = None
    fingerprint: str = ""  # of the dataset's GT and the extraction settings (names the cache file)

    def counts(self) -> dict[str, int]:
        return {"learning": len(self.learning), "gallery": len(self.gallery), "query": len(self.query)}


def patch_cache_key(dataset: Dataset, every: int, per_identity: int | None) -> str:
    """A hash of what the patches depend on: kind, spec, GT of every sequence, extraction settings."""
    h = hashlib.sha256()
    h.update(f"v{CACHE_VERSION}|{dataset.kind}|{dataset.spec}|{every}|{per_identity}|{MIN_VISIBILITY}|{MIN_INSIDE}".encode())
    generator = dataset.meta.get("generator") or {}  # what generated data derives from (synthetic)
    for key in ("generator_version", "seed", "variant"):
        if key in generator:
            h.update(f"|{key}={generator[key]}".encode())
    for seq in sorted(dataset, key=lambda s: s.name):
        h.update(f"|{seq.name}|{seq.info.width}x{seq.info.height}|{seq.meta.get('day', '')}".encode())
        if seq.gt is not None:
            for arr in (seq.gt.frames, seq.gt.ids, seq.gt.boxes, seq.gt.evaluated, seq.gt.visibility):
                h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()[:20]


def inside_fraction(boxes: np.ndarray, width: int, height: int) -> np.ndarray:
    """Share of each x, y, w, h box's area that lies inside a width x height frame."""
    x, y, w, h = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).T
    iw = np.clip(np.minimum(x + w, width) - np.maximum(x, 0.0), 0.0, None)
    ih = np.clip(np.minimum(y + h, height) - np.maximum(y, 0.0), 0.0, None)
    return np.where((w > 0) & (h > 0), iw * ih / np.maximum(w * h, 1e-12), 0.0)


def croppable(dataset: Dataset, min_visibility: float = MIN_VISIBILITY, min_inside: float = MIN_INSIDE) -> Dataset:
    """A view of ``dataset`` whose GT keeps only rows worth cropping (sequences shared, GT filtered)."""
    sequences = {}
    for name, seq in dataset.sequences.items():
        gt = seq.gt
        if gt is not None and len(gt):
            keep = (gt.visibility >= min_visibility) & (inside_fraction(gt.boxes, seq.info.width, seq.info.height) >= min_inside)
            gt = gt.select(keep)
        sequences[name] = Sequence(seq.info, seq.frames, gt, seq.detections, seq.identities, seq.meta)
    return Dataset(dataset.spec, dataset.kind, sequences, dataset.root, dict(dataset.skipped), dict(dataset.meta))


def _cache_name(dataset: Dataset, fingerprint: str) -> str:
    kind = "".join(c if c.isalnum() else "-" for c in dataset.kind)
    return f"{kind}-{fingerprint}.npz"


def patch_cache_path(dataset: Dataset, every: int = 1, per_identity: int | None = DEFAULT_PER_IDENTITY) -> Path:
    """Where the patches of ``dataset`` with these settings are (or would be) cached."""
    return cache_root(dataset) / "reid-patches" / _cache_name(dataset, patch_cache_key(dataset, every, per_identity))


def dataset_patches(dataset: Dataset, every: int = 1, per_identity: int | None = DEFAULT_PER_IDENTITY,
                    use_cache: bool = True) -> tuple[PatchSet, Path | None]:
    """All GT patches of ``dataset`` (with ``day`` per patch), from the npz cache when it is there."""
    path = patch_cache_path(dataset, every, per_identity)
    if use_cache and path.is_file():
        try:
            patches = load_patchset_npz(path)
            if patches.day is not None:
                return patches, path
        except DatasetFormatError:
            pass  # a damaged cache is rebuilt below
    patches = extract_patches(croppable(dataset), every=every, max_per_identity_per_sequence=per_identity)
    if len(patches) == 0:
        raise DatasetFormatError("the dataset has no annotated frames to crop re-ID patches from", dataset.spec)
    if use_cache:
        try:
            save_patchset_npz(path, patches)
        except OSError:
            path = None  # a read-only cache location only costs speed
    return patches, path if use_cache else None


def fold_patches(dataset: Dataset, fold: int, protocol: str = DEFAULT_PROTOCOL, every: int = 1,
                 per_identity: int | None = DEFAULT_PER_IDENTITY, use_cache: bool = True) -> FoldPatches:
    """Learning / gallery / query patches of re-ID fold ``fold`` (tracklets from ``reid_split``)."""
    split = reid_split(dataset, fold, protocol)
    patches, path = dataset_patches(dataset, every, per_identity, use_cache)
    parts = {name: patches.select(split.mask(patches.pids, patches.day, name)) for name in ("learning", "gallery", "query")}
    for name in ("learning", "query"):
        if len(parts[name]) == 0:
            raise ConfigError(f"re-ID fold {fold} of {dataset.spec!r} has no {name} patches")
    return FoldPatches(parts["learning"], parts["gallery"], parts["query"], split, path,
                       patch_cache_key(dataset, every, per_identity))


def tracking_fold_learning(dataset: Dataset, fold: int, protocol: str = DEFAULT_PROTOCOL, every: int = 1,
                           per_identity: int | None = DEFAULT_PER_IDENTITY, use_cache: bool = True) -> PatchSet:
    """Patches of the *learning videos* of tracking fold ``fold``: what a tracker's encoder may train on.

    A tracker evaluated on a tracking fold's test videos must never have seen them, so its encoder is trained
    on that fold's learning videos only (not on a re-ID fold, whose tracklets span every video).
    """
    from mot_bench.data.splits import tracking_split

    videos = set(tracking_split(dataset, fold, protocol).learning)
    patches, _ = dataset_patches(dataset, every, per_identity, use_cache)
    if patches.sequence is None:
        raise DatasetFormatError("cached patches carry no sequence names; delete the cache and retry", dataset.spec)
    learning = patches.select(np.isin(patches.sequence, sorted(videos)))
    if len(learning) == 0:
        raise ConfigError(f"tracking fold {fold} of {dataset.spec!r} has no learning patches")
    return learning
