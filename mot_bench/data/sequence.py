"""The data model every loader produces and every command consumes.

A :class:`Sequence` is one video: its :class:`SequenceInfo`, lazy frame access (a :class:`FrameSource`),
optional ground truth (:class:`GroundTruth`, absent for a user's own video), optional detections read
from the dataset (:class:`Detections`, e.g. MOTChallenge ``det.txt``) and per-identity metadata.

Conventions, fixed for the whole project:
- frame numbers start at 1 (MOTChallenge and P-DESTRE files do too);
- boxes are ``x, y, w, h`` in pixels, top-left origin, float64;
- frames are ``uint8`` arrays of shape ``(H, W, 3)`` in **RGB** order (OpenCV's BGR is converted on read).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterator, Mapping, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from mot_bench.data.formats import DatasetTraits


@dataclass(frozen=True)
class SequenceInfo:
    """What is known about a video before any frame is decoded."""

    name: str
    fps: float
    width: int
    height: int
    length: int  # number of frames; frames are numbered 1..length
    dataset: str = ""  # dataset kind that produced it: "synthetic", "pdestre", "mot", "visdrone", "video"
    #: the protocol fold and split the sequence is played in (what ``reset(info)`` tells a tracker that keeps one
    #: model per fold); ``None`` / ``"all"`` on data without protocol folds, never a made-up fold 0
    fold: int | None = None
    split: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "fps": self.fps,
            "width": self.width,
            "height": self.height,
            "length": self.length,
            "dataset": self.dataset,
            "fold": self.fold,
            "split": self.split,
        }


IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")
VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".wmv", ".webm")


@runtime_checkable
class FrameSource(Protocol):
    """Lazy, random-access frames. ``source[k]`` is frame ``k`` (1-based) as RGB uint8 (H, W, 3).

    Each call returns a new array that the caller owns (environments hand it to users, who may modify it).
    """

    def __len__(self) -> int: ...

    def __getitem__(self, frame: int) -> np.ndarray: ...


class DeferredFrames:
    """A frame source opened on first use (``open_source()``, e.g. ``functools.partial(VideoFrames, path)``).

    A MOTChallenge folder whose ``seqinfo.ini`` gives the frame size and length need not open its video or read its
    first image (nor import OpenCV) for a tracker that never looks at pixels; a tracker that does gets the same
    frames, and an unreadable video or image folder is reported then, as the same one-line error.
    """

    def __init__(self, open_source: Callable[[], FrameSource], what: str) -> None:
        self._open_source = open_source
        self.what = what
        self._source: FrameSource | None = None

    def opened(self) -> FrameSource:
        if self._source is None:
            self._source = self._open_source()
        return self._source

    def __len__(self) -> int:
        return len(self.opened())

    def __getitem__(self, frame: int) -> np.ndarray:
        return self.opened()[frame]

    def __iter__(self) -> Iterator[np.ndarray]:
        for k in range(1, len(self) + 1):
            yield self[k]

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_source": None}  # a worker opens its own

    def __repr__(self) -> str:
        return f"DeferredFrames({self.what}, {'opened' if self._source is not None else 'not opened yet'})"


def _as_1d(values: Any, dtype: Any, n: int, default: Any) -> np.ndarray:
    if values is None:
        return np.full(n, default, dtype=dtype)
    arr = np.asarray(values, dtype=dtype).reshape(-1)
    if arr.shape[0] != n:
        raise ValueError(f"expected {n} values, got {arr.shape[0]}")
    return arr


def group_rows_by_frame(frames: np.ndarray) -> dict[int, np.ndarray]:
    """Map each frame number to its row indices, in stored (file) order."""
    order = np.argsort(frames, kind="stable")
    uniq, starts = np.unique(frames[order], return_index=True)
    bounds = list(starts) + [len(order)]
    return {int(f): order[bounds[i] : bounds[i + 1]] for i, f in enumerate(uniq)}


@dataclass
class GroundTruth:
    """Ground-truth boxes of one sequence, one row per (frame, identity).

    ``evaluated`` rows are scored. Rows with ``distractor`` set are not scored, and a tracker box matched to
    one (IoU >= 0.5) is removed before scoring (MOTChallenge distractor classes). Rows with neither are
    ignored entirely (e.g. MOTChallenge flag 0). ``ignore_regions`` are (frame, x, y, w, h) rows: tracker
    boxes with half or more of their area inside one are removed before scoring (VisDrone).
    ``attributes`` holds optional per-row integer columns (P-DESTRE soft biometrics) keyed by name.
    """

    frames: np.ndarray
    ids: np.ndarray
    boxes: np.ndarray
    visibility: np.ndarray = None  # type: ignore[assignment]
    evaluated: np.ndarray = None  # type: ignore[assignment]
    distractor: np.ndarray = None  # type: ignore[assignment]
    classes: np.ndarray = None  # type: ignore[assignment]
    ignore_regions: np.ndarray = None  # type: ignore[assignment]
    attributes: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.frames = np.asarray(self.frames, dtype=np.int64).reshape(-1)
        n = self.frames.shape[0]
        self.ids = _as_1d(self.ids, np.int64, n, 0)
        self.boxes = np.asarray(self.boxes, dtype=np.float64).reshape(n, 4)
        self.visibility = _as_1d(self.visibility, np.float64, n, 1.0)
        self.evaluated = _as_1d(self.evaluated, bool, n, True)
        self.distractor = _as_1d(self.distractor, bool, n, False)
        self.classes = _as_1d(self.classes, np.int64, n, 1)
        if self.ignore_regions is None:
            self.ignore_regions = np.zeros((0, 5), dtype=np.float64)
        self.ignore_regions = np.asarray(self.ignore_regions, dtype=np.float64).reshape(-1, 5)
        self.attributes = {k: _as_1d(v, np.int64, n, -1) for k, v in self.attributes.items()}
        self._index: dict[int, np.ndarray] | None = None

    def __len__(self) -> int:
        return int(self.frames.shape[0])

    def _frame_index(self) -> dict[int, np.ndarray]:
        if self._index is None:
            self._index = group_rows_by_frame(self.frames)
        return self._index

    def rows(self, frame: int) -> np.ndarray:
        """Row indices of ``frame`` in file order (empty when the frame has no boxes)."""
        return self._frame_index().get(int(frame), np.zeros(0, dtype=np.int64))

    def frame_numbers(self) -> np.ndarray:
        return np.array(sorted(self._frame_index()), dtype=np.int64)

    def identities(self) -> np.ndarray:
        return np.unique(self.ids[self.evaluated])

    def select(self, mask: np.ndarray) -> "GroundTruth":
        """A new GroundTruth with the rows where ``mask`` is true (ignore regions kept)."""
        mask = np.asarray(mask, dtype=bool)
        return GroundTruth(
            frames=self.frames[mask],
            ids=self.ids[mask],
            boxes=self.boxes[mask],
            visibility=self.visibility[mask],
            evaluated=self.evaluated[mask],
            distractor=self.distractor[mask],
            classes=self.classes[mask],
            ignore_regions=self.ignore_regions,
            attributes={k: v[mask] for k, v in self.attributes.items()},
        )

    def equals(self, other: "GroundTruth") -> bool:
        """Exact equality of every column (used by round-trip tests)."""
        if len(self) != len(other) or set(self.attributes) != set(other.attributes):
            return False
        pairs = [
            (self.frames, other.frames), (self.ids, other.ids), (self.boxes, other.boxes),
            (self.visibility, other.visibility), (self.evaluated, other.evaluated),
            (self.distractor, other.distractor), (self.classes, other.classes),
            (self.ignore_regions, other.ignore_regions),
        ] + [(self.attributes[k], other.attributes[k]) for k in self.attributes]
        return all(a.shape == b.shape and np.array_equal(a, b) for a, b in pairs)


@dataclass
class Detections:
    """Detector output for one sequence: rows (frame, x, y, w, h, score) kept in source order.

    Source order matters: reference trackers break ties by it, so ``frame(k)`` returns rows in the order
    they appear in the file.
    """

    frames: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray

    def __post_init__(self) -> None:
        self.frames = np.asarray(self.frames, dtype=np.int64).reshape(-1)
        n = self.frames.shape[0]
        self.boxes = np.asarray(self.boxes, dtype=np.float64).reshape(n, 4)
        self.scores = _as_1d(self.scores, np.float64, n, 1.0)
        self._index = group_rows_by_frame(self.frames)
        self._table = np.column_stack([self.boxes, self.scores])  # one indexing per frame, not two and a stack

    def __len__(self) -> int:
        return int(self.frames.shape[0])

    def frame(self, frame: int) -> np.ndarray:
        """The (N, 5) array ``x y w h score`` of ``frame``, in source order (a new array: the caller may edit it)."""
        idx = self._index.get(int(frame))
        if idx is None:
            return np.zeros((0, 5), dtype=np.float64)
        return self._table[idx]


@dataclass
class IdentityMeta:
    """What a dataset says about one identity (P-DESTRE: day and clothing; synthetic: body traits too)."""

    identity: int
    days: tuple[str, ...] = ()
    attributes: dict[str, Any] = field(default_factory=dict)


@dataclass
class Sequence:
    """One video with everything known about it. ``gt`` is None for a video without annotations."""

    info: SequenceInfo
    frames: FrameSource | None = None
    gt: GroundTruth | None = None
    detections: Detections | None = None
    identities: dict[int, IdentityMeta] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)  # e.g. {"day": "08-11-2019"}
    #: every file or folder the loader read for this sequence, by role ("gt", "detections", "seqinfo", "frames",
    #: "annotation", ...): what a run's cell key digests (:mod:`mot_bench.provenance`), so an edited file is noticed
    sources: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.info.name

    @property
    def has_frames(self) -> bool:
        return self.frames is not None

    def frame(self, k: int) -> np.ndarray:
        if self.frames is None:
            from mot_bench.errors import DatasetFormatError

            raise DatasetFormatError("this sequence has no frames (images or video) to decode", self.name)
        return self.frames[k]


@dataclass
class Dataset:
    """An ordered collection of sequences from one dataset spec, plus what was skipped while loading."""

    spec: str
    kind: str
    sequences: dict[str, Sequence]
    root: str | None = None
    skipped: dict[str, str] = field(default_factory=dict)  # sequence name -> reason (with --skip-bad)
    meta: dict[str, Any] = field(default_factory=dict)
    #: what the dataset is like, set by its loader from its format (None: its kind's registered format's); read it
    #: through :func:`mot_bench.data.formats.dataset_traits`, what commands ask instead of the kind's name
    traits: "DatasetTraits | None" = None

    def __iter__(self) -> Iterator[Sequence]:
        return iter(self.sequences.values())

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, name: str) -> Sequence:
        return self.sequences[name]

    def names(self) -> list[str]:
        return list(self.sequences)

    def identities(self) -> Mapping[int, IdentityMeta]:
        merged: dict[int, IdentityMeta] = {}
        for seq in self.sequences.values():
            for pid, meta in seq.identities.items():
                if pid in merged:
                    days = tuple(sorted(set(merged[pid].days) | set(meta.days)))
                    merged[pid] = IdentityMeta(pid, days, {**merged[pid].attributes, **meta.attributes})
                else:
                    merged[pid] = meta
        return merged


@dataclass
class Tracks:
    """A tracker's result for one sequence: rows (frame, track id, x, y, w, h, score) in any order.

    The same shape serves result files read back from disk and results produced by a run.
    """

    frames: np.ndarray
    ids: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.frames = np.asarray(self.frames, dtype=np.int64).reshape(-1)
        n = self.frames.shape[0]
        self.ids = _as_1d(self.ids, np.int64, n, 0)
        self.boxes = np.asarray(self.boxes, dtype=np.float64).reshape(n, 4)
        self.scores = _as_1d(self.scores, np.float64, n, 1.0)
        self._index: dict[int, np.ndarray] | None = None

    @classmethod
    def empty(cls) -> "Tracks":
        return cls(np.zeros(0), np.zeros(0), np.zeros((0, 4)), np.zeros(0))

    def __len__(self) -> int:
        return int(self.frames.shape[0])

    def rows(self, frame: int) -> np.ndarray:
        """Row indices of ``frame`` in stored order."""
        if self._index is None:
            self._index = group_rows_by_frame(self.frames)
        return self._index.get(int(frame), np.zeros(0, dtype=np.int64))

    def sorted(self) -> "Tracks":
        """Rows ordered by (frame, id): the canonical order written to result files."""
        order = np.lexsort((self.ids, self.frames))
        return Tracks(self.frames[order], self.ids[order], self.boxes[order], self.scores[order])


class ArrayFrames:
    """Frames held in memory as one (T, H, W, 3) uint8 RGB array: a FrameSource for generated or cached clips."""

    def __init__(self, frames: np.ndarray) -> None:
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise ValueError(f"frames must be a (T, H, W, 3) uint8 array, got {frames.shape} {frames.dtype}")
        self._frames = frames

    def __len__(self) -> int:
        return int(self._frames.shape[0])

    def __getitem__(self, frame: int) -> np.ndarray:
        if not 1 <= int(frame) <= len(self):
            raise IndexError(f"frame {frame} out of range 1..{len(self)}")
        return self._frames[int(frame) - 1].copy()
