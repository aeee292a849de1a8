"""Frame sources over a video file or a folder of numbered images, and the ``video:PATH`` dataset.

Both sources follow the :class:`~mot_bench.data.sequence.FrameSource` protocol: ``source[k]`` is frame ``k``
(1-based) as an RGB ``uint8`` array of shape (H, W, 3). Trackers read frames in order, so
:class:`VideoFrames` keeps one capture open and reads forward; it seeks only on a jump.

Frame count of a video: ``CAP_PROP_FRAME_COUNT`` comes from the container header and can be wrong
(missing, an estimate from duration * fps, or larger than the real count for a truncated file).
:class:`VideoFrames` uses the header count when it is positive; when it is missing (<= 0) it counts the
frames by grabbing through the file once. ``count="scan"`` forces that count (exact, costs one pass over the
file). When the header over-states the count, reading a frame past the real end raises
:class:`~mot_bench.errors.DatasetFormatError` naming the frame, so a truncated video never yields silent
garbage; :meth:`VideoFrames.verify` scans the file and fixes ``len()`` to the frames really decodable.
"""
from __future__ import annotations

import os
import re
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import cv2
import numpy as np

from mot_bench.data.sequence import IMAGE_EXTENSIONS, Dataset, Sequence, SequenceInfo
from mot_bench.errors import DatasetFormatError

DEFAULT_FOLDER_FPS = 30.0  # an image folder says nothing about its frame rate; MOTChallenge/VisDrone use seqinfo

# Forward jumps: grab (decode without colour conversion) through the skipped frames, or seek. A seek decodes
# from the previous key frame, so its cost depends on the codec's key-frame spacing: short jumps always grab;
# longer ones compare the measured cost of a seek with that of grabbing (running averages per source).
_ALWAYS_GRAB = 8
_GRAB_BEFORE_MEASURED = 64


