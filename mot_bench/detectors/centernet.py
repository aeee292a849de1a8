"""The learned pedestrian detector (:mod:`mot_bench.detection`) as a detection source.

``--detector centernet`` runs the committed checkpoint of the cell's tracking fold
(``mot_bench/models/detector/centernet/fold<K>``, trained on that fold's learning videos only), so a tracking run
over all folds never detects on a video the detector learned from; ``--detector-param model=DIR`` runs any
checkpoint that ``mot-bench train --model detector`` wrote.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mot_bench.data.sequence import Sequence
from mot_bench.detectors.base import Detector
from mot_bench.errors import ConfigError


class CenterNetDetector(Detector):
    """Centre-heatmap pedestrian detector (CenterNet-style, Zhou et al. 2019), trained per tracking fold.

    Parameters:
        model: "centernet" (default: the committed checkpoint of ``fold``) or a checkpoint folder / model.pt.
        fold: tracking fold whose checkpoint to use (the harness sets it per cell).
        min_score: drop peaks scoring below this (default 0.05: a low threshold, so AP sees the whole curve and
            the trackers apply their own thresholds).
        nms_iou: IoU of cv2.dnn.NMSBoxes over the peaks (default 0.6; 1 = no NMS, CenterNet's own setting).
        threads: torch CPU threads (default 0: leave the process's setting; >= 15 fps at 640x360 needs about 1
            free core, see BENCHMARKS.md).
    """

    needs_frames = True

    def __init__(self, model: str = "centernet", fold: int = 0, min_score: float = 0.05, nms_iou: float = 0.6,
                 threads: int = 0) -> None:
        from mot_bench.detection.checkpoint import COMMITTED, committed_path, load_detector
        from mot_bench.detection.predict import Predictor

        if threads < 0:
            raise ConfigError(f"threads must be >= 0 (0: the process's torch threads), got {threads}")
        self.model_ref, self.fold, self.threads = model, int(fold), int(threads)
        path = committed_path(model, self.fold) if model in COMMITTED else Path(model)
        self.path = path
        net, self.config = load_detector(path)
        #: the weights file scored (the leaderboard records its SHA-256)
        self.checkpoint_file = path / "model.pt" if path.is_dir() else path
        self.predictor = Predictor(net, min_score=min_score, nms_iou=nms_iou)

    def reset(self, sequence: Sequence, seed: int = 0) -> None:
        super().reset(sequence, seed)

    def detect(self, frame_number: int, frame: np.ndarray | None) -> np.ndarray:
        if frame is None:
            raise ConfigError("the centernet detector needs frames")
        if self.threads:
            import torch

            old = torch.get_num_threads()
            torch.set_num_threads(self.threads)
            try:
                return self.predictor([frame])[0]
            finally:
                torch.set_num_threads(old)
        return self.predictor([frame])[0]
