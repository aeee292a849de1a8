"""CLEAR MOT (Bernardin & Stiefelhagen 2008) and identity counts exactly as TrackEval 1.3 computes them.

TrackEval is the MOTChallenge evaluator, the authority users compare with; it is not a dependency (its PyPI
metadata pulls in opencv-python), so :class:`ClearAccumulator` follows its ``metrics/clear.py``
(``CLEAR.eval_sequence``) step for step, frame by frame, because the environment's reward is each frame's
counts. Per frame with GT and tracker boxes:

1. score = ``1000 * [pair matched in the previous assignment step] + IoU``, 0 where IoU < 0.5 - eps; the
   Hungarian algorithm maximises it (so continuing a match beats any IoU, then summed IoU decides); an assigned
   pair counts when its score > eps;
2. a match is an ID switch when its GT id was last matched (any number of frames earlier) to another tracker id;
3. a frame without GT boxes or without tracker boxes is not an assignment step: its boxes are FP or FN and the
   previous step's matches carry over to the next one;
4. MT: an id matched in > 80 % of its frames, PT >= 20 %, ML the rest; Frag: per id, tracked segments - 1, a
   segment starting whenever an id is matched and was not matched in the previous assignment step.

Identity counts (IDTP/IDFP/IDFN) come from :mod:`mot_bench.metrics.identity`. ``tests/metrics/test_trackeval_reference.py``
checks every key equal to TrackEval's to 1e-9 on real and generated files, and keeps py-motmetrics as an
independent cross-check: its rules differ in four places (docs/metrics-trackeval.md), which the tests pin.

:data:`FAMILY` is the CLEAR + identity metric family (:mod:`mot_bench.metrics.family`); its formulas are
TrackEval's ``_compute_final_fields`` (documented in :mod:`mot_bench.metrics.summary`).
"""
from __future__ import annotations

from collections import Counter
from typing import Any, Mapping

import numpy as np

from mot_bench.lsap import linear_sum_assignment
from mot_bench.metrics.family import Counts, MetricFamily, MetricKey
from mot_bench.metrics.identity import IdentityAccumulator, identity_summary

CLEAR_THRESHOLD = 0.5  # TrackEval's CLEAR THRESHOLD: pairs with IoU < 0.5 - eps cannot match
CONTINUATION_BONUS = 1000.0  # TrackEval's score for keeping the previous assignment step's pair
MOSTLY_TRACKED = 0.8  # MT: matched in more than this share of the id's frames
PARTIALLY_TRACKED = 0.2  # PT: at least this share (and not MT)
_EPS = np.finfo(float).eps

COUNT_FIELDS = (
    "frames", "matches", "fp", "fn", "idsw", "gt", "predictions", "gt_ids",
    "mt", "pt", "ml", "frag", "idtp", "idfp", "idfn",
)  # integer counts; plus the float ``sum_iou``


