"""P-DESTRE annotations and datasets: reader, writer and folder loader.

Layout (PROTOCOL.md): ``<root>/videos/<seq>.MP4`` and ``<root>/annotation/<seq>.txt``, one comma-separated
row per (frame, identity) with at least 25 columns, frames numbered from 1. Column numbers below are the
0-based ones of PROTOCOL.md; error messages also name the column, 1-based, as an editor shows it.

=====  =========================================================================================
0      frame (integer >= 1)
1      identity (integer >= 0; -1 marks a distractor row, which is dropped)
2, 3   x, y of the box's top-left corner (pixels; may be negative for boxes leaving the frame)
4, 5   box size, in ``wh_order``: "wh" (default) width then height, or "hw"
6      mot-bench extension: visibility in [0, 1] (real files hold -1 = not given -> 1.0)
7      mot-bench extension: flag, bit 0 evaluated, bit 1 distractor (-1 = not given -> evaluated)
8, 9   ignored (-1 in practice)
10-24  soft biometrics as integers: 10 gender, 16 hairstyle, 20 head accessories, 21 upper body,
       22 lower body, 23 feet, 24 accessories; 11-15 and 17-19 kept raw as ``attr_11`` ...
=====  =========================================================================================

Why ``wh`` is the default: P-DESTRE rows are MOTChallenge-shaped (frame, id, left, top, size...) and
MOTChallenge writes width before height; third-party loaders disagree (PROTOCOL.md), so the order is an
option and :func:`check_wh_order` flags a likely swap against the video's frame size.

Columns 6 and 7 are slots that real P-DESTRE files fill with -1. mot-bench writes its per-row visibility
and evaluation flag there so that a GroundTruth survives write -> read exactly (the synthetic benchmark
relies on it); a value outside the documented range is read as "not given", so real files load unchanged.

An empty annotation file (or one of blank lines only) is a sequence with zero boxes, not an error: a
video in which nobody was annotated is valid data. Blank lines anywhere are skipped.
"""
from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import Iterable

import numpy as np

from mot_bench.data.checks import shown
from mot_bench.data.sequence import Dataset, GroundTruth, IdentityMeta, Sequence, SequenceInfo
from mot_bench.errors import DatasetFormatError
from mot_bench.io import write_text_atomic

log = logging.getLogger(__name__)

N_COLUMNS = 25
DEFAULT_FPS = 30.0
WH_ORDERS = ("wh", "hw")

#: P-DESTRE column -> attribute name in :attr:`GroundTruth.attributes`.
ATTRIBUTE_COLUMNS: dict[int, str] = {
    10: "gender",
    11: "attr_11",
    12: "attr_12",
    13: "attr_13",
    14: "attr_14",
    15: "attr_15",
    16: "hairstyle",
    17: "attr_17",
    18: "attr_18",
    19: "attr_19",
    20: "head_accessories",
    21: "upper_body",
    22: "lower_body",
    23: "feet",
    24: "accessories",
}
ATTRIBUTE_NAMES: tuple[str, ...] = tuple(ATTRIBUTE_COLUMNS.values())

#: Attribute codes confirmed by PROTOCOL.md (name -> {code: label}); other codes stay numeric.
ATTRIBUTE_CODES: dict[str, dict[int, str]] = {
    "gender": {0: "male", 1: "female", 2: "unknown"},
    "hairstyle": {0: "bald", 4: "horse tail", 5: "unknown"},
    "head_accessories": {0: "hat", 1: "scarf", 2: "necklace", 3: "cannot see", 4: "unknown"},
    "upper_body": {12: "unknown"},
    "lower_body": {9: "unknown"},
    "feet": {6: "unknown"},
    "accessories": {7: "unknown"},
}
#: Number of classes of the attributes whose class count PROTOCOL.md gives (last code = unknown).
ATTRIBUTE_CLASS_COUNTS: dict[str, int] = {
    "gender": 3, "hairstyle": 6, "head_accessories": 5, "upper_body": 13, "lower_body": 10, "feet": 7,
    "accessories": 8,
}
#: Attributes that describe clothing, which changes between days (kept per day in IdentityMeta).
CLOTHING_ATTRIBUTES = ("head_accessories", "upper_body", "lower_body", "feet", "accessories")

