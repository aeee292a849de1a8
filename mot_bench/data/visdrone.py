"""VisDrone2019-MOT: annotations, result files and the ``visdrone:PATH`` dataset, read as a *pedestrian* benchmark.

Layout: ``root/sequences/<seq>/0000001.jpg ...`` and ``root/annotations/<seq>.txt``. Every line (annotation
and result alike) is ``frame,target_id,left,top,width,height,score,category,truncation,occlusion``.

How ground-truth rows become a :class:`~mot_bench.data.sequence.GroundTruth` (decisions of this project):
- category 1 (*pedestrian*) with score 1: evaluated. The official VisDrone MOT toolkit evaluates the class
  "pedestrian" only (with car, bus, truck, van); category 2 (*people*: sitting, riding, ...) is not scored.
- category 2 rows, and category 1 rows with score 0 ("ignored" by VisDrone): distractors, i.e. not scored,
  and a tracker box matched to one is removed before scoring (so tracking a cyclist is not a false positive).
- categories 0 (ignored region) and 11 (others): ``ignore_regions`` rows ``frame, x, y, w, h``.
- categories 3-10 (vehicles): dropped.
- visibility from the occlusion column, as the middle of each VisDrone occlusion band:
  0 (0 % occluded) -> 1.0, 1 (1-50 %) -> 0.75, 2 (50-100 %) -> 0.25.
- ``classes`` keeps the VisDrone category; ``attributes`` keeps ``truncation`` and ``occlusion``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Collection, Iterable

import numpy as np

from mot_bench.data.sequence import Dataset, GroundTruth, Sequence, SequenceInfo, Tracks
from mot_bench.errors import DatasetFormatError
from mot_bench.io import write_text_atomic

VISDRONE_FPS = 30.0
EVALUATED_CATEGORIES = frozenset({1})
DISTRACTOR_CATEGORIES = frozenset({2})
IGNORE_REGION_CATEGORIES = frozenset({0, 11})
CATEGORY_NAMES = {
    0: "ignored region", 1: "pedestrian", 2: "people", 3: "bicycle", 4: "car", 5: "van", 6: "truck",
    7: "tricycle", 8: "awning-tricycle", 9: "bus", 10: "motor", 11: "others",
}
OCCLUSION_VISIBILITY = {0: 1.0, 1: 0.75, 2: 0.25}
N_COLUMNS = 10
_MAX_INT = 2.0**53  # integers above this are not exact in float64 (as in mot.py and pdestre.py)


def _int_field(text: str, name: str, path: Path, line: int) -> int:
    try:
        value = float(text)
    except ValueError:
        raise DatasetFormatError(f"{name} {text!r} is not a number", path, line) from None
    if not math.isfinite(value) or value != int(value):
        raise DatasetFormatError(f"{name} {text!r} is not an integer", path, line)
    if abs(value) > _MAX_INT:  # would not fit the int64 columns (found by fuzz/fuzz_annotations.py)
        raise DatasetFormatError(f"{name} {text!r} is out of range (|value| > 2**53)", path, line)
    return int(value)


def _float_field(text: str, name: str, path: Path, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DatasetFormatError(f"{name} {text!r} is not a number", path, line) from None
    if not math.isfinite(value):
        raise DatasetFormatError(f"{name} {text!r} is not finite", path, line)
    return value


def _rows(path: Path) -> Iterable[tuple[int, list[str]]]:
    """(line number, fields) of every non-blank line; exactly 10 comma-separated fields (a trailing comma ok)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DatasetFormatError("file does not exist", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetFormatError(f"cannot read file: {exc}", path) from None
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped:
            continue
        fields = [f.strip() for f in stripped.split(",")]
        if len(fields) == N_COLUMNS + 1 and fields[-1] == "":
            fields.pop()
        if len(fields) != N_COLUMNS:
            raise DatasetFormatError(
                f"expected {N_COLUMNS} comma-separated fields "
                "(frame,target_id,left,top,width,height,score,category,truncation,occlusion), "
                f"got {len(fields)}",
                path, number,
            )
        yield number, fields


def _parse_common(fields: list[str], path: Path, line: int) -> tuple[int, int, list[float], int]:
    frame = _int_field(fields[0], "frame", path, line)
    if frame < 1:
        raise DatasetFormatError(f"frame {frame} is below 1 (frames start at 1)", path, line)
    target = _int_field(fields[1], "target_id", path, line)
    box = [_float_field(fields[i], n, path, line) for i, n in zip(range(2, 6), ("left", "top", "width", "height"))]
    if box[2] <= 0 or box[3] <= 0:
        raise DatasetFormatError(f"box size {box[2]:g}x{box[3]:g} is not positive", path, line)
    category = _int_field(fields[7], "category", path, line)
    if category not in CATEGORY_NAMES and category != -1:
        raise DatasetFormatError(f"category {category} is not a VisDrone category (0..11)", path, line)
    return frame, target, box, category


def read_visdrone_annotation(path: str | Path) -> GroundTruth:
    """Parse a VisDrone-MOT annotation file into pedestrian ground truth (see the module docstring)."""
    path = Path(path)
    frames: list[int] = []
    ids: list[int] = []
    boxes: list[list[float]] = []
    visibility: list[float] = []
    evaluated: list[bool] = []
    distractor: list[bool] = []
    classes: list[int] = []
    truncation: list[int] = []
    occlusion: list[int] = []
    regions: list[list[float]] = []
    seen: dict[tuple[int, int], int] = {}
    for line, fields in _rows(path):
        frame, target, box, category = _parse_common(fields, path, line)
        if category == -1:
            raise DatasetFormatError("category -1 is only valid in result files", path, line)
        score = _int_field(fields[6], "score", path, line)
        if score not in (0, 1):
            raise DatasetFormatError(f"ground-truth score {score} must be 0 (ignored) or 1 (evaluated)", path, line)
        trunc = _int_field(fields[8], "truncation", path, line)
        occl = _int_field(fields[9], "occlusion", path, line)
        if trunc not in (0, 1, 2):
            raise DatasetFormatError(f"truncation {trunc} must be 0, 1 or 2", path, line)
        if occl not in OCCLUSION_VISIBILITY:
            raise DatasetFormatError(f"occlusion {occl} must be 0, 1 or 2", path, line)
        if category in IGNORE_REGION_CATEGORIES:
            regions.append([float(frame), *box])
            continue
        if category not in EVALUATED_CATEGORIES and category not in DISTRACTOR_CATEGORIES:
            continue  # vehicles: not part of a pedestrian benchmark
        key = (frame, target)
        if key in seen:
            raise DatasetFormatError(
                f"target {target} appears twice in frame {frame} (first on line {seen[key]})", path, line
            )
        seen[key] = line
        is_evaluated = category in EVALUATED_CATEGORIES and score == 1
        frames.append(frame)
        ids.append(target)
        boxes.append(box)
        visibility.append(OCCLUSION_VISIBILITY[occl])
        evaluated.append(is_evaluated)
        distractor.append(not is_evaluated)
        classes.append(category)
        truncation.append(trunc)
        occlusion.append(occl)
    return GroundTruth(
        frames=np.array(frames, dtype=np.int64),
        ids=np.array(ids, dtype=np.int64),
        boxes=np.array(boxes, dtype=np.float64).reshape(-1, 4),
        visibility=np.array(visibility, dtype=np.float64),
        evaluated=np.array(evaluated, dtype=bool),
        distractor=np.array(distractor, dtype=bool),
        classes=np.array(classes, dtype=np.int64),
        ignore_regions=np.array(regions, dtype=np.float64).reshape(-1, 5),
        attributes={
            "truncation": np.array(truncation, dtype=np.int64),
            "occlusion": np.array(occlusion, dtype=np.int64),
        },
    )


def read_visdrone_results(path: str | Path, categories: Collection[int] | None = None) -> Tracks:
    """Parse a VisDrone-MOT result file into :class:`Tracks`.

    ``categories`` keeps only rows of those categories (e.g. ``{1}`` for a multi-class result file); ``None``
    keeps every row. Truncation and occlusion are -1 in result files and are checked to be integers only.
    """
    path = Path(path)
    keep = None if categories is None else {int(c) for c in categories}
    frames: list[int] = []
    ids: list[int] = []
    boxes: list[list[float]] = []
    scores: list[float] = []
    seen: dict[tuple[int, int], int] = {}
    for line, fields in _rows(path):
        frame, target, box, category = _parse_common(fields, path, line)
        score = _float_field(fields[6], "score", path, line)
        _int_field(fields[8], "truncation", path, line)
        _int_field(fields[9], "occlusion", path, line)
        if keep is not None and category not in keep:
            continue
        key = (frame, target)
        if key in seen:
            raise DatasetFormatError(
                f"track {target} appears twice in frame {frame} (first on line {seen[key]})", path, line
            )
        seen[key] = line
        frames.append(frame)
        ids.append(target)
        boxes.append(box)
        scores.append(score)
    return Tracks(
        frames=np.array(frames, dtype=np.int64),
        ids=np.array(ids, dtype=np.int64),
        boxes=np.array(boxes, dtype=np.float64).reshape(-1, 4),
        scores=np.array(scores, dtype=np.float64),
    )


def format_visdrone_results(tracks: Tracks, category: int = 1) -> str:
    """Result-file text of ``tracks`` in (frame, id) order; floats written exactly (``repr``), -1 for the
    truncation and occlusion columns as VisDrone asks of result files."""
    if category not in CATEGORY_NAMES:
        raise ValueError(f"category {category} is not a VisDrone category (0..11)")
    ordered = tracks.sorted()
    lines = []
    for f, i, box, s in zip(ordered.frames, ordered.ids, ordered.boxes, ordered.scores):
        x, y, w, h = (repr(float(v)) for v in box)
        lines.append(f"{int(f)},{int(i)},{x},{y},{w},{h},{float(s)!r},{category},-1,-1\n")
    return "".join(lines)


def read_evaluated_results(path: str | Path) -> Tracks:
    """A VisDrone-MOT (or MOTChallenge-style) result file's rows that ``mot-bench eval`` scores: pedestrian and
    unspecified-category rows."""
    return read_visdrone_results(path, categories={-1, 1})


def write_visdrone_results(path: str | Path, tracks: Tracks, category: int = 1) -> None:
    """Write ``tracks`` as a VisDrone-MOT result file (atomically)."""
    write_text_atomic(path, format_visdrone_results(tracks, category))


def _load_sequence(root: Path, folder: Path, annotations: Path | None) -> Sequence:
    from mot_bench.data.video import ImageFolderFrames

    frames = ImageFolderFrames(folder)
    name = folder.name
    gt = None
    meta: dict[str, str] = {"images": str(folder)}
    if annotations is not None:
        ann = annotations / f"{name}.txt"
        if not ann.is_file():
            raise DatasetFormatError("annotation file is missing for this sequence", ann)
        gt = read_visdrone_annotation(ann)
        last = int(gt.frames.max()) if len(gt) else 0
        if len(gt.ignore_regions):
            last = max(last, int(gt.ignore_regions[:, 0].max()))
        if last > len(frames):
            raise DatasetFormatError(
                f"annotations reach frame {last} but the sequence has {len(frames)} images", ann
            )
        meta["annotation"] = str(ann)
        from mot_bench.data.checks import note_unscorable

        note_unscorable(gt, ann)  # a sequence without pedestrians is valid VisDrone data: said, not refused
    info = SequenceInfo(
        name=name, fps=VISDRONE_FPS, width=frames.width, height=frames.height, length=len(frames),
        dataset="visdrone",
    )
    sources = {"frames": str(folder), **({"annotation": meta["annotation"]} if "annotation" in meta else {})}
    return Sequence(info=info, frames=frames, gt=gt, detections=None, meta=meta, sources=sources)


def load_visdrone(root: str | Path, skip_bad: bool = False) -> Dataset:
    """Load a VisDrone2019-MOT split folder (``sequences/`` and, when present, ``annotations/``).

    Without an ``annotations`` folder (test-challenge) the sequences have no ground truth. With
    ``skip_bad`` an unreadable sequence is recorded in ``Dataset.skipped`` and the others still load.
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetFormatError("VisDrone folder does not exist" if not root.exists() else "not a folder", root)
    seq_root = root / "sequences"
    if not seq_root.is_dir():
        raise DatasetFormatError("no 'sequences' folder (expected root/sequences/<seq>/0000001.jpg)", root)
    ann_root = root / "annotations"
    annotations = ann_root if ann_root.is_dir() else None
    folders = sorted(p for p in seq_root.iterdir() if p.is_dir())
    if not folders:
        raise DatasetFormatError("no sequence folders in 'sequences'", seq_root)
    from mot_bench.data.checks import load_each

    sequences, skipped = load_each(folders, lambda folder: _load_sequence(root, folder, annotations), skip_bad)
    if not sequences:
        raise DatasetFormatError(f"no readable sequence ({len(skipped)} skipped)", root)
    return Dataset(spec=f"visdrone:{root}", kind="visdrone", sequences=sequences, root=str(root), skipped=skipped)
