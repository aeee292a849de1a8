"""MOTChallenge files (2D MOT 2015, MOT16/17/20): ``seqinfo.ini``, ``gt.txt``, ``det.txt``, result files.

Ground truth roles (rules of TrackEval's MOTChallenge evaluation, ``MotChallenge2DBox``):

- MOT16/17/20 (``frame,id,x,y,w,h,flag,class,visibility``): a row is *evaluated* when class is 1
  (pedestrian) and ``int(flag) != 0``; it is a *distractor* when class is one of 2, 7, 8, 12
  (person on vehicle, static person, distractor, reflection; MOT20 adds 6, non-MOT vehicle): such rows are
  not scored, but tracker boxes matched to them are removed before scoring; every other row is ignored.
- MOT15 (``frame,id,x,y,w,h,considered,wx,wy,wz``): there are no classes (the last three columns are -1 or
  world coordinates); a row is evaluated when ``int(considered) != 0`` and ignored otherwise (PETS09-S2L1
  has 174 rows with 0); no distractors.
- ``benchmark="auto"`` picks MOT15 when the rows have fewer than 9 columns (a file mixing both layouts is
  refused: one short row must not switch the rules of the whole file), or a class column that is not an
  integer in 1..13, or a visibility outside [0, 1]; otherwise MOT16/17, or MOT20 when a folder of the
  path is named ``MOT20...``. Pass ``"MOT15"``, ``"MOT16"``, ``"MOT17"`` or ``"MOT20"`` to force one.

Every parser is strict: a problem raises :class:`~mot_bench.errors.DatasetFormatError` naming the file and
its 1-based line. Blank lines are skipped; an empty file has zero rows. A file whose last line has no line end
is read with a warning (a file cut short would otherwise change its last row's numbers without a word). Lines are comma separated (a line
without a comma is split on whitespace). Only the columns a reader uses are parsed.

Written files are lossless: floats are written so that they parse back to the same float64
(``repr``; integral values without a decimal point), rows sorted by frame then id for results.
"""
from __future__ import annotations

import configparser
import math
from pathlib import Path
from typing import Iterable, Sequence as Seq

import numpy as np

from mot_bench.data.checks import shown
from mot_bench.data.sequence import (
    VIDEO_EXTENSIONS, Dataset, DeferredFrames, Detections, GroundTruth, Sequence, SequenceInfo, Tracks,
)
from mot_bench.errors import DatasetFormatError
from mot_bench.io import atomic_open

BENCHMARKS = ("auto", "MOT15", "MOT16", "MOT17", "MOT20")
DISTRACTOR_CLASSES = (2, 7, 8, 12)  # person_on_vehicle, static_person, distractor, reflection
MOT20_DISTRACTOR_CLASSES = (2, 6, 7, 8, 12)  # + non_mot_vehicle
VALID_CLASSES = tuple(range(1, 14))  # TrackEval's MOT class numbers 1..13 (13 = crowd)
DEFAULT_FPS = 30.0  # used when a sequence has no seqinfo.ini (documented in load_mot)

GT_COLUMNS = ("frame", "id", "x", "y", "w", "h", "flag", "class", "visibility")
DET_COLUMNS = ("frame", "id", "x", "y", "w", "h", "score")
RESULT_COLUMNS = ("frame", "id", "x", "y", "w", "h", "score")


# --- parsing ---------------------------------------------------------------------------------------------

class _Table:
    """Numeric rows of a comma-separated file with their 1-based line numbers (for error messages)."""

    def __init__(self, path: Path, values: np.ndarray, ncols: np.ndarray, lines: np.ndarray) -> None:
        self.path, self.values, self.ncols, self.lines = path, values, ncols, lines

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def fail(self, row: int, message: str) -> DatasetFormatError:
        return DatasetFormatError(message, self.path, int(self.lines[row]))

    def col(self, k: int) -> np.ndarray:
        return self.values[:, k]