_COLUMN_NAMES = ["frame", "identity", "x", "y", "size 1", "size 2", "visibility", "flag", "col 9", "col 10"] + [
    ATTRIBUTE_COLUMNS[c] for c in range(10, N_COLUMNS)
]
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_FAST_REJECT = re.compile(r"[^0-9eE+\-., \t\r\n]")
_SEQ_NAME = re.compile(r"^(\d{2}-\d{2}-\d{4})-(\d+)-(\d+)$")
_SPLIT_FILE = re.compile(r"^(train|val|test)_(\d+)\.txt$", re.IGNORECASE)
_MAX_INT = 2.0**53
_SPLIT_KEYS = {"train": "learning", "val": "validation", "test": "test"}


def decode_attribute(name: str, code: int) -> str:
    """Label of an attribute code, or the code as text when PROTOCOL.md does not confirm it."""
    return ATTRIBUTE_CODES.get(name, {}).get(int(code), str(int(code)))


def parse_day(name: str) -> str | None:
    """The recording day of a P-DESTRE sequence name (``08-11-2019-1-1`` -> ``08-11-2019``), else None."""
    match = _SEQ_NAME.match(name)
    return match.group(1) if match else None


def _check_wh_order(wh_order: str) -> None:
    if wh_order not in WH_ORDERS:
        raise ValueError(f"wh_order must be one of {WH_ORDERS}, got {wh_order!r}")


# ----------------------------------------------------------------------------------------------- reading


def _read_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DatasetFormatError(f"cannot read annotation file ({exc.strerror or exc})", path) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise DatasetFormatError("not UTF-8 text", path, line) from None


def _numbered_lines(text: str) -> list[tuple[int, str]]:
    """(1-based line number, line) of the non-blank lines; only ``\\n`` (and ``\\r\\n``) end a line."""
    return [(i + 1, line) for i, line in enumerate(text.split("\n")) if line.strip()]


def _as_int(value: float, what: str, path: Path, line: int, col: int) -> int:
    if value != int(value):
        raise DatasetFormatError(f"{what} (column {col + 1}) must be an integer, got {shown(value)}", path, line)
    return int(value)


def _parse_slow(lines: list[tuple[int, str]], path: Path) -> np.ndarray:
    """Validate line by line; raise on the first bad line with its number. Returns an (n, 25) array."""
    rows: list[list[float]] = []
    for lineno, line in lines:
        tokens = [t.strip() for t in line.split(",")]
        if len(tokens) < N_COLUMNS:
            raise DatasetFormatError(
                f"expected at least {N_COLUMNS} comma-separated columns, got {len(tokens)}", path, lineno
            )
        values: list[float] = []
        for col, tok in enumerate(tokens[:N_COLUMNS]):
            if not _NUMBER.fullmatch(tok):
                raise DatasetFormatError(
                    f"{_COLUMN_NAMES[col]} (column {col + 1}) is not a number: {tok[:40]!r}", path, lineno
                )
            value = float(tok)
            if not np.isfinite(value):
                raise DatasetFormatError(f"{_COLUMN_NAMES[col]} (column {col + 1}) is not finite: {tok[:40]!r}",
                                         path, lineno)
            values.append(value)
        rows.append(values)
    return np.array(rows, dtype=np.float64).reshape(-1, N_COLUMNS)


def _parse_fast(lines: list[tuple[int, str]]) -> np.ndarray | None:
    """Whole-file parse with numpy's C reader; None when anything looks unusual (the slow path decides)."""
    if not lines:
        return np.zeros((0, N_COLUMNS))
    body = "\n".join(line for _, line in lines)
    if _FAST_REJECT.search(body):
        return None
    try:
        arr = np.loadtxt(body.splitlines(), delimiter=",", comments=None, dtype=np.float64, ndmin=2)
    except ValueError:
        return None
    if arr.shape[0] != len(lines) or arr.shape[1] < N_COLUMNS or not np.isfinite(arr[:, :N_COLUMNS]).all():
        return None
    return arr[:, :N_COLUMNS]


