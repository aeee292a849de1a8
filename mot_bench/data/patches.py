"""Re-identification patch sets: crops of ground-truth boxes, Market-1501-style folders, and an ``.npz`` cache.

Patches are ``uint8`` RGB arrays of height 64 and width 48 (thesis 6.2.1.3: boxes "scaled to patches of
dimension (48, 64, 3)", width x height). Camera ids: one camera per *video* (the index of the sequence in
the dataset's sorted sequence names), so the standard re-ID exclusion of gallery samples with the same person
AND the same camera drops same-video matches only.
"""
from __future__ import annotations

import io
import math
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from mot_bench.data.sequence import Dataset, Sequence
from mot_bench.errors import ConfigError, DatasetFormatError
from mot_bench.io import atomic_open, write_bytes_atomic

PATCH_SIZE = (64, 48)  # (height, width)
PATCH_NAME = re.compile(r"([-\d]+)_c(\d+)")  # PROTOCOL.md's ([-\d]+)_c(\d), widened to multi-digit cameras
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
CUHK03_PARTS = ("bounding_box_train", "bounding_box_test", "query")
NPZ_FORMAT = 1


def crop_patch(frame: np.ndarray, box: Iterable[float], size: tuple[int, int] = PATCH_SIZE) -> np.ndarray:
    """Crop box ``x, y, w, h`` from ``frame`` and resize it to ``size`` (height, width).

    The box is rounded to whole pixels (at least 1x1). Parts outside the frame are filled by replicating the
    border pixels (no black bars for a network to learn from). Areas shrink with ``INTER_AREA`` (no aliasing),
    grow with ``INTER_LINEAR``. A box with a non-finite or non-positive size, or lying wholly outside the
    frame, is an error.
    """
    x, y, w, h = (float(v) for v in box)
    if not all(math.isfinite(v) for v in (x, y, w, h)) or w <= 0 or h <= 0:
        raise DatasetFormatError(f"cannot crop degenerate box x={x:g} y={y:g} w={w:g} h={h:g}")
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"frame must be (H, W, 3), got shape {frame.shape}")
    fh, fw = frame.shape[:2]
    x0, y0 = int(round(x)), int(round(y))
    x1, y1 = max(x0 + 1, int(round(x + w))), max(y0 + 1, int(round(y + h)))
    cx0, cy0, cx1, cy1 = max(x0, 0), max(y0, 0), min(x1, fw), min(y1, fh)
    if cx0 >= cx1 or cy0 >= cy1:
        raise DatasetFormatError(f"box x={x:g} y={y:g} w={w:g} h={h:g} lies outside the {fw}x{fh} frame")
    import cv2  # here, not at the top: importing this module (train/ood --help read its constants) needs no OpenCV

    crop = frame[cy0:cy1, cx0:cx1]
    if (cx0, cy0, cx1, cy1) != (x0, y0, x1, y1):
        crop = cv2.copyMakeBorder(crop, cy0 - y0, y1 - cy1, cx0 - x0, x1 - cx1, cv2.BORDER_REPLICATE)
    out_h, out_w = int(size[0]), int(size[1])
    if crop.shape[0] == out_h and crop.shape[1] == out_w:
        return np.ascontiguousarray(crop, dtype=np.uint8)
    shrink = crop.shape[0] >= out_h and crop.shape[1] >= out_w
    return cv2.resize(crop, (out_w, out_h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


@dataclass
class PatchSet:
    """N patches with person id and camera id, and optionally where each came from."""

    patches: np.ndarray  # uint8 (N, 64, 48, 3) RGB
    pids: np.ndarray  # int64 (N,)
    cams: np.ndarray  # int64 (N,)
    sequence: np.ndarray | None = None  # str (N,)
    frame: np.ndarray | None = None  # int64 (N,)
    day: np.ndarray | None = None  # str (N,)

    def __post_init__(self) -> None:
        self.patches = np.asarray(self.patches, dtype=np.uint8)
        if self.patches.ndim != 4 or self.patches.shape[3] != 3:
            raise ValueError(f"patches must be (N, H, W, 3), got shape {self.patches.shape}")
        n = self.patches.shape[0]
        self.pids = self._column(self.pids, np.int64, n, "pids")
        self.cams = self._column(self.cams, np.int64, n, "cams")
        if self.sequence is not None:
            self.sequence = self._column(self.sequence, np.str_, n, "sequence")
        if self.frame is not None:
            self.frame = self._column(self.frame, np.int64, n, "frame")
        if self.day is not None:
            self.day = self._column(self.day, np.str_, n, "day")

    @staticmethod
    def _column(values: object, dtype: type, n: int, name: str) -> np.ndarray:
        arr = np.asarray(values, dtype=dtype).reshape(-1)
        if arr.shape[0] != n:
            raise ValueError(f"{name} has {arr.shape[0]} values for {n} patches")
        return arr

    def __len__(self) -> int:
        return int(self.patches.shape[0])

    @classmethod
    def empty(cls, size: tuple[int, int] = PATCH_SIZE) -> "PatchSet":
        return cls(np.zeros((0, size[0], size[1], 3), np.uint8), np.zeros(0), np.zeros(0))

    def select(self, index: np.ndarray) -> "PatchSet":
        """The patches at ``index`` (a boolean mask or integer indices)."""
        idx = np.asarray(index)
        pick = (lambda a: None if a is None else a[idx])
        return PatchSet(self.patches[idx], self.pids[idx], self.cams[idx],
                        pick(self.sequence), pick(self.frame), pick(self.day))

    @classmethod
    def concat(cls, sets: list["PatchSet"]) -> "PatchSet":
        """One PatchSet of all ``sets`` in order (optional columns kept only when every set has them)."""
        if not sets:
            return cls.empty()

        def join(name: str) -> np.ndarray | None:
            cols = [getattr(s, name) for s in sets]
            return None if any(c is None for c in cols) else np.concatenate(cols)

        return cls(np.concatenate([s.patches for s in sets]), np.concatenate([s.pids for s in sets]),
                   np.concatenate([s.cams for s in sets]), join("sequence"), join("frame"), join("day"))

    def equals(self, other: "PatchSet") -> bool:
        def same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
            return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))

        return all(same(getattr(self, n), getattr(other, n))
                   for n in ("patches", "pids", "cams", "sequence", "frame", "day"))


