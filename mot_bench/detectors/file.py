"""Detections read from disk: the sequence's own det.txt, or a folder of MOTChallenge det files."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mot_bench.data.sequence import Detections, Sequence
from mot_bench.detectors.base import Detector
from mot_bench.errors import DatasetFormatError


class FileDetector(Detector):
    """Detections from a file: the sequence's det/det.txt, or PATH/<sequence>.txt (MOTChallenge det format).

    Parameters:
        path: folder holding ``<sequence>.txt`` det files (default "": use the detections the dataset ships), or
            ``fold<K>/`` folders of them (what ``mot-bench detect --fold all --output DIR`` writes): the cell's
            fold's folder is read, so a per-fold detector's files replay fold by fold.
        min_score: drop detections scoring below this (default: keep all, as the reference trackers apply
            their own thresholds).
        fold: the tracking fold whose ``fold<K>/`` folder to read (the harness sets it per cell).
    """

    def __init__(self, path: str = "", min_score: float | None = None, fold: int | None = None) -> None:
        self.path = path
        self.min_score = None if min_score is None else float(min_score)
        self.fold = None if fold is None else int(fold)
        self._dets: Detections | None = None

    def folder(self) -> Path:
        """``path``, or its ``fold<K>`` folder when it holds per-fold folders."""
        base = Path(self.path)
        if not base.is_dir() or not any(p.is_dir() and p.name.startswith("fold") for p in base.iterdir()):
            return base
        if self.fold is None:
            raise DatasetFormatError("holds per-fold folders (fold<K>/): a run on a dataset without folds "
                                     "cannot choose one; pass path=DIR/fold<K>", base)
        folder = base / f"fold{self.fold}"
        if not folder.is_dir():
            raise DatasetFormatError(f"no folder fold{self.fold}/ for tracking fold {self.fold}", base)
        return folder

    def reset(self, sequence: Sequence, seed: int = 0) -> None:
        super().reset(sequence, seed)
        if self.path:
            from mot_bench.data.mot import read_mot_detections

            file = self.folder() / f"{sequence.name}.txt"
            if not file.is_file():
                raise DatasetFormatError(f"no detection file for sequence {sequence.name!r}", file)
            self._dets = read_mot_detections(file)
        elif sequence.detections is not None:
            self._dets = sequence.detections
        else:
            raise DatasetFormatError(
                "the dataset has no detections for this sequence (no det/det.txt); ask for --detector oracle "
                "or give --detector-param path=DIR",
                sequence.name,
            )
        if len(self._dets) == 0:
            from mot_bench.data.checks import warn

            source = self.folder() / f"{sequence.name}.txt" if self.path else sequence.meta.get("det_path", sequence.name)
            warn(f"{source}: the detection file has no rows: the tracker sees no detections in sequence "
                 f"{sequence.name!r}, so every ground-truth box counts as a miss")

    def detect(self, frame_number: int, frame: np.ndarray | None) -> np.ndarray:
        assert self._dets is not None, "reset() first"
        dets = self._dets.frame(frame_number)
        if self.min_score is not None:
            dets = dets[dets[:, 4] >= self.min_score]
        return dets