def _row_problem(row: np.ndarray) -> tuple[int, str] | None:
    """The first problem of one parsed row as (0-based column, message), or None."""
    frame, pid = row[0], row[1]
    for col in [0, 1] + list(range(10, N_COLUMNS)):
        if abs(row[col]) > _MAX_INT:
            return col, f"{_COLUMN_NAMES[col]} (column {col + 1}) is out of range: {shown(row[col])}"
    if frame != int(frame):
        return 0, f"frame (column 1) must be an integer, got {shown(frame)}"
    if frame < 1:
        return 0, f"frame (column 1) must be >= 1 (frames are numbered from 1), got {int(frame)}"
    if pid != int(pid):
        return 1, f"identity (column 2) must be an integer, got {shown(pid)}"
    if pid == -1:
        return None  # distractor row: numbers checked, dropped by the caller
    if pid < 0:
        return 1, f"identity (column 2) must be >= 0, or -1 for a distractor row, got {int(pid)}"
    for col in (4, 5):
        if row[col] <= 0:
            return col, f"box size (column {col + 1}) must be > 0, got {shown(row[col])}"
    for col in range(10, N_COLUMNS):
        if row[col] != int(row[col]):
            return col, f"{ATTRIBUTE_COLUMNS[col]} (column {col + 1}) must be an integer code, got {shown(row[col])}"
    return None


def _validate(arr: np.ndarray, lines: list[tuple[int, str]], path: Path, fast: bool) -> None:
    """Raise on the first invalid row. With ``fast`` a vectorised screen runs first and rows are only
    looked at one by one when it finds something."""
    if fast and len(arr):
        ints = arr[:, [0, 1] + list(range(10, N_COLUMNS))]
        real = arr[:, 1] != -1
        ok = (
            (np.abs(ints) <= _MAX_INT).all()
            and (ints == np.trunc(ints)).all()
            and (arr[:, 0] >= 1).all()
            and ((arr[:, 1] >= 0) | ~real).all()
            and (arr[real][:, 4:6] > 0).all()
        )
        if ok:
            _check_duplicates(arr, lines, path)
            return
    for (lineno, _), row in zip(lines, arr):
        problem = _row_problem(row)
        if problem is not None:
            raise DatasetFormatError(problem[1], path, lineno)
    _check_duplicates(arr, lines, path)


def _check_duplicates(arr: np.ndarray, lines: list[tuple[int, str]], path: Path) -> None:
    real = np.flatnonzero(arr[:, 1] != -1)
    if len(real) < 2:
        return
    keys = arr[real][:, :2].astype(np.int64)
    order = np.lexsort((np.arange(len(real)), keys[:, 1], keys[:, 0]))
    same = (np.diff(keys[order], axis=0) == 0).all(axis=1)
    if not same.any():
        return
    # Report the earliest line that repeats an earlier (frame, identity).
    firsts = order[:-1][same]
    seconds = order[1:][same]
    k = int(np.argmin(seconds))
    first_line = lines[real[firsts[k]]][0]
    second_line = lines[real[seconds[k]]][0]
    frame, pid = keys[seconds[k]]
    raise DatasetFormatError(
        f"identity {pid} appears twice in frame {frame} (first on line {first_line})", path, second_line
    )