def _bgr_to_rgb(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


class VideoFrames:
    """Frames of a video file through ``cv2.VideoCapture`` (1-based, RGB uint8).

    One capture is kept open and read forward; random access seeks. Access is serialised by a lock, and the
    capture is re-opened lazily in a new process (it is dropped on pickling and after ``fork``).
    """

    def __init__(self, path: str | Path, count: str = "header") -> None:
        if count not in ("header", "scan"):
            raise ValueError(f"count must be 'header' or 'scan', not {count!r}")
        self.path = Path(path)
        if not self.path.exists():
            raise DatasetFormatError("video file does not exist", self.path)
        if not self.path.is_file():
            raise DatasetFormatError("not a video file (a folder? use an image folder source)", self.path)
        self._lock = threading.Lock()
        self._cap: cv2.VideoCapture | None = None
        self._pid = -1
        self._next = 1  # frame number the next cap.read() returns
        self._last: tuple[int, np.ndarray] | None = None  # (frame, BGR image) of the last decode
        self._seek_cost: float | None = None  # running mean seconds of a seek + read
        self._frame_cost: float | None = None  # running mean seconds of decoding one frame in order
        cap = self._open()
        ok, first = cap.read()
        if not ok or first is None:
            self.close()
            raise DatasetFormatError("video has no decodable frame (empty or corrupted file)", self.path)
        self._next = 2
        self._last = (1, first)
        self.height, self.width = int(first.shape[0]), int(first.shape[1])
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if np.isfinite(fps) and 0.0 < fps < 1000.0 else DEFAULT_FOLDER_FPS
        header = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        self.header_count = int(header) if np.isfinite(header) and header > 0 else 0
        self.length_verified = False
        if count == "scan" or self.header_count <= 0:
            self._length = self._scan()
        else:
            self._length = self.header_count

    # -- capture management -------------------------------------------------------------------------------
    def _open(self) -> cv2.VideoCapture:
        self.close()
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise DatasetFormatError(
                "cannot open video (not a video, unsupported codec, or corrupted file)", self.path
            )
        self._cap, self._pid, self._next = cap, os.getpid(), 1
        return cap

    def _capture(self) -> cv2.VideoCapture:
        if self._cap is None or self._pid != os.getpid():
            self._cap = None  # a capture inherited through fork is not ours to use
            return self._open()
        return self._cap

    def close(self) -> None:
        """Release the capture (it is re-opened on the next read)."""
        if self._cap is not None and self._pid == os.getpid():
            self._cap.release()
        self._cap = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_cap"] = None
        state["_lock"] = None
        state["_last"] = None
        state["_next"] = 1
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: cv2 may be gone already
            pass

    # -- counting -----------------------------------------------------------------------------------------
    def _scan(self) -> int:
        """Count decodable frames by grabbing through the whole file (exact, one pass)."""
        cap = self._open()
        n = 0
        while cap.grab():
            n += 1
        self._next = n + 1
        self._last = None
        self.length_verified = True
        if n == 0:
            raise DatasetFormatError("video has no decodable frame (empty or corrupted file)", self.path)
        return n

    def verify(self) -> int:
        """Scan the file, set ``len()`` to the number of decodable frames and return it."""
        with self._lock:
            self._length = self._scan()
        return self._length

    # -- access -------------------------------------------------------------------------------------------
    def __len__(self) -> int:
        return self._length

    def __iter__(self) -> Iterator[np.ndarray]:
        for k in range(1, len(self) + 1):
            yield self[k]

    def __getitem__(self, frame: int) -> np.ndarray:
        k = int(frame)
        if not 1 <= k <= self._length:
            raise IndexError(f"{self.path}: frame {k} is out of range 1..{self._length}")
        with self._lock:
            return _bgr_to_rgb(self._read_bgr(k))

    def _read_bgr(self, k: int) -> np.ndarray:
        if self._last is not None and self._last[0] == k and self._pid == os.getpid():
            return self._last[1]
        cap = self._capture()
        start = time.perf_counter()
        seek = not self._grab_ahead(k - self._next)
        if seek:
            cap.set(cv2.CAP_PROP_POS_FRAMES, k - 1)
            self._next = k
        decoded = 1
        while self._next < k:
            if not cap.grab():
                self._fail(k)
            self._next += 1
            decoded += 1
        ok, image = cap.read()
        if not ok or image is None:
            self._fail(k)
        self._next = k + 1
        elapsed = time.perf_counter() - start
        if seek:
            self._seek_cost = elapsed if self._seek_cost is None else 0.8 * self._seek_cost + 0.2 * elapsed
        else:
            per_frame = elapsed / decoded
            self._frame_cost = per_frame if self._frame_cost is None else 0.9 * self._frame_cost + 0.1 * per_frame
        if image.shape[0] != self.height or image.shape[1] != self.width:
            raise DatasetFormatError(
                f"frame {k} is {image.shape[1]}x{image.shape[0]} but frame 1 is {self.width}x{self.height}",
                self.path,
            )
        self._last = (k, image)
        return image

    def _grab_ahead(self, skip: int) -> bool:
        """Whether to reach a frame ``skip`` frames ahead by grabbing rather than seeking."""
        if skip < 0:
            return False
        if skip <= _ALWAYS_GRAB:
            return True
        if self._seek_cost is None or self._frame_cost is None:
            return skip <= _GRAB_BEFORE_MEASURED
        return skip * self._frame_cost <= self._seek_cost

    def _fail(self, k: int) -> None:
        self._next = -(10**9)  # position unknown: force a seek next time
        self._last = None
        claimed = "" if self.length_verified else f" (the header claims {self._length} frames)"
        raise DatasetFormatError(
            f"frame {k} cannot be decoded{claimed}: the video is truncated or corrupted", self.path
        )

    def __repr__(self) -> str:
        return f"VideoFrames({str(self.path)!r}, {self._length} frames, {self.width}x{self.height}, {self.fps:g} fps)"


def _natural_key(name: str) -> tuple[Any, ...]:
    """Sort key comparing digit runs as numbers: ``frame_2.png`` < ``frame_10.png``."""
    return tuple(int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name))