class ClearAccumulator:
    """One sequence's CLEAR state, fed frame by frame (TrackEval's loop, see the module docstring)."""

    def __init__(self) -> None:
        self.identity = IdentityAccumulator()
        self.reset()

    def reset(self) -> None:
        self.identity.reset()
        self._frames = 0
        self._tp = self._fp = self._fn = self._idsw = self._predictions = 0
        self._sum_iou = 0.0
        self._last_match: dict[int, int] = {}  # GT id -> tracker id it was last matched to (ID switches)
        self._step_match: dict[int, int] = {}  # GT id -> tracker id matched in the previous assignment step
        self._frames_of: Counter[int] = Counter()  # GT id -> frames it is in
        self._matched_of: Counter[int] = Counter()  # GT id -> frames it is matched in
        self._segments: Counter[int] = Counter()  # GT id -> tracked segments

    def update(self, frame: Any, gt_ids: np.ndarray | None = None, track_ids: np.ndarray | None = None,
               iou: np.ndarray | None = None) -> dict[str, Any]:
        """Feed one frame, as a :class:`~mot_bench.metrics.preprocess.PreparedFrame` or as
        ``(frame, gt_ids, track_ids, iou)``; returns that frame's ``matches``, ``fn``, ``fp``, ``idsw``,
        ``sum_iou`` and the matched pairs' ids (``matched_gt``, ``matched_tracks``)."""
        if gt_ids is None:
            gt_ids, track_ids, iou = frame.gt_ids, frame.track_ids, frame.iou
        gt = np.asarray(gt_ids, dtype=np.int64).reshape(-1)
        tracks = np.asarray(track_ids, dtype=np.int64).reshape(-1)
        sim = np.asarray(iou, dtype=np.float64).reshape(len(gt), len(tracks))
        return self._update(gt, tracks, sim)

    def _update(self, gt: np.ndarray, tracks: np.ndarray, sim: np.ndarray) -> dict[str, Any]:
        self._frames += 1
        self._predictions += len(tracks)
        self.identity.update(gt, tracks, sim)
        gt_list = gt.tolist()
        self._frames_of.update(gt_list)
        if not len(gt) or not len(tracks):  # not an assignment step: the previous step's matches carry over
            self._fp += len(tracks)
            self._fn += len(gt)
            return _frame_events(0, len(gt), len(tracks), 0, 0.0, gt[:0], tracks[:0])

        step = self._step_match
        candidate = sim >= CLEAR_THRESHOLD - _EPS
        rows, cols = np.nonzero(candidate)  # row-major: rows ascending
        row_list, col_list = rows.tolist(), cols.tolist()
        # When no box has two candidates, every candidate pair (score > eps) is in the only optimal assignment, so
        # the Hungarian step would return exactly these, rows ascending as SciPy returns them: it runs otherwise only.
        if len(set(row_list)) != len(row_list) or len(set(col_list)) != len(col_list):
            previous = np.array([step.get(g, -1) for g in gt_list], dtype=np.int64)
            had_previous = np.array([g in step for g in gt_list], dtype=bool)
            score = sim + CONTINUATION_BONUS * ((tracks[None, :] == previous[:, None]) & had_previous[:, None])
            score[~candidate] = 0.0
            rows, cols = linear_sum_assignment(-score)
            matched = score[rows, cols] > _EPS
            rows, cols = rows[matched], cols[matched]
        matched_gt, matched_tracks = gt[rows], tracks[cols]

        idsw = 0
        last = self._last_match
        new_step: dict[int, int] = {}
        matched_gt_list = matched_gt.tolist()
        for g, t in zip(matched_gt_list, matched_tracks.tolist()):
            before = last.get(g)
            if before is not None and before != t:
                idsw += 1
            last[g] = t
            if g not in step:
                self._segments[g] += 1
            new_step[g] = t
        self._step_match = new_step
        self._matched_of.update(matched_gt_list)

        n = len(rows)
        sum_iou = 0.0
        for value in sim[rows, cols].tolist():  # summed one by one in match order, as TrackEval's sum() of NumPy
            sum_iou += value  # scalars does (not builtins.sum: on Python floats 3.12+ compensates the rounding)
        self._tp += n
        self._fn += len(gt) - n
        self._fp += len(tracks) - n
        self._idsw += idsw
        self._sum_iou += sum_iou
        return _frame_events(n, len(gt) - n, len(tracks) - n, idsw, sum_iou, matched_gt, matched_tracks)

    def counts(self) -> dict[str, Any]:
        """Totals of everything fed so far (ints, plus ``sum_iou``, the summed IoU of matches)."""
        mt = pt = 0
        for g, n in self._frames_of.items():
            share = self._matched_of.get(g, 0) / n
            if share > MOSTLY_TRACKED:
                mt += 1
            elif share >= PARTIALLY_TRACKED:
                pt += 1
        out: dict[str, Any] = {
            "frames": self._frames, "matches": self._tp, "fp": self._fp, "fn": self._fn, "idsw": self._idsw,
            "gt": self._tp + self._fn, "predictions": self._predictions, "gt_ids": len(self._frames_of),
            "mt": mt, "pt": pt, "ml": len(self._frames_of) - mt - pt,
            "frag": sum(s - 1 for s in self._segments.values() if s > 0),
        }
        out.update(self.identity.counts())
        out["sum_iou"] = self._sum_iou
        return out


def _frame_events(matches: int, fn: int, fp: int, idsw: int, sum_iou: float, matched_gt: np.ndarray,
                  matched_tracks: np.ndarray) -> dict[str, Any]:
    return {"matches": matches, "fn": fn, "fp": fp, "idsw": idsw, "sum_iou": sum_iou,
            "matched_gt": matched_gt, "matched_tracks": matched_tracks}