def read_pdestre_annotation(path: str | Path, wh_order: str = "wh") -> GroundTruth:
    """Read one P-DESTRE annotation file into a GroundTruth (distractor rows, identity -1, dropped).

    Raises DatasetFormatError naming the file and 1-based line for: fewer than 25 columns, a field that
    is not a finite number, a non-integer frame, identity or attribute code, frame < 1, identity < -1,
    box size <= 0, or the same identity twice in one frame.
    """
    _check_wh_order(wh_order)
    path = Path(path)
    lines = _numbered_lines(_read_text(path))
    arr = _parse_fast(lines)
    fast = arr is not None
    if arr is None:
        arr = _parse_slow(lines, path)
    _validate(arr, lines, path, fast)
    arr = arr[arr[:, 1] != -1]
    w, h = (arr[:, 4], arr[:, 5]) if wh_order == "wh" else (arr[:, 5], arr[:, 4])
    vis = arr[:, 6]
    vis = np.where((vis >= 0) & (vis <= 1), vis, 1.0)
    flag = arr[:, 7]
    known = np.isin(flag, (0.0, 1.0, 2.0, 3.0))
    flag = np.where(known, flag, 1.0).astype(np.int64)
    attributes = {name: arr[:, col].astype(np.int64) for col, name in ATTRIBUTE_COLUMNS.items()}
    return GroundTruth(
        frames=arr[:, 0].astype(np.int64),
        ids=arr[:, 1].astype(np.int64),
        boxes=np.column_stack([arr[:, 2], arr[:, 3], w, h]),
        visibility=vis,
        evaluated=(flag & 1).astype(bool),
        distractor=(flag & 2).astype(bool),
        attributes=attributes,
    )


# ----------------------------------------------------------------------------------------------- writing


def _format_floats(values: np.ndarray) -> np.ndarray:
    """Shortest text that parses back to exactly the same float64 (integers without a decimal point)."""
    values = np.asarray(values, dtype=np.float64)
    out = values.astype(str)  # numpy's shortest round-trip representation
    integral = (values == np.trunc(values)) & (np.abs(values) < 2**53)
    if integral.any():
        out[integral] = values[integral].astype(np.int64).astype(str)
    return out


def format_pdestre_rows(gt: GroundTruth, wh_order: str = "wh") -> str:
    """The annotation text of ``gt`` in P-DESTRE layout (see the module docstring), rows in stored order."""
    _check_wh_order(wh_order)
    n = len(gt)
    unknown = set(gt.attributes) - set(ATTRIBUTE_NAMES)
    if unknown:
        raise ValueError(f"attributes without a P-DESTRE column: {sorted(unknown)}")
    boxes = gt.boxes
    if n:
        if not np.isfinite(boxes).all() or (boxes[:, 2:] <= 0).any():
            raise ValueError("boxes must be finite with width and height > 0")
        if (gt.frames < 1).any():
            raise ValueError("frames must be >= 1")
        if ((gt.ids < 0) & (gt.ids != -1)).any():
            raise ValueError("identities must be >= 0 (or -1 for distractor rows)")
        if not ((gt.visibility >= 0) & (gt.visibility <= 1)).all():
            raise ValueError("visibility must lie in [0, 1]")
        keys = np.column_stack([gt.frames, gt.ids])[gt.ids != -1]
        if len(np.unique(keys, axis=0)) != len(keys):
            raise ValueError("an identity appears twice in one frame")
    size1, size2 = (boxes[:, 2], boxes[:, 3]) if wh_order == "wh" else (boxes[:, 3], boxes[:, 2])
    minus = np.full(n, "-1", dtype=object)
    flag = gt.evaluated.astype(np.int64) | (gt.distractor.astype(np.int64) << 1)
    columns: list[Iterable[str]] = [
        gt.frames.astype(str), gt.ids.astype(str),
        _format_floats(boxes[:, 0]), _format_floats(boxes[:, 1]), _format_floats(size1), _format_floats(size2),
        _format_floats(gt.visibility), flag.astype(str), minus, minus,
    ]
    for col in range(10, N_COLUMNS):
        values = gt.attributes.get(ATTRIBUTE_COLUMNS[col])
        columns.append(minus if values is None else np.asarray(values, dtype=np.int64).astype(str))
    return "".join(",".join(row) + "\n" for row in zip(*columns))


def write_pdestre_annotation(path: str | Path, gt: GroundTruth, wh_order: str = "wh") -> None:
    """Write ``gt`` as a P-DESTRE annotation file, atomically; :func:`read_pdestre_annotation` gives it
    back exactly (rows with identity -1 are written but, as the format says, dropped on reading)."""
    write_text_atomic(path, format_pdestre_rows(gt, wh_order))


# ----------------------------------------------------------------------------------------------- checks


