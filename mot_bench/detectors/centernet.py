"""The learned pedestrian detector (:mod:`mot_bench.centernet`) as a detection source.

``--detector centernet`` runs the committed checkpoint of the cell's tracking fold
(``mot_bench/models/detector/centernet/fold<K>``, trained on that fold's learning videos only), so a tracking run
over all folds never detects on a video the detector learned from; ``--detector-param model=DIR`` runs any
checkpoint that ``mot-bench train --model detector`` wrote.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mot_bench.data.sequence import Sequence
from mot_bench.detectors.base import Detector
from mot_bench.errors import ConfigError
from mot_bench.threads import ThreadPolicy

#: ``regress``'s window: the previous box's centre +- this fraction of its width and height (decode.relocalise)
REGRESS_WINDOW = 0.3


class CenterNetDetector(Detector):
    """Centre-heatmap pedestrian detector (CenterNet-style, Zhou et al. 2019), trained per tracking fold.

    Parameters:
        model: "centernet" (default: the committed checkpoint of ``fold``) or a checkpoint folder / model.pt.
        fold: tracking fold whose checkpoint to use (the harness sets it per cell).
        min_score: drop peaks scoring below this (default 0.05: a low threshold, so AP sees the whole curve and
            the trackers apply their own thresholds).
        nms_iou: IoU of cv2.dnn.NMSBoxes over the peaks (default 0.6; 1 = no NMS, CenterNet's own setting).
        threads: torch CPU threads (:class:`mot_bench.threads.ThreadPolicy`; default 1). The network's float
            results differ in the last bits between thread counts (1e-6 on its heatmap), so a count that followed
            the machine's load would move boxes: the default is fixed at 1, which never collapses beside other work
            (1.02x the best count there) but leaves a second idle core unused (1.5x slower than 2 threads on an idle
            2-core AMD EPYC; BENCHMARKS.md, bench_detect_threads).
            0 adapts to the free cores (fastest on a shared machine; boxes then may differ between runs).
        regress_window: the re-localisation window of ``regress`` (default 0.3: the previous box's centre +- 0.3 of
            its width and height; :func:`mot_bench.centernet.decode.relocalise` says why).

    Re-localisation (``regress(frame_number, frame, boxes)``, what Tracktor-style trackers call): the heatmap's peak
    near each given box and the box regressed at it. The network's dense outputs of the last frame are kept, so a
    tracker re-localising in the frame the harness has just detected on costs no second network pass.
    """

    needs_frames = True

    def __init__(self, model: str = "centernet", fold: int = 0, min_score: float = 0.05, nms_iou: float = 0.6,
                 threads: int = 1, regress_window: float = REGRESS_WINDOW) -> None:
        from mot_bench.centernet.checkpoint import COMMITTED, committed_path, load_detector
        from mot_bench.centernet.predict import Predictor

        if not regress_window > 0:
            raise ConfigError(f"regress_window must be > 0 (a fraction of the box's size), got {regress_window}")
        self.model_ref, self.fold, self.threads = model, int(fold), int(threads)
        self.policy = ThreadPolicy(self.threads)
        self.regress_window = float(regress_window)
        path = committed_path(model, self.fold) if model in COMMITTED else Path(model)
        self.path = path
        net, self.config = load_detector(path)
        #: the weights file scored (the leaderboard records its SHA-256; a run's cell key digests it)
        self.checkpoint_file = path / "model.pt" if path.is_dir() else path
        self.model_files = {"detector weights": self.checkpoint_file}
        self.predictor = Predictor(net, min_score=min_score, nms_iou=nms_iou)
        self._dense: tuple[int, tuple[int, ...], Any] | None = None  # (frame number, frame shape, dense outputs)
        self.network_passes = 0  # frames the network ran on since reset (a cached frame is not run again)

    def training_fingerprint(self) -> dict[str, Any] | None:
        """What the checkpoint learned from (the harness warns when it meets another kind of data)."""
        from mot_bench.data.fingerprint import recorded_fingerprint

        return recorded_fingerprint(self.config)

    def reset(self, sequence: Sequence, seed: int = 0) -> None:
        super().reset(sequence, seed)
        self._dense = None
        self.network_passes = 0

    def _outputs(self, frame_number: int, frame: np.ndarray | None) -> Any:
        """The dense outputs on ``frame``: the cached ones when this frame number (and size) was the last one run."""
        if frame is None:
            raise ConfigError("the centernet detector needs frames")
        shape = tuple(getattr(frame, "shape", ()))
        if self._dense is not None and self._dense[0] == frame_number and self._dense[1] == shape:
            return self._dense[2]
        with self.policy.torch():
            dense = self.predictor.dense([frame])
        self.network_passes += 1
        self._dense = (int(frame_number), shape, dense)
        return dense

    def detect(self, frame_number: int, frame: np.ndarray | None) -> np.ndarray:
        return self.predictor.decode(self._outputs(frame_number, frame))[0]

    def regress(self, frame_number: int, frame: np.ndarray | None, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Re-localise ``(M, 4) x y w h`` boxes of the previous frame in this one: ``(M, 4)`` boxes, ``(M,)`` scores
        (the heatmap value at the peak found; 0 where the window lies outside the map)."""
        from mot_bench.centernet.decode import relocalise

        dense = self._outputs(frame_number, frame)
        assert frame is not None  # _outputs refuses None
        return relocalise(*dense, boxes, self.regress_window, (frame.shape[1], frame.shape[0]))