def _read_lines(path: str | Path) -> tuple[Path, list[str]]:
    path = Path(path)
    if not path.exists():
        raise DatasetFormatError("file does not exist", path)
    if not path.is_file():
        raise DatasetFormatError("not a file", path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise DatasetFormatError(f"not a text file ({exc.reason} at byte {exc.start})", path) from None
    except OSError as exc:
        raise DatasetFormatError(f"cannot read: {exc.strerror}", path) from None
    return path, text.splitlines()


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as handle:
        handle.seek(0, 2)
        if handle.tell() == 0:
            return True
        handle.seek(-1, 2)
        return handle.read(1) in (b"\n", b"\r")


def _parse(path: str | Path, columns: Seq[str], required: int, what: str) -> _Table:
    """Parse the first ``len(columns)`` fields of each line; ``required`` of them must be present."""
    path, lines = _read_lines(path)
    want = len(columns)
    fields: list[list[str]] = []
    ncols: list[int] = []
    linenos: list[int] = []
    for lineno, line in enumerate(lines, 1):
        text = line.strip()
        if not text:
            continue
        parts = [p.strip() for p in text.split(",")] if "," in text else text.split()
        if len(parts) < required:
            raise DatasetFormatError(
                f"{what} line needs at least {required} comma-separated columns "
                f"({','.join(columns[:required])}), got {len(parts)}",
                path, lineno,
            )
        row = parts[:want]
        if len(row) < want:
            row = row + ["nan"] * (want - len(row))
        fields.append(row)
        ncols.append(len(parts))
        linenos.append(lineno)
    if fields and lines and lines[-1].strip() and not _ends_with_newline(path):
        from mot_bench.data.checks import warn

        warn(f"{path}:{len(lines)}: the last line has no line end: if the file was cut short, that row is "
             "incomplete (its numbers are read as they stand)")
    if not fields:
        return _Table(path, np.zeros((0, want)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    try:
        values = np.array(fields, dtype=np.float64)
    except ValueError:  # find the offending field for the message
        values = np.empty((len(fields), want))
        for row, (parts, lineno) in enumerate(zip(fields, linenos)):
            for k, text in enumerate(parts):
                try:
                    values[row, k] = float(text)
                except ValueError:
                    raise DatasetFormatError(
                        f"column {k + 1} ({columns[k]}) is not a number: {text!r}", path, lineno
                    ) from None
    table = _Table(path, values, np.array(ncols, dtype=np.int64), np.array(linenos, dtype=np.int64))
    present = np.arange(want)[None, :] < table.ncols[:, None]
    bad = present & ~np.isfinite(values)
    if bad.any():
        row, k = np.argwhere(bad)[0]
        raise table.fail(row, f"column {k + 1} ({columns[k]}) is not a finite number: {fields[row][k]!r}")
    return table


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if len(idx) else None


def _check_integer(table: _Table, k: int, name: str) -> np.ndarray:
    v = table.col(k)
    row = _first((v != np.floor(v)) | (np.abs(v) > 2.0**53))
    if row is not None:
        raise table.fail(row, f"{name} must be an integer (below 2**53), got {shown(v[row])}")
    return v.astype(np.int64)


def _check_frames_ids_boxes(table: _Table, check_ids: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    frames = _check_integer(table, 0, "frame")
    row = _first(frames < 1)
    if row is not None:
        raise table.fail(row, f"frame numbers start at 1, got {frames[row]}")
    ids = _check_integer(table, 1, "id") if check_ids else table.col(1)
    if check_ids:
        row = _first(ids < 0)
        if row is not None:
            raise table.fail(row, f"id must not be negative, got {ids[row]} (a detection file?)")
    boxes = table.values[:, 2:6].copy()
    for k, name in ((2, "width"), (3, "height")):
        row = _first(boxes[:, k] <= 0)
        if row is not None:
            raise table.fail(row, f"box {name} must be positive (column {k + 3}), got {shown(boxes[row, k])}")
    return frames, ids, boxes


def _check_unique_ids(table: _Table, frames: np.ndarray, ids: np.ndarray) -> None:
    if len(frames) < 2:
        return
    order = np.lexsort((np.arange(len(frames)), ids, frames))
    same = (frames[order][1:] == frames[order][:-1]) & (ids[order][1:] == ids[order][:-1])
    if same.any():
        hits = np.flatnonzero(same)
        # Report the duplicate that comes latest in the file's order among the first clash found.
        later = order[hits + 1]
        row = int(later[np.argmin(table.lines[later])])
        first = int(order[hits[np.argmin(table.lines[later])]])
        raise table.fail(
            row, f"duplicate id {ids[row]} in frame {frames[row]} (first on line {table.lines[first]})"
        )


# --- seqinfo.ini -------------------------------------------------------------------------------------------

def _read_seqinfo_section(path: str | Path) -> dict[str, str]:
    path, lines = _read_lines(path)
    parser = configparser.ConfigParser(interpolation=None)
    try:
        parser.read_string("\n".join(lines), source=str(path))
    except configparser.Error as exc:
        raise DatasetFormatError(f"not an INI file: {str(exc).splitlines()[0]}", path) from None
    if not parser.has_section("Sequence"):
        raise DatasetFormatError("no [Sequence] section", path)
    return dict(parser.items("Sequence"))  # keys lower-cased by configparser


def read_seqinfo(path: str | Path) -> SequenceInfo:
    """``seqinfo.ini`` -> SequenceInfo (name, frameRate, seqLength, imWidth, imHeight; dataset "mot").

    ``name`` defaults to the folder holding the file; the four numbers are required.
    """
    path = Path(path)
    section = _read_seqinfo_section(path)

    def number(key: str, kind: type) -> float | int:
        raw = section.get(key.lower())
        if raw is None:
            raise DatasetFormatError(f"[Sequence] has no {key}", path)
        try:
            value = float(raw)
        except ValueError:
            raise DatasetFormatError(f"[Sequence] {key} is not a number: {raw!r}", path) from None
        if not math.isfinite(value) or value <= 0 or (kind is int and value != int(value)):
            # 0 is no size: boxes could not be checked against the image and every GT row would lie past the end
            what = "a positive integer" if kind is int else "a positive number"
            raise DatasetFormatError(f"[Sequence] {key} must be {what}, got {raw!r}", path)
        return kind(value)

    name = section.get("name", path.parent.name).strip() or path.parent.name
    if name in (".", "..") or any(c in name for c in "/\\\0"):
        # the name becomes a file name in run folders (DIR/<seq>.txt): it must not reach outside them
        raise DatasetFormatError(f"[Sequence] name must be a plain file name (no '/', '\\' or '..'): {name!r}", path)
    return SequenceInfo(
        name=name,
        fps=float(number("frameRate", float)),
        width=int(number("imWidth", int)),
        height=int(number("imHeight", int)),
        length=int(number("seqLength", int)),
        dataset="mot",
    )


# --- ground truth ----------------------------------------------------------------------------------------

def _detect_benchmark(table: _Table) -> str:
    if len(table) == 0:
        return "MOT17"
    short = table.ncols < 9
    if short.any() and not short.all():  # one short row would switch the whole file to MOT15's rules
        row, first = _first(short != short[0]), 0
        raise table.fail(row, f"row has {table.ncols[row]} columns but line {table.lines[first]} has "
                         f"{table.ncols[first]}: a gt file is either MOT15 (fewer than 9 columns) or MOT16+ (9); "
                         "pass --benchmark to force one")
    if short.any():
        return "MOT15"
    cls, vis = table.col(7), table.col(8)
    if np.any(cls != np.floor(cls)) or np.any((cls < 1) | (cls > 13)) or np.any((vis < 0) | (vis > 1)):
        return "MOT15"
    if any(part.upper().startswith("MOT20") for part in table.path.resolve().parts):
        return "MOT20"
    return "MOT17"


def detect_gt_benchmark(path: str | Path) -> str:
    """The benchmark ``read_mot_gt(path, "auto")`` would assume: "MOT15", "MOT17" or "MOT20"."""
    return _detect_benchmark(_parse(path, GT_COLUMNS, 7, "MOTChallenge gt"))


def read_mot_gt(path: str | Path, benchmark: str = "auto") -> GroundTruth:
    """Read a MOTChallenge ``gt.txt`` (roles of rows: see the module docstring)."""
    return read_mot_gt_as(path, benchmark)[0]


def read_mot_gt_as(path: str | Path, benchmark: str = "auto") -> tuple[GroundTruth, str]:
    """Like :func:`read_mot_gt`, also returning the benchmark whose rules were applied ("MOT15", ...)."""
    if benchmark not in BENCHMARKS:
        raise ValueError(f"benchmark must be one of {', '.join(BENCHMARKS)}, not {benchmark!r}")
    table = _parse(path, GT_COLUMNS, 7, "MOTChallenge gt")
    frames, ids, boxes = _check_frames_ids_boxes(table, check_ids=True)
    _check_unique_ids(table, frames, ids)
    if benchmark == "auto":
        benchmark = _detect_benchmark(table)
    flag_set = np.trunc(table.col(6)).astype(np.int64) != 0
    if benchmark == "MOT15":
        return GroundTruth(frames, ids, boxes, evaluated=flag_set), benchmark
    row = _first(table.ncols < 9)
    if row is not None:
        raise table.fail(row, f"{benchmark} gt needs 9 columns ({','.join(GT_COLUMNS)}), got {table.ncols[row]}")
    classes = _check_integer(table, 7, "class")
    row = _first(~np.isin(classes, VALID_CLASSES))
    if row is not None:
        raise table.fail(row, f"class must be one of 1..13 for {benchmark}, got {classes[row]}")
    vis = table.col(8)
    row = _first((vis < 0) | (vis > 1))
    if row is not None:
        raise table.fail(row, f"visibility must lie in [0, 1] (column 9), got {shown(vis[row])}")
    distractors = MOT20_DISTRACTOR_CLASSES if benchmark == "MOT20" else DISTRACTOR_CLASSES
    return GroundTruth(
        frames, ids, boxes, visibility=vis.copy(), evaluated=(classes == 1) & flag_set,
        distractor=np.isin(classes, distractors), classes=classes,
    ), benchmark


# --- detections and results -------------------------------------------------------------------------------

def read_mot_detections(path: str | Path) -> Detections:
    """Read ``det.txt`` (``frame,-1,x,y,w,h,score,...``); rows stay in file order (trackers break ties by it)."""
    table = _parse(path, DET_COLUMNS, 7, "MOTChallenge detection")
    frames, _, boxes = _check_frames_ids_boxes(table, check_ids=False)
    return Detections(frames, boxes, table.col(6).copy())


def read_mot_results(path: str | Path) -> Tracks:
    """Read a tracker result file (``frame,id,x,y,w,h[,score,...]``; score 1 when absent)."""
    table = _parse(path, RESULT_COLUMNS, 6, "MOTChallenge result")
    frames, ids, boxes = _check_frames_ids_boxes(table, check_ids=True)
    _check_unique_ids(table, frames, ids)
    scores = np.where(table.ncols >= 7, table.col(6), 1.0)
    return Tracks(frames, ids, boxes, scores)


# --- writing -----------------------------------------------------------------------------------------------

def format_number(value: float) -> str:
    """Shortest text that parses back to exactly ``value`` (integral values without a decimal point)."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"cannot write a non-finite number: {v!r}")
    return _format_finite(v)


def _write_rows(path: str | Path, rows: Iterable[Iterable[str]]) -> None:
    with atomic_open(path, "w") as handle:
        for row in rows:
            handle.write(",".join(row))
            handle.write("\n")


def _check_writable(path: str | Path, frames: np.ndarray, boxes: np.ndarray) -> None:
    for name, bad in (("frame < 1", frames < 1), ("non-positive box size", (boxes[:, 2:] <= 0).any(axis=1)),
                      ("non-finite box", ~np.isfinite(boxes).all(axis=1))):
        row = _first(bad)
        if row is not None:
            raise DatasetFormatError(f"refusing to write an unreadable row ({name})", path, row + 1)


def write_mot_results(path: str | Path, tracks: Tracks) -> None:
    """Write ``frame,id,x,y,w,h,score,-1,-1,-1`` sorted by frame then id, atomically and losslessly."""
    t = tracks.sorted()
    _check_writable(path, t.frames, t.boxes)
    if not np.isfinite(t.scores).all():
        format_number(float(t.scores[~np.isfinite(t.scores)][0]))  # raises, naming the value
    f = _format_finite
    _write_rows(path, (  # Python floats (tolist): the same text as format_number, without NumPy scalars
        [str(fr), str(i), f(x), f(y), f(w), f(h), f(s), "-1", "-1", "-1"]
        for fr, i, (x, y, w, h), s in zip(t.frames.tolist(), t.ids.tolist(), t.boxes.tolist(), t.scores.tolist())
    ))


def _format_finite(v: float) -> str:
    """:func:`format_number` of a value already known to be finite."""
    return str(int(v)) if v.is_integer() and abs(v) < 2**53 else repr(v)


def write_mot_detections(path: str | Path, detections: Detections) -> None:
    """Write ``frame,-1,x,y,w,h,score,-1,-1,-1`` in stored order (order carries tie-breaking)."""
    d = detections
    _check_writable(path, d.frames, d.boxes)
    f = format_number
    _write_rows(path, (
        [str(int(fr)), "-1", f(b[0]), f(b[1]), f(b[2]), f(b[3]), f(s), "-1", "-1", "-1"]
        for fr, b, s in zip(d.frames, d.boxes, d.scores)
    ))


def write_mot_gt(path: str | Path, gt: GroundTruth, benchmark: str = "MOT17") -> None:
    """Write a ``gt.txt`` in stored row order: MOT16+ ``frame,id,x,y,w,h,flag,class,visibility`` with
    flag = 1 for evaluated rows, or MOT15 ``frame,id,x,y,w,h,flag,-1,-1,-1``."""
    _check_writable(path, gt.frames, gt.boxes)
    f = format_number
    if benchmark == "MOT15":
        rows = (
            [str(int(fr)), str(int(i)), f(b[0]), f(b[1]), f(b[2]), f(b[3]), "1" if e else "0", "-1", "-1", "-1"]
            for fr, i, b, e in zip(gt.frames, gt.ids, gt.boxes, gt.evaluated)
        )
    else:
        rows = (
            [str(int(fr)), str(int(i)), f(b[0]), f(b[1]), f(b[2]), f(b[3]), "1" if e else "0", str(int(c)), f(v)]
            for fr, i, b, e, c, v in zip(gt.frames, gt.ids, gt.boxes, gt.evaluated, gt.classes, gt.visibility)
        )
    _write_rows(path, rows)


def sequence_facts(gt_path: str | Path) -> tuple[int | None, tuple[int, int] | None, str]:
    """(length, (width, height), where they come from) of the sequence a GT file belongs to, when known: only a
    MOTChallenge ``<seq>/gt/gt.txt`` (or ``<seq>/gt.txt``) with a ``<seq>/seqinfo.ini`` says it."""
    gt_path = Path(gt_path)
    folder = gt_path.parent.parent if gt_path.parent.name == "gt" else gt_path.parent
    seqinfo = folder / "seqinfo.ini"
    if not seqinfo.is_file():
        return None, None, ""
    info = read_seqinfo(seqinfo)
    return info.length, (info.width, info.height), f"seqLength of {seqinfo}"


# --- split folders ----------------------------------------------------------------------------------------

def is_sequence_dir(path: Path) -> bool:
    """Whether ``path`` looks like a MOTChallenge sequence folder (seqinfo.ini, gt/, det/ or img1/)."""
    return any((path / name).exists() for name in ("seqinfo.ini", "gt", "det", "img1"))


def _frame_source(seq_dir: Path, im_dir: str, deferred: bool = False):
    """Image folder (``img1`` or seqinfo's imDir) or the one video file of the folder; None when neither.
    ``deferred``: opened on first use (:class:`~mot_bench.data.sequence.DeferredFrames`), for a folder whose
    seqinfo.ini says what the frames would (size, length)."""
    from functools import partial

    images = seq_dir / im_dir
    if images.is_dir():
        source, path = partial(_open_frames, "images", images), images
    else:
        videos = [p for p in sorted(seq_dir.iterdir()) if p.is_file() and p.suffix.lower() in VIDEO_EXTENSIONS]
        if len(videos) != 1:
            return None
        source, path = partial(_open_frames, "video", videos[0]), videos[0]
    return DeferredFrames(source, str(path)) if deferred else source()


def _open_frames(kind: str, path: Path):
    """The frame source of an image folder or a video file (OpenCV is imported here, when frames are needed)."""
    from mot_bench.data.video import ImageFolderFrames, VideoFrames

    return ImageFolderFrames(path) if kind == "images" else VideoFrames(path)


def load_sequence(seq_dir: str | Path, benchmark: str = "auto", det_name: str = "det.txt") -> Sequence:
    """One MOTChallenge sequence folder ``<seq>/{seqinfo.ini, gt/gt.txt, det/<det_name>, img1/ | video}``.

    ``gt/`` and ``det/`` are optional. Without ``seqinfo.ini`` the name is the folder's, the size and length
    are the images' / video's and the frame rate is 30, and a warning says so; without ``seqinfo.ini`` and
    without frames the folder is refused (nothing tells the image size that boxes are checked against).
    Ground truth that cannot be scored (no rows, none evaluated, rows past the last frame) is refused
    (:func:`mot_bench.data.checks.check_ground_truth`); detections past the last frame are dropped with a
    warning. Only ``det/det.txt`` is read unless ``det_name`` says otherwise.
    """
    from mot_bench.data.checks import check_ground_truth, outside_image, warn

    seq_dir = Path(seq_dir)
    if not seq_dir.is_dir():
        raise DatasetFormatError("sequence folder does not exist", seq_dir)
    seqinfo = seq_dir / "seqinfo.ini"
    info = read_seqinfo(seqinfo) if seqinfo.exists() else None
    im_dir = _read_seqinfo_section(seqinfo).get("imdir", "img1") if info else "img1"
    gt_path, det_path = seq_dir / "gt" / "gt.txt", seq_dir / "det" / det_name
    gt, gt_benchmark = read_mot_gt_as(gt_path, benchmark) if gt_path.exists() else (None, None)
    dets = read_mot_detections(det_path) if det_path.exists() else None
    frames = _frame_source(seq_dir, im_dir, deferred=info is not None)
    warnings: list[str] = []
    length_source = f"seqLength of {seqinfo}"
    if info is None:
        if frames is None:
            raise DatasetFormatError(
                f"file does not exist, and {seq_dir} has no {im_dir}/ images or video to take the frame size and "
                "length from; add seqinfo.ini ([Sequence] with frameRate, seqLength, imWidth, imHeight)", seqinfo)
        width, height = int(getattr(frames, "width", 0)), int(getattr(frames, "height", 0))
        info = SequenceInfo(seq_dir.name, DEFAULT_FPS, width, height, len(frames), "mot")
        length_source = f"the number of frames in {seq_dir}, no seqinfo.ini"
        warnings.append(f"{seqinfo} does not exist: frame size {width}x{height} and length {len(frames)} taken "
                        f"from the frames, frame rate {DEFAULT_FPS:g} assumed")
    if gt is not None:
        check_ground_truth(gt, gt_path, info.length, length_source)
    for path, boxes in ((gt_path, gt.boxes if gt is not None else None), (det_path, dets.boxes if dets else None)):
        outside = outside_image(boxes, (info.width, info.height)) if boxes is not None else None
        if outside is not None and outside.any():  # a wrong imWidth / imHeight, or boxes of another video
            size_from = f"imWidth/imHeight of {seqinfo}" if seqinfo.exists() else "the frames"
            warnings.append(f"{path}: {int(outside.sum())} of {len(outside)} boxes lie wholly outside the "
                            f"{info.width}x{info.height} image ({size_from})")
    if dets is not None:
        past = dets.frames > info.length
        if past.any():
            warnings.append(f"{det_path}: {int(past.sum())} of {len(dets)} detections lie past the last frame "
                            f"{info.length} ({length_source}) and are never used")
            dets = Detections(dets.frames[~past], dets.boxes[~past], dets.scores[~past])
    meta: dict[str, object] = {"path": str(seq_dir)}
    if gt is not None:
        meta["gt_path"] = str(gt_path)
        meta["gt_benchmark"] = gt_benchmark
    if dets is not None:
        meta["det_path"] = str(det_path)
    for message in warnings:
        warn(message)
    meta["warnings"] = warnings
    sources = {"seqinfo": seqinfo, "gt": gt_path, "detections": det_path}
    sources = {role: str(path) for role, path in sources.items() if path.exists()}
    frames_path = getattr(frames, "what", None) or getattr(frames, "folder", None) or getattr(frames, "path", None)
    if frames_path is not None:
        sources["frames"] = str(frames_path)
    return Sequence(info, frames, gt, dets, meta=meta, sources=sources)


def load_mot(root: str | Path, skip_bad: bool = False, benchmark: str = "auto", det_name: str = "det.txt") -> Dataset:
    """A MOTChallenge split folder (``root/<seq>/...``), or one sequence folder, as a Dataset (kind "mot").

    Sequences are ordered by name. With ``skip_bad`` a sequence that fails to load is recorded in
    ``Dataset.skipped`` (name -> reason) and the others are kept; otherwise its error is raised.
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetFormatError("MOTChallenge folder does not exist", root)
    seq_dirs = [root] if is_sequence_dir(root) else [
        p for p in sorted(root.iterdir()) if p.is_dir() and is_sequence_dir(p)
    ]
    if not seq_dirs:
        raise DatasetFormatError("no MOTChallenge sequence folder (with seqinfo.ini, gt/, det/ or img1/) found", root)
    from mot_bench.data.checks import load_each

    sequences, skipped = load_each(seq_dirs, lambda folder: load_sequence(folder, benchmark, det_name), skip_bad)
    unscored = [name for name, seq in sequences.items() if seq.gt is None]
    if unscored and len(unscored) < len(sequences):  # some are scored: the combined metrics leave these out
        from mot_bench.data.checks import warn

        warn(f"{root}: {len(unscored)} of {len(sequences)} sequences have no gt/gt.txt: they are played but not "
             f"scored, and the combined metrics cover the others: {', '.join(unscored)}")
    return Dataset(spec=f"mot:{root}", kind="mot", sequences=sequences, root=str(root), skipped=skipped)
