"""The detection-source plug-in API.

A detector is a class built from keyword hyper-parameters. ``reset(sequence, seed)`` at the start of a
sequence, then ``detect(frame_number, frame)`` returns an ``(N, 5)`` array ``x y w h score`` for that frame in
the detector's own output order (trackers break ties by it). Detectors that read pixels set
``needs_frames = True``; others get ``frame=None``.

Optional capabilities (methods a detector may have; a tracker that calls one declares it in its
``detector_methods``, and a run with a detector lacking it is refused in one line before anything is played):

``regress(frame_number, frame, boxes) -> (boxes, scores)``
    Re-localise the ``(M, 4) x y w h`` boxes of tracks from the previous frame in frame ``frame_number`` (the
    image ``frame``): ``(M, 4)`` boxes and ``(M,)`` scores in the same order, score in [0, 1] (how sure the
    detector is that a person is there; 0 for none). Tracktor-style trackers call it after ``detect`` of the same
    frame, so a network detector should keep that frame's outputs rather than run twice (the learned
    ``centernet`` detector does; it re-localises at the heatmap's peak near each box).

``detect_frames(frame_numbers, frames) -> list of (N, 5) arrays``
    Several frames of the sequence at once, in increasing order, each answered exactly as ``detect`` would.
    ``mot-bench detect`` and the detector-patch extraction call it through :func:`mot_bench.detector.detect_frames`
    a few frames at a time (:func:`mot_bench.detector.frames_per_chunk`); a tracking episode still asks one frame
    at a time. A network detector uses it to run frames concurrently, each at one thread
    (:meth:`mot_bench.threads.ThreadPolicy.map`), which keeps every box the same bits whatever the number of
    cores; a detector without it is asked frame by frame.

Register through the entry-point group ``mot_bench.detectors`` (the bundled ``oracle``, ``file`` and ``hog``
do), the :func:`mot_bench.plugins.register_detector` decorator, or a ``module:ClassName`` reference.
"""
from __future__ import annotations

import zlib
from typing import ClassVar

import numpy as np

from mot_bench.data.sequence import Sequence


def sequence_rng(seed: int, sequence_name: str, frame: int = 0) -> np.random.Generator:
    """A generator that depends only on (seed, sequence, frame).

    Detections of frame k are then the same whatever order frames are requested in and whichever worker
    process runs the sequence, which keeps parallel runs identical to sequential ones.
    """
    key = [int(seed) & 0xFFFFFFFF, zlib.crc32(sequence_name.encode("utf-8")), int(frame)]
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(key)))


class Detector:
    """Base class of detection sources."""

    needs_frames: ClassVar[bool] = False

    def reset(self, sequence: Sequence, seed: int = 0) -> None:
        self.sequence = sequence
        self.seed = int(seed)

    def detect(self, frame_number: int, frame: np.ndarray | None) -> np.ndarray:
        raise NotImplementedError