# -- extraction from annotated sequences ------------------------------------------------------------------------
def _evenly(indices: np.ndarray, limit: int | None) -> np.ndarray:
    """At most ``limit`` of ``indices`` (frame-ordered), evenly spaced and always including the first."""
    if limit is None or len(indices) <= limit:
        return indices
    pick = np.unique(np.floor(np.arange(limit) * (len(indices) / limit)).astype(np.int64))
    return indices[pick]


def _select_rows(seq: Sequence, every: int, min_visibility: float, cap: int | None) -> np.ndarray:
    """GT row indices to crop from ``seq``, ordered by (frame, row); decided from annotations only."""
    gt = seq.gt
    if gt is None or len(gt) == 0:
        return np.zeros(0, dtype=np.int64)
    ok = gt.evaluated & (gt.ids >= 0) & ((gt.frames - 1) % every == 0) & (gt.visibility >= min_visibility)
    ok &= (gt.boxes[:, 2] > 0) & (gt.boxes[:, 3] > 0)
    x, y, w, h = gt.boxes.T
    ok &= (x + w > 0) & (y + h > 0) & (x < seq.info.width) & (y < seq.info.height)  # some pixel inside
    rows = np.flatnonzero(ok)
    rows = rows[np.lexsort((rows, gt.frames[rows]))]
    if cap is not None:
        chosen = [_evenly(rows[gt.ids[rows] == pid], cap) for pid in np.unique(gt.ids[rows])]
        rows = np.concatenate(chosen) if chosen else rows[:0]
        rows = rows[np.lexsort((rows, gt.frames[rows]))]
    return rows