def check_wh_order(seq: Sequence, sample: int = 2000) -> str:
    """A one-line warning when the boxes fit the frame better with width and height swapped, else "".

    Cheap: looks at up to ``sample`` rows spread over the sequence and needs only the frame size.
    """
    gt, info = seq.gt, seq.info
    if gt is None or len(gt) == 0 or info.width <= 0 or info.height <= 0:
        return ""
    idx = np.unique(np.linspace(0, len(gt) - 1, min(sample, len(gt))).astype(np.int64))
    b = gt.boxes[idx]
    tol_x, tol_y = 0.02 * info.width, 0.02 * info.height

    def outside(w: np.ndarray, h: np.ndarray) -> float:
        return float(np.mean((b[:, 0] + w > info.width + tol_x) | (b[:, 1] + h > info.height + tol_y)))

    as_read, swapped = outside(b[:, 2], b[:, 3]), outside(b[:, 3], b[:, 2])
    if as_read >= 0.05 and swapped <= as_read / 2:
        other = "hw" if seq.meta.get("wh_order", "wh") == "wh" else "wh"
        return (
            f"{seq.name}: {as_read:.0%} of {len(idx)} sampled boxes overrun the {info.width}x{info.height} frame "
            f"as read, {swapped:.0%} with width and height swapped: the box size columns are likely in the "
            f"other order (try wh_order={other!r})"
        )
    return ""


# ----------------------------------------------------------------------------------------------- splits


def _split_name(line: str) -> str:
    name = line.strip().replace("\\", "/").rsplit("/", 1)[-1]
    for suffix in (".txt", ".mp4"):
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    return name


def read_official_splits(root: str | Path) -> dict[int, dict[str, list[str]]]:
    """Folds from ``Train_k.txt`` / ``val_k.txt`` / ``Test_k.txt`` in ``root/splits`` (preferred) or ``root``.

    Returns ``{k: {"learning": [...], "validation": [...], "test": [...]}}`` (empty when there are no
    split files). A fold with some but not all three files is a DatasetFormatError naming the missing one.
    """
    root = Path(root)
    for folder in (root / "splits", root):
        if not folder.is_dir():
            continue
        found: dict[int, dict[str, Path]] = {}
        for path in sorted(folder.iterdir()):
            match = _SPLIT_FILE.match(path.name)
            if match and path.is_file():
                found.setdefault(int(match.group(2)), {})[_SPLIT_KEYS[match.group(1).lower()]] = path
        if not found:
            continue
        folds: dict[int, dict[str, list[str]]] = {}
        for k in sorted(found):
            files = found[k]
            for key, stem in (("learning", "Train"), ("validation", "val"), ("test", "Test")):
                if key not in files:
                    raise DatasetFormatError(f"split fold {k} has no {stem}_{k}.txt", folder / f"{stem}_{k}.txt")
            folds[k] = {}
            for key in ("learning", "validation", "test"):
                text = _read_text(files[key])
                folds[k][key] = [_split_name(line) for line in text.split("\n") if line.strip()]
        return folds
    return {}


# ----------------------------------------------------------------------------------------------- dataset


def _identity_meta(gt: GroundTruth, day: str | None) -> dict[int, IdentityMeta]:
    """Per identity: its day and, per attribute, the code it carries most often in this sequence."""
    out: dict[int, IdentityMeta] = {}
    if len(gt) == 0:
        return out
    uniq, inverse = np.unique(gt.ids, return_inverse=True)
    modes: dict[str, np.ndarray] = {}
    for name, values in gt.attributes.items():
        codes, code_idx = np.unique(values, return_inverse=True)
        counts = np.zeros((len(uniq), len(codes)), dtype=np.int64)
        np.add.at(counts, (inverse, code_idx), 1)
        modes[name] = codes[np.argmax(counts, axis=1)]
    for i, pid in enumerate(uniq):
        attrs: dict[str, object] = {
            name: int(modes[name][i]) for name in modes if name not in CLOTHING_ATTRIBUTES
        }
        clothing = {name: int(modes[name][i]) for name in CLOTHING_ATTRIBUTES if name in modes}
        if clothing:
            attrs[f"clothing@{day or 'unknown'}"] = clothing
        out[int(pid)] = IdentityMeta(int(pid), (day,) if day else (), attrs)
    return out


