"""OpenCV's HOG + linear SVM people detector (Dalal & Triggs): a real image-based detector with no weights to download."""
from __future__ import annotations

import numpy as np

from mot_bench.data.sequence import Sequence
from mot_bench.detectors.base import Detector


HOG_WINDOW = (64, 128)  # (width, height) of the default people detector's window
MIN_PERSON_HEIGHT = 96  # px: the window's person (~96 of its 128 px, with margins): smaller people are missed
_NOTED: set[tuple[str, float]] = set()


class HOGDetector(Detector):
    """OpenCV HOG people detector (Dalal-Triggs default SVM), scores squashed to (0, 1) by a logistic.

    Parameters (OpenCV ``detectMultiScale`` defaults unless noted):
        upscale: resize factor applied before detection (default 1.0). The SVM window is 64x128 px and finds
            people about 96 px tall and taller: at the default 1.0 smaller people (most drone footage) are
            missed, so give ``--detector-param upscale=K`` with K about 96 / their height (cost grows with
            K squared). A warning says so when a sequence's annotated people are smaller.
        win_stride: window stride in pixels (default 8).
        scale: image pyramid step (default 1.05).
        hit_threshold: SVM margin threshold (default 0.0).
        group_threshold: rectangle grouping threshold (default 2).
        score_offset: logistic offset: score = 1 / (1 + exp(-(margin - score_offset))) (default 0.0).
    """

    needs_frames = True

    def __init__(
        self,
        upscale: float = 1.0,
        win_stride: int = 8,
        scale: float = 1.05,
        hit_threshold: float = 0.0,
        group_threshold: int = 2,
        score_offset: float = 0.0,
    ) -> None:
        if upscale <= 0:
            raise ValueError(f"upscale must be > 0, got {upscale}")
        if win_stride < 1:
            raise ValueError(f"win_stride must be >= 1, got {win_stride}")
        if scale <= 1.0:
            raise ValueError(f"scale must be > 1, got {scale}")
        self.upscale = float(upscale)
        self.win_stride = int(win_stride)
        self.scale = float(scale)
        self.hit_threshold = float(hit_threshold)
        self.group_threshold = int(group_threshold)
        self.score_offset = float(score_offset)
        import cv2  # on use: listing the detectors (mot-bench list) needs no OpenCV

        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())

    def reset(self, sequence: Sequence, seed: int = 0) -> None:
        super().reset(sequence, seed)
        self._warn_if_too_small(sequence)

    def _warn_if_too_small(self, sequence: Sequence) -> None:
        """One warning per sequence when its annotated people are too small for the window at this upscale."""
        gt = sequence.gt
        if gt is None or not gt.evaluated.any() or (sequence.name, self.upscale) in _NOTED:
            return
        height = float(np.median(gt.boxes[gt.evaluated, 3]))
        if height * self.upscale >= MIN_PERSON_HEIGHT:
            return
        _NOTED.add((sequence.name, self.upscale))
        from mot_bench.data.checks import warn

        need = int(np.ceil(10 * MIN_PERSON_HEIGHT / height)) / 10
        warn(f"hog detector: the people of sequence {sequence.name!r} are {height:.0f} px tall (median), and with "
             f"upscale={self.upscale:g} its 64x128 window finds people from about {MIN_PERSON_HEIGHT} px: most "
             f"will be missed; try --detector-param upscale={need:g}")

    def detect(self, frame_number: int, frame: np.ndarray | None) -> np.ndarray:
        if frame is None:
            raise ValueError("the hog detector needs frames")
        import cv2

        image = frame
        if self.upscale != 1.0:
            image = cv2.resize(frame, None, fx=self.upscale, fy=self.upscale, interpolation=cv2.INTER_LINEAR)
        if image.shape[0] < HOG_WINDOW[1] or image.shape[1] < HOG_WINDOW[0]:
            # no window fits; OpenCV 5.1's detectMultiScale segfaults on such an image instead of returning nothing
            return np.zeros((0, 5), dtype=np.float64)
        rects, weights = self._hog.detectMultiScale(
            cv2.cvtColor(image, cv2.COLOR_RGB2GRAY),
            hitThreshold=self.hit_threshold,
            winStride=(self.win_stride, self.win_stride),
            scale=self.scale,
            groupThreshold=self.group_threshold,
        )
        if len(rects) == 0:
            return np.zeros((0, 5), dtype=np.float64)
        boxes = np.asarray(rects, dtype=np.float64).reshape(-1, 4) / self.upscale
        margin = np.asarray(weights, dtype=np.float64).reshape(-1)
        scores = 1.0 / (1.0 + np.exp(-(margin - self.score_offset)))
        return np.column_stack([boxes, scores])