def extract_patches(
    source: Dataset | Iterable[Sequence],
    every: int = 1,
    min_visibility: float = 0.0,
    max_per_identity_per_sequence: int | None = None,
    sequences: Iterable[str] | None = None,
    size: tuple[int, int] = PATCH_SIZE,
) -> PatchSet:
    """Crop the evaluated GT boxes of every annotated sequence that has frames.

    Rows kept: evaluated, identity >= 0, frame ``1, 1+every, 1+2*every, ...``, visibility >= ``min_visibility``,
    some pixel inside the frame; then at most ``max_per_identity_per_sequence`` per identity and sequence,
    evenly spaced in time. ``sequences`` restricts to those names; camera ids stay the index in the full
    source's sorted names. Identities of per-sequence-id datasets (MOT, VisDrone) are renumbered
    ``sequence_index * 100000 + id`` so that two videos' id 1 stay different people. Each frame is decoded once,
    in increasing order. Deterministic.
    """
    from mot_bench.data.splits import identities_are_global, sequence_day

    if every < 1:
        raise ConfigError(f"every must be >= 1, not {every}")
    if max_per_identity_per_sequence is not None and max_per_identity_per_sequence < 1:
        raise ConfigError(f"max_per_identity_per_sequence must be >= 1, not {max_per_identity_per_sequence}")
    if isinstance(source, Dataset):
        all_seqs = {s.name: s for s in source}
        global_ids = identities_are_global(source)
    else:
        all_seqs = {s.name: s for s in source}
        global_ids = all(s.info.dataset in ("pdestre", "synthetic") for s in all_seqs.values())
    names = sorted(all_seqs)
    cam_of = {name: i for i, name in enumerate(names)}
    wanted = names if sequences is None else sorted(set(sequences))
    missing = [n for n in wanted if n not in all_seqs]
    if missing:
        raise ConfigError(f"unknown sequence(s) {', '.join(missing)}; known: {', '.join(names)}")
    parts: list[PatchSet] = []
    for name in wanted:
        seq = all_seqs[name]
        if not seq.has_frames or seq.gt is None:
            continue
        rows = _select_rows(seq, every, min_visibility, max_per_identity_per_sequence)
        if len(rows) == 0:
            continue
        gt = seq.gt
        out = np.empty((len(rows), size[0], size[1], 3), dtype=np.uint8)
        current, image = -1, None
        for i, r in enumerate(rows):
            f = int(gt.frames[r])
            if f != current:
                image, current = seq.frame(f), f
            out[i] = crop_patch(image, gt.boxes[r], size)
        pids = gt.ids[rows].astype(np.int64)
        if not global_ids:
            pids = cam_of[name] * 100000 + pids
        n = len(rows)
        parts.append(PatchSet(out, pids, np.full(n, cam_of[name]), np.full(n, name),
                              gt.frames[rows], np.full(n, sequence_day(seq))))
    if not parts:
        empty = PatchSet.empty(size)
        return PatchSet(empty.patches, empty.pids, empty.cams, np.zeros(0, np.str_), np.zeros(0, np.int64),
                        np.zeros(0, np.str_))
    return PatchSet.concat(parts)


# -- Market-1501 / CUHK03-NP folders -----------------------------------------------------------------------------
def save_patch_folder(root: str | Path, patchset: PatchSet) -> list[Path]:
    """Write each patch as ``<pid:04d>_c<cam>_<n:06d>.png`` (n = index in the set) into ``root``."""
    import cv2

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    paths = []
    for n in range(len(patchset)):
        ok, data = cv2.imencode(".png", cv2.cvtColor(patchset.patches[n], cv2.COLOR_RGB2BGR))
        if not ok:
            raise DatasetFormatError("PNG encoding failed", root)
        path = root / f"{int(patchset.pids[n]):04d}_c{int(patchset.cams[n])}_{n:06d}.png"
        write_bytes_atomic(path, data.tobytes())
        paths.append(path)
    return paths