def _find_videos(root: Path) -> dict[str, Path]:
    folder = root / "videos"
    if not folder.is_dir():
        return {}
    return {p.stem: p for p in sorted(folder.iterdir()) if p.suffix.lower() == ".mp4" and p.is_file()}


def load_pdestre(
    root: str | Path, wh_order: str = "wh", skip_bad: bool = False, spec: str | None = None
) -> Dataset:
    """Load a P-DESTRE folder: every ``annotation/<seq>.txt``, with ``videos/<seq>.MP4`` when present.

    A sequence without a video has ``frames=None``, fps 30 and width = height = 0 (unknown); its length is
    its last annotated frame. A video without an annotation is not loaded (listed in
    ``meta["unannotated_videos"]``). An unreadable video or malformed annotation raises, or with
    ``skip_bad`` is recorded in ``Dataset.skipped`` and loading goes on. Official split files, when
    present, are in ``meta["official_splits"]``.
    """
    _check_wh_order(wh_order)
    root = Path(root)
    if not root.is_dir():
        raise DatasetFormatError("P-DESTRE root folder does not exist", root)
    ann_dir = root / "annotation"
    if not ann_dir.is_dir() and (root / "annotations").is_dir():
        ann_dir = root / "annotations"
    if not ann_dir.is_dir():
        raise DatasetFormatError("no 'annotation' folder (expected <root>/annotation/<seq>.txt)", root)
    ann_files = sorted(p for p in ann_dir.iterdir() if p.suffix.lower() == ".txt" and p.is_file())
    if not ann_files:
        raise DatasetFormatError("the annotation folder holds no <seq>.txt files", ann_dir)
    videos = _find_videos(root)

    sequences: dict[str, Sequence] = {}
    skipped: dict[str, str] = {}
    for ann in ann_files:
        name = ann.stem
        try:
            gt = read_pdestre_annotation(ann, wh_order)
            video = videos.get(name)
            frames = None
            if video is not None:
                from mot_bench.data.video import VideoFrames  # lazy: needs OpenCV's video backend

                frames = VideoFrames(video)
        except DatasetFormatError as exc:
            if not skip_bad:
                raise
            skipped[name] = str(exc)
            log.warning("skipped %s: %s", name, exc)
            continue
        last = int(gt.frames.max()) if len(gt) else 0
        if frames is not None:
            fps = float(getattr(frames, "fps", 0.0) or DEFAULT_FPS)
            info = SequenceInfo(name, fps, int(frames.width), int(frames.height), len(frames), "pdestre")
        else:
            info = SequenceInfo(name, DEFAULT_FPS, 0, 0, last, "pdestre")
        day = parse_day(name)
        meta: dict[str, object] = {
            "day": day, "annotation": str(ann), "video": None if video is None else str(video), "wh_order": wh_order,
        }
        sources = {"annotation": str(ann), **({} if video is None else {"video": str(video)})}
        seq = Sequence(info=info, frames=frames, gt=gt, identities=_identity_meta(gt, day), meta=meta, sources=sources)
        warnings: list[str] = []
        from mot_bench.data.checks import note_unscorable

        empty = note_unscorable(gt, ann)  # a video with nobody annotated is valid data: said, not refused
        if empty:
            seq.meta["unscorable"] = True
        if frames is not None:
            if last > info.length:
                warnings.append(f"{name}: annotations reach frame {last} but the video has {info.length} frames")
            swap = check_wh_order(seq)
            if swap:
                warnings.append(swap)
        for warning in warnings:
            log.warning("%s", warning)
        seq.meta["warnings"] = warnings
        sequences[name] = seq

    meta: dict[str, object] = {"wh_order": wh_order}
    unannotated = sorted(set(videos) - {p.stem for p in ann_files})
    if unannotated:
        meta["unannotated_videos"] = unannotated
    splits = read_official_splits(root)
    if splits:
        meta["official_splits"] = splits
    return Dataset(
        spec=spec or f"pdestre:{root}", kind="pdestre", sequences=sequences, root=str(root), skipped=skipped,
        meta=meta,
    )