def _show(**positions: float) -> dict[str, float]:
    return positions


class ClearFamily(MetricFamily):
    """CLEAR MOT + identity metrics from the counts of :class:`ClearAccumulator` (kept at the top level of a
    result's ``counts``, the layout of metrics version 1)."""

    name = "clear"
    counts_key = None
    keys = (
        MetricKey("MOTA", "ratio", show=_show(run=0, leaderboard=0, eval=0, report=0, report_folds=0, report_bars=0),
                  undefined="no ground-truth box to score"),
        MetricKey("MOTP", "ratio", show=_show(run=1, leaderboard=1, eval=1, report=5, report_folds=3, report_bars=5)),
        MetricKey("IDF1", "ratio", show=_show(run=2, leaderboard=2, eval=2, report=1, report_folds=1, report_bars=1)),
        MetricKey("IDP", "ratio", show=_show(eval=3)),
        MetricKey("IDR", "ratio", show=_show(eval=4)),
        MetricKey("Precision", "ratio", heading="Prcn", show=_show(eval=5, report=7)),
        MetricKey("Recall", "ratio", heading="Rcll", show=_show(eval=6, report=8)),
        MetricKey("F1", "ratio", show=_show(run=4, leaderboard=6, eval=7, report=6, report_folds=4, report_bars=6)),
        MetricKey("IDSW", "count", better="lower", show=_show(run=5, leaderboard=7, eval=17, report=9, report_folds=5)),
        MetricKey("FP", "count", better="lower", show=_show(run=6, leaderboard=8, eval=15, report=10, report_folds=6)),
        MetricKey("FN", "count", better="lower", show=_show(run=7, leaderboard=9, eval=16, report=11, report_folds=7)),
        MetricKey("MT", "count", show=_show(eval=12, report=12)),
        MetricKey("PT", "count", better=None, show=_show(eval=13)),
        MetricKey("ML", "count", better="lower", show=_show(eval=14, report=13)),
        MetricKey("Frag", "count", better="lower", show=_show(eval=18, report=14)),
        MetricKey("GT", "count", better=None, show=_show(eval=11)),
        MetricKey("TP", "count", published=False),
        MetricKey("IDTP", "count", published=False),
        MetricKey("IDFP", "count", published=False, better="lower"),
        MetricKey("IDFN", "count", published=False, better="lower"),
        MetricKey("IDs", "count", published=False, better=None),
        MetricKey("frames", "count", published=False, better=None),
    )

    def accumulator(self) -> ClearAccumulator:
        return ClearAccumulator()

    def zero(self) -> Counts:
        out: Counts = {f: 0 for f in COUNT_FIELDS}
        out["sum_iou"] = 0.0
        return out

    def add(self, a: Mapping[str, Any], b: Mapping[str, Any]) -> Counts:
        out: Counts = {f: int(a[f]) + int(b[f]) for f in COUNT_FIELDS}
        out["sum_iou"] = float(a["sum_iou"]) + float(b["sum_iou"])
        return out

    def summarize(self, counts: Mapping[str, Any]) -> dict[str, Any]:
        tp, fp, fn, idsw = (int(counts[k]) for k in ("matches", "fp", "fn", "idsw"))
        gt = tp + fn
        return {  # TrackEval's _compute_final_fields, term for term
            "MOTA": (tp - fp - idsw) / max(1.0, gt),
            "MOTP": float(counts["sum_iou"]) / max(1.0, tp),
            **identity_summary(counts),
            "Precision": tp / max(1.0, tp + fp),
            "Recall": tp / max(1.0, gt),
            "F1": tp / max(1.0, tp + 0.5 * fn + 0.5 * fp),
            "IDSW": idsw,
            "FP": fp,
            "FN": fn,
            "MT": int(counts["mt"]),
            "PT": int(counts["pt"]),
            "ML": int(counts["ml"]),
            "Frag": int(counts["frag"]),
            "GT": int(counts["gt"]),
            "TP": tp,
            "IDTP": int(counts["idtp"]),
            "IDFP": int(counts["idfp"]),
            "IDFN": int(counts["idfn"]),
            "IDs": int(counts["gt_ids"]),
            "frames": int(counts["frames"]),
        }


FAMILY = ClearFamily()