def load_patch_folder(folder: str | Path, size: tuple[int, int] = PATCH_SIZE) -> PatchSet:
    """Read a Market-1501 / CUHK03-NP style folder; names parsed by ``([-\\d]+)_c(\\d+)``, pid -1 skipped.

    Images are converted to RGB and resized to ``size`` (``INTER_AREA`` when shrinking). Files are read in
    sorted name order; ``sequence`` holds each file name.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetFormatError("patch folder does not exist" if not folder.exists() else "not a folder", folder)
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise DatasetFormatError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in patch folder", folder)
    import cv2

    patches, pids, cams, names = [], [], [], []
    for path in files:
        match = PATCH_NAME.match(path.name)
        if match is None:
            raise DatasetFormatError("file name does not start with <pid>_c<camera> (Market-1501 naming)", path)
        pid, cam = int(match.group(1)), int(match.group(2))
        if pid == -1:
            continue  # junk images in Market-1501
        image = cv2.imread(str(path), cv2.IMREAD_COLOR_RGB)
        if image is None:
            raise DatasetFormatError("cannot read image (unreadable or not an image)", path)
        if image.shape[:2] != tuple(size):
            shrink = image.shape[0] >= size[0] and image.shape[1] >= size[1]
            image = cv2.resize(image, (size[1], size[0]), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
        patches.append(image)
        pids.append(pid)
        cams.append(cam)
        names.append(path.name)
    if not patches:
        raise DatasetFormatError("every image in the folder has person id -1 (junk)", folder)
    return PatchSet(np.stack(patches), np.array(pids), np.array(cams), sequence=np.array(names))


def load_cuhk03_np(root: str | Path, variant: str = "detected") -> dict[str, PatchSet]:
    """CUHK03-NP ``{detected,labeled}/{bounding_box_train,bounding_box_test,query}`` as three PatchSets.

    ``root`` may be the CUHK03-NP folder or directly the variant folder.
    """
    if variant not in ("detected", "labeled"):
        raise ConfigError(f"CUHK03-NP variant must be 'detected' or 'labeled', not {variant!r}")
    root = Path(root)
    base = root if (root / CUHK03_PARTS[0]).is_dir() else root / variant
    if not base.is_dir():
        raise DatasetFormatError(f"no CUHK03-NP '{variant}' folder (expected {variant}/bounding_box_train ...)", root)
    return {part: load_patch_folder(base / part) for part in CUHK03_PARTS}


# -- npz cache ---------------------------------------------------------------------------------------------------
def save_patchset_npz(path: str | Path, patchset: PatchSet, compress: bool = False) -> None:
    """Write ``patchset`` as an ``.npz`` (atomically; uncompressed by default: training reloads it often)."""
    arrays: dict[str, np.ndarray] = {
        "format": np.array(NPZ_FORMAT, dtype=np.int64),
        "patches": patchset.patches, "pids": patchset.pids, "cams": patchset.cams,
    }
    for name in ("sequence", "frame", "day"):
        value = getattr(patchset, name)
        if value is not None:
            arrays[name] = value
    with atomic_open(path, "wb", encoding=None) as handle:
        (np.savez_compressed if compress else np.savez)(handle, **arrays)


def load_patchset_npz(path: str | Path) -> PatchSet:
    """Read a PatchSet written by :func:`save_patchset_npz`; pickled objects are refused."""
    path = Path(path)
    if not path.is_file():
        raise DatasetFormatError("patch cache does not exist", path)
    try:
        with np.load(path, allow_pickle=False) as data:
            keys = set(data.files)
            for key in ("format", "patches", "pids", "cams"):
                if key not in keys:
                    raise DatasetFormatError(f"not a patch cache: array {key!r} is missing", path)
            if int(data["format"]) != NPZ_FORMAT:
                raise DatasetFormatError(f"patch cache format {int(data['format'])} is not {NPZ_FORMAT}", path)
            cols = {k: data[k] for k in ("patches", "pids", "cams", "sequence", "frame", "day") if k in keys}
    except DatasetFormatError:
        raise
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, io.UnsupportedOperation) as exc:
        raise DatasetFormatError(f"cannot read patch cache: {exc}", path) from None
    if cols["patches"].dtype != np.uint8:
        raise DatasetFormatError(f"patches are {cols['patches'].dtype}, expected uint8", path)
    try:
        return PatchSet(**cols)
    except ValueError as exc:
        raise DatasetFormatError(f"inconsistent patch cache: {exc}", path) from None