class ImageFolderFrames:
    """Frames stored as numbered image files (``000001.jpg`` ... as in MOTChallenge ``img1``, VisDrone).

    Frame ``k`` is the ``k``-th image in natural (numeric) file-name order. ``pattern`` is a glob that selects
    the files (default: every file with an image extension). Every image must have the size of the first.
    """

    def __init__(self, folder: str | Path, pattern: str | None = None) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            problem = "is not a folder" if self.folder.exists() else "does not exist"
            raise DatasetFormatError(f"image folder {problem}", self.folder)
        if pattern is None:
            files = [p for p in self.folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS]
        else:
            files = [p for p in self.folder.glob(pattern) if p.is_file()]
        if not files:
            wanted = pattern or "/".join(e.lstrip(".") for e in IMAGE_EXTENSIONS)
            raise DatasetFormatError(f"no image files ({wanted}) in folder", self.folder)
        self.files = sorted(files, key=lambda p: _natural_key(p.name))
        first = self._read(1)
        self.height, self.width = int(first.shape[0]), int(first.shape[1])

    def __len__(self) -> int:
        return len(self.files)

    def __iter__(self) -> Iterator[np.ndarray]:
        for k in range(1, len(self) + 1):
            yield self[k]

    def _read(self, k: int) -> np.ndarray:
        path = self.files[k - 1]
        image = cv2.imread(str(path), cv2.IMREAD_COLOR_RGB)
        if image is None:
            raise DatasetFormatError(f"cannot read image (frame {k}): unreadable or not an image", path)
        return image

    def __getitem__(self, frame: int) -> np.ndarray:
        k = int(frame)
        if not 1 <= k <= len(self.files):
            raise IndexError(f"{self.folder}: frame {k} is out of range 1..{len(self.files)}")
        image = self._read(k)
        if image.shape[0] != self.height or image.shape[1] != self.width:
            raise DatasetFormatError(
                f"image (frame {k}) is {image.shape[1]}x{image.shape[0]} but the first image is "
                f"{self.width}x{self.height}",
                self.files[k - 1],
            )
        return image

    def __repr__(self) -> str:
        return f"ImageFolderFrames({str(self.folder)!r}, {len(self.files)} frames, {self.width}x{self.height})"


def load_video(path: str | Path, fps: float | None = None, count: str = "header") -> Dataset:
    """The ``video:PATH`` dataset: one sequence from a video file or an image folder, without ground truth.

    ``fps`` overrides the rate (a video's own rate is used otherwise; an image folder defaults to 30).
    ``count="scan"`` counts a video's frames exactly instead of trusting its header.
    """
    path = Path(path)
    if not path.exists():
        raise DatasetFormatError("video file or image folder does not exist", path)
    frames: VideoFrames | ImageFolderFrames
    if path.is_dir():
        frames = ImageFolderFrames(path)
        rate = DEFAULT_FOLDER_FPS
        # MOTChallenge keeps images in <seq>/img1: name the sequence after <seq>, not "img1".
        name = path.resolve().parent.name if path.name == "img1" else path.name
    else:
        frames = VideoFrames(path, count=count)
        rate = frames.fps
        name = path.stem
    if fps is not None:
        if not (np.isfinite(fps) and fps > 0):
            from mot_bench.errors import ConfigError

            raise ConfigError(f"fps must be a positive number, not {fps!r}")
        rate = float(fps)
    info = SequenceInfo(name=name, fps=rate, width=frames.width, height=frames.height, length=len(frames), dataset="video")
    sequence = Sequence(info=info, frames=frames, gt=None, detections=None, meta={"source": str(path)},
                        sources={"frames": str(path)})
    return Dataset(spec=f"video:{path}", kind="video", sequences={name: sequence}, root=str(path))
