"""Identity metrics (IDF1 / IDP / IDR; Ristani et al. 2016) exactly as TrackEval 1.3's ``metrics/identity.py``.

TrackEval counts, over the whole sequence, the frames in which each (GT id, tracker id) pair overlaps with
IoU >= 0.5 (every such pair of a frame, not only the pairs CLEAR matched), then finds the one-to-one assignment
of GT ids to tracker ids that minimises IDFN + IDFP; it solves that on a (G + T) x (G + T) matrix with dummy rows
and columns. Minimising IDFN + IDFP = (GT - IDTP) + (predictions - IDTP) is maximising IDTP, the summed overlap
count of the assigned pairs, so here the assignment is solved on the G x T count matrix itself (SciPy's
``linear_sum_assignment``, rectangular): the optimum, hence IDTP, IDFN and IDFP, is the same integer (tested
against TrackEval in ``tests/metrics/test_trackeval_reference.py``), and the solve is on a matrix a quarter the size.
"""
from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from mot_bench.lsap import linear_sum_assignment

IDENTITY_THRESHOLD = 0.5  # TrackEval's Identity THRESHOLD: a pair counts when IoU >= 0.5 (no epsilon)


class IdentityAccumulator:
    """Per-pair overlap counts of one sequence; ``counts`` solves the global id assignment."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._pairs: Counter[tuple[int, int]] = Counter()
        self._gt_dets = 0
        self._tracker_dets = 0

    def update(self, gt_ids: np.ndarray, track_ids: np.ndarray, iou: np.ndarray) -> None:
        """Feed one preprocessed frame: ``(N,)`` GT ids, ``(M,)`` tracker ids, their ``(N, M)`` IoU."""
        self._gt_dets += len(gt_ids)
        self._tracker_dets += len(track_ids)
        if len(gt_ids) and len(track_ids):
            rows, cols = np.nonzero(iou >= IDENTITY_THRESHOLD)
            if len(rows):
                self._pairs.update(zip(gt_ids[rows].tolist(), track_ids[cols].tolist()))

    def counts(self) -> dict[str, int]:
        """``idtp``, ``idfp``, ``idfn`` of everything fed."""
        idtp = 0
        if self._pairs:
            gt_index: dict[int, int] = {}
            tr_index: dict[int, int] = {}
            for g, t in self._pairs:
                gt_index.setdefault(g, len(gt_index))
                tr_index.setdefault(t, len(tr_index))
            overlap = np.zeros((len(gt_index), len(tr_index)))
            for (g, t), n in self._pairs.items():
                overlap[gt_index[g], tr_index[t]] = n
            rows, cols = linear_sum_assignment(-overlap)
            idtp = int(round(float(overlap[rows, cols].sum())))
        return {"idtp": idtp, "idfp": self._tracker_dets - idtp, "idfn": self._gt_dets - idtp}


def identity_summary(counts: Any) -> dict[str, float]:
    """IDF1, IDP, IDR from ``idtp``/``idfp``/``idfn`` (TrackEval's ``_compute_final_fields``)."""
    idtp, idfp, idfn = (float(counts[k]) for k in ("idtp", "idfp", "idfn"))
    return {
        "IDF1": idtp / max(1.0, idtp + 0.5 * idfp + 0.5 * idfn),
        "IDP": idtp / max(1.0, idtp + idfp),
        "IDR": idtp / max(1.0, idtp + idfn),
    }
