"""Checks that stop a silent wrong number: ground truth that cannot be scored, results that do not fit their sequence.

A metric computed from empty ground truth, or from a result file of another sequence, is a number that looks
like a result and is not (MOTA -30100 %, -1070 %). These checks run where data meets a score (the loaders of
sequence folders and ``mot-bench eval``) and either refuse with one line naming the file (and line) at fault, or,
where the user may mean it (a tracker's boxes past the last annotated frame), print a warning with the count.
Warnings go to stderr as ``mot-bench: warning: ...`` lines, so a log or CI sees them too.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from mot_bench.data.sequence import GroundTruth, Sequence, Tracks
from mot_bench.errors import DatasetFormatError


def shown(value: float) -> str:
    """A number as a message shows it: ``-121``, ``0.5``, ``nan`` (never ``np.float64(-121.0)``)."""
    v = float(value)
    if v.is_integer() and abs(v) < 2**53:
        return str(int(v))
    return repr(v)


def warn(message: str) -> None:
    """Print one warning line on stderr (the CLI's error lines look the same, with ``error``)."""
    print(f"mot-bench: warning: {message}", file=sys.stderr)


def data_line(path: str | Path, row: int) -> int | None:
    """1-based line number of the ``row``-th (0-based) non-blank line of a text file (how the parsers count rows)."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return None
    seen = -1
    for lineno, text in enumerate(lines, 1):
        if text.strip():
            seen += 1
            if seen == row:
                return lineno
    return None


def check_ground_truth(gt: GroundTruth, path: str | Path, length: int | None = None,
                       length_source: str = "seqLength") -> None:
    """Refuse ground truth with nothing to score, or with rows past the sequence's last frame ``length``.

    Every ratio is over the number of ground-truth boxes, so empty or all-ignored ground truth makes MOTA
    meaningless (FP / 0); rows past the last frame are never played and would be dropped without a word.
    """
    if len(gt) == 0:
        raise DatasetFormatError(
            "ground truth has no rows, so there is nothing to score (MOTA would divide by 0 boxes); "
            "remove the file for a sequence without ground truth", path)
    if not gt.evaluated.any():
        raise DatasetFormatError(
            f"none of the {len(gt)} ground-truth rows is evaluated (all have flag 0, or a class other than 1 "
            "(pedestrian), or are distractors), so there is nothing to score", path)
    if length is not None:
        refuse_rows_past(gt.frames, length, length_source, path, "{n} ground-truth row(s)",
                         "wrong sequence length or a ground truth of another sequence?")


def refuse_rows_past(frames: np.ndarray, length: int, length_source: str, path: str | Path, rows: str,
                     guess: str) -> None:
    """Refuse a file (ground truth or results) with rows past the sequence's last frame, naming the first one.

    ``rows`` says what the rows are (``{n}``: how many lie past), ``guess`` what the user most likely did.
    """
    past = np.flatnonzero(frames > length)
    if len(past):
        row = int(past[0])
        raise DatasetFormatError(
            f"{rows.format(n=len(past))} lie past the sequence's last frame {length} ({length_source}); "
            f"the first is frame {int(frames[row])}: {guess}", path, data_line(path, row))


def note_unscorable(gt: GroundTruth, path: str | Path) -> str | None:
    """For datasets where a sequence with nobody to score is valid data (P-DESTRE, VisDrone): a printed warning
    instead of an error; returns it (None when there are evaluated rows)."""
    if gt.evaluated.any():
        return None
    message = (f"{path}: no evaluated ground-truth rows ({len(gt)} rows, none scored): the sequence's own ratios "
               "(MOTA, ...) are undefined and it adds only false positives to combined metrics")
    warn(message)
    return message


def outside_image(boxes: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Mask of ``x y w h`` boxes lying wholly outside a ``(width, height)`` image (none when the size is unknown)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if size[0] <= 0 or size[1] <= 0:
        return np.zeros(len(b), dtype=bool)
    return (b[:, 0] >= size[0]) | (b[:, 1] >= size[1]) | (b[:, 0] + b[:, 2] <= 0) | (b[:, 1] + b[:, 3] <= 0)


def check_results_fit(tracks: Tracks, path: str | Path, gt: GroundTruth, length: int | None = None,
                      size: tuple[int, int] | None = None, length_source: str = "seqLength") -> list[str]:
    """Refuse a result file that cannot belong to the sequence; return warnings for what may be meant.

    Errors: rows past the known last frame ``length``; when it is unknown, a file most of whose rows lie past
    the last annotated frame. Warnings (returned and printed): an empty result file, fewer rows past the last
    annotated frame, boxes wholly outside a known image ``size`` = (width, height).
    """
    warnings: list[str] = []
    if len(tracks) == 0:
        warnings.append(f"{path}: the result file has no rows: every ground-truth box counts as a miss")
    elif length is not None:
        refuse_rows_past(tracks.frames, length, length_source, path, f"{{n}} of {len(tracks)} result rows",
                         "a result file of another sequence?")
    elif len(gt):
        last = int(gt.frames.max())
        past = np.flatnonzero(tracks.frames > last)
        if 2 * len(past) > len(tracks):  # most of the file lies after the annotated video: not this sequence's
            raise DatasetFormatError(
                f"{len(past)} of {len(tracks)} result rows lie past the last ground-truth frame {last} (up to frame "
                f"{int(tracks.frames.max())}): a result file of another sequence?", path, data_line(path, int(past[0])))
        if len(past):
            warnings.append(
                f"{path}: {len(past)} of {len(tracks)} result rows lie past the last ground-truth frame {last} "
                f"(up to frame {int(tracks.frames.max())}); they count as false positives")
    if size is not None and len(tracks):
        outside = outside_image(tracks.boxes, size)
        if outside.any():
            warnings.append(
                f"{path}: {int(outside.sum())} of {len(tracks)} result boxes lie wholly outside the "
                f"{size[0]}x{size[1]} image; they count as false positives")
    for message in warnings:
        warn(message)
    return warnings


#: a result file ending more than this share of the ground truth's frames before its last annotated frame is said
#: to (a tracker loses people at times, but rarely everyone for a tenth of a video)
EARLY_END_SHARE = 0.1


def pairing_warnings(gt_name: str, gt: GroundTruth, results_path: str | Path, tracks: Tracks,
                     other_sequences: Iterable[str] = ()) -> list[str]:
    """What suggests that a result file belongs to another sequence than its ground truth ``gt_name``: a file named
    for one of ``other_sequences`` (the ground truth's sibling sequences), or rows ending far before the last
    annotated frame. A file of another name (``test.txt``) says nothing. Scored anyway (the user may mean it); each
    is one line, printed and returned."""
    warnings: list[str] = []
    stem = Path(results_path).stem
    if stem.lower() != gt_name.lower() and stem.lower() in {o.lower() for o in other_sequences}:
        warnings.append(f"{results_path}: the result file is named {stem!r} but is scored against the ground truth "
                        f"of {gt_name!r}: mis-paired files?")
    if len(tracks) and len(gt):
        first, last, end = int(gt.frames.min()), int(gt.frames.max()), int(tracks.frames.max())
        if last - end > max(1, EARLY_END_SHARE * (last - first + 1)):
            warnings.append(f"{results_path}: the results end at frame {end} of the ground truth's {last} "
                            f"({gt_name}): a result file of a shorter sequence?")
    for message in warnings:
        warn(message)
    return warnings


def load_each(folders: Iterable[Path], load: Callable[[Path], Sequence], skip_bad: bool
              ) -> tuple[dict[str, Sequence], dict[str, str]]:
    """``load(folder)`` for each sequence folder, by the sequence's name: a folder that fails with a
    :class:`DatasetFormatError` raises, or with ``skip_bad`` is recorded (folder name -> reason) and loading goes on."""
    sequences: dict[str, Sequence] = {}
    skipped: dict[str, str] = {}
    for folder in folders:
        try:
            seq = load(folder)
        except DatasetFormatError as exc:
            if not skip_bad:
                raise
            skipped[folder.name] = str(exc)
            continue
        sequences[seq.name] = seq
    return sequences, skipped
