"""HOTA, DetA and AssA (Luiten et al., IJCV 2021) exactly as TrackEval's ``metrics/hota.py`` computes them.

TrackEval is not a dependency (its PyPI builds pull in opencv-python); this module re-implements its
algorithm step for step, and ``tests/metrics/test_metrics_hota.py`` pins values that TrackEval 1.3.0 produced on the
real sequences. The steps, for one sequence:

1. For every frame, the soft "potential match" count of each (GT id, tracker id) pair is increased by
   ``S / (rowsum(S) + colsum(S) - S)`` where ``S`` is the frame's IoU matrix (0 where that denominator <= eps).
2. Global alignment ``A = potential / (n_gt_id + n_tr_id - potential)`` (n_* = detections of that id).
3. Per frame, the Hungarian algorithm maximises ``A[gt, tr] * S``; for each alpha in 0.05, 0.10 .. 0.95 a
   pair counts as a true positive when ``S >= alpha - eps``. Unmatched boxes are FN / FP.
4. Per alpha: ``AssA = sum_pairs m * m / max(1, n_gt + n_tr - m) / max(1, TP)`` (m = TP count of the pair),
   ``DetA = TP / max(1, TP + FN + FP)``, ``HOTA = sqrt(DetA * AssA)``; reported values are means over alpha.

All quantities are kept as sums over frames and pairs (:class:`HotaCounts`) so that several sequences
combine as TrackEval's ``combine_sequences`` does: TP/FN/FP summed, AssA/AssRe/AssPr weighted by TP.
:data:`FAMILY` is the HOTA metric family (:mod:`mot_bench.metrics.family`), counts under ``counts["hota"]``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Iterable, Mapping, Sequence

import numpy as np

from mot_bench.lsap import linear_sum_assignment
from mot_bench.metrics.family import Counts, MetricFamily, MetricKey

ALPHAS = np.arange(0.05, 0.99, 0.05)  # TrackEval's array_labels: 19 thresholds
_EPS = np.finfo(float).eps


def _zeros() -> np.ndarray:
    return np.zeros(len(ALPHAS), dtype=np.float64)


@dataclass
class HotaCounts:
    """Per-alpha sums from which HOTA and its sub-metrics are computed (additive over sequences)."""

    tp: np.ndarray = field(default_factory=_zeros)
    fn: np.ndarray = field(default_factory=_zeros)
    fp: np.ndarray = field(default_factory=_zeros)
    ass_a: np.ndarray = field(default_factory=_zeros)  # sum over pairs of m * AssA_pair (= AssA * TP)
    ass_re: np.ndarray = field(default_factory=_zeros)
    ass_pr: np.ndarray = field(default_factory=_zeros)
    loc: np.ndarray = field(default_factory=_zeros)  # sum of IoU of the true positives (= LocA * TP)

    _FIELDS: ClassVar[tuple[str, ...]] = ("tp", "fn", "fp", "ass_a", "ass_re", "ass_pr", "loc")

    def __add__(self, other: "HotaCounts") -> "HotaCounts":
        return HotaCounts(*(getattr(self, f) + getattr(other, f) for f in self._FIELDS))

    def to_dict(self) -> dict[str, list[float]]:
        """JSON-friendly form (lists of 19 numbers; tp/fn/fp are integral)."""
        return {f: [float(v) for v in getattr(self, f)] for f in self._FIELDS}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "HotaCounts":
        return cls(*(np.asarray(data[f], dtype=np.float64).reshape(len(ALPHAS)) for f in cls._FIELDS))

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-alpha HOTA, DetA, AssA, DetRe, DetPr, AssRe, AssPr, LocA (TrackEval's final fields)."""
        tp, fn, fp = self.tp, self.fn, self.fp
        det_re = tp / np.maximum(1.0, tp + fn)
        det_pr = tp / np.maximum(1.0, tp + fp)
        det_a = tp / np.maximum(1.0, tp + fn + fp)
        ass_a = self.ass_a / np.maximum(1.0, tp)
        return {
            "HOTA": np.sqrt(det_a * ass_a),
            "DetA": det_a,
            "AssA": ass_a,
            "DetRe": det_re,
            "DetPr": det_pr,
            "AssRe": self.ass_re / np.maximum(1.0, tp),
            "AssPr": self.ass_pr / np.maximum(1.0, tp),
            "LocA": np.maximum(1e-10, self.loc) / np.maximum(1e-10, tp),
        }

    def summary(self) -> dict[str, float]:
        """Means over alpha, as TrackEval reports them; plus HOTA(0) and LocA(0) at alpha = 0.05."""
        arrays = self.arrays()
        out = {name: float(np.mean(values)) for name, values in arrays.items()}
        out["HOTA(0)"] = float(arrays["HOTA"][0])
        out["LocA(0)"] = float(arrays["LocA"][0])
        return out


def _relabel(ids_per_frame: Sequence[np.ndarray]) -> tuple[list[np.ndarray], int]:
    """Map arbitrary ids to 0..K-1 (TrackEval relabels ids to be contiguous the same way)."""
    if not ids_per_frame:
        return [], 0
    all_ids = np.concatenate([np.asarray(i, dtype=np.int64).reshape(-1) for i in ids_per_frame])
    uniq, labels = np.unique(all_ids, return_inverse=True)
    ends = np.cumsum([len(i) for i in ids_per_frame]).tolist()
    return [labels[lo:hi] for lo, hi in zip([0, *ends[:-1]], ends)], len(uniq)


def hota_counts(frames: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> HotaCounts:
    """HOTA sums of one sequence from per-frame ``(gt_ids, tracker_ids, iou)`` after preprocessing."""
    frames = list(frames)
    res = HotaCounts()
    gt_ids, n_gt = _relabel([f[0] for f in frames])
    tr_ids, n_tr = _relabel([f[1] for f in frames])
    sims = [np.asarray(f[2], dtype=np.float64).reshape(len(g), len(t)) for f, g, t in zip(frames, gt_ids, tr_ids)]
    num_gt = sum(len(g) for g in gt_ids)
    num_tr = sum(len(t) for t in tr_ids)
    if num_tr == 0 or num_gt == 0:
        # TrackEval's early exits: everything is a miss (or a false positive); LocA defaults to 1.
        res.fn += num_gt
        res.fp += num_tr
        return res

    # Every (GT, tracker) pair of every frame as one array, row-major per frame: the element-wise steps below run
    # on all pairs at once (the same operations per element, so the same bits as frame by frame); only the sums
    # over a frame's rows and columns and the assignment stay per frame (NumPy's pairwise summation order).
    n_g = np.array([len(g) for g in gt_ids], dtype=np.int64)
    n_t = np.array([len(t) for t in tr_ids], dtype=np.int64)
    sizes = n_g * n_t
    starts = np.cumsum(sizes) - sizes
    pair_sim = np.concatenate([sim.reshape(-1) for sim in sims])
    frame_of = np.repeat(np.arange(len(sims)), sizes)
    local = np.arange(len(pair_sim)) - starts[frame_of]
    width = np.maximum(n_t[frame_of], 1)
    g_row = (np.cumsum(n_g) - n_g)[frame_of] + local // width  # the pair's row in the concatenated GT ids
    t_col = (np.cumsum(n_t) - n_t)[frame_of] + local % width
    pair_gt_id, pair_tr_id = np.concatenate(gt_ids)[g_row], np.concatenate(tr_ids)[t_col]
    pair_key = pair_gt_id * n_tr + pair_tr_id

    # Pass 1: soft potential matches and detection counts per id.
    gt_count = np.bincount(np.concatenate(gt_ids), minlength=n_gt).astype(np.float64)[:, None]
    tr_count = np.bincount(np.concatenate(tr_ids), minlength=n_tr).astype(np.float64)[None, :]
    col_sums = [sim.sum(0) for sim in sims]
    row_sums = [sim.sum(1) for sim in sims]
    denom = np.concatenate(col_sums)[t_col] + np.concatenate(row_sums)[g_row] - pair_sim
    sim_iou = np.zeros_like(pair_sim)
    np.divide(pair_sim, denom, out=sim_iou, where=denom > _EPS)
    # summed per pair in frame order from 0, as adding each frame's matrix in turn does (a pair is once per frame)
    potential = np.bincount(pair_key, weights=sim_iou, minlength=n_gt * n_tr).reshape(n_gt, n_tr)
    alignment = potential / (gt_count + tr_count - potential)

    # Pass 2: per-frame optimal matching; a pair passing alpha_k passes every smaller alpha too, so
    # each match is recorded once with the number of alphas it passes.
    thresholds = ALPHAS - _EPS
    n_alpha = len(ALPHAS)
    neg_score = -(alignment.reshape(-1)[pair_key] * pair_sim)
    matched_pairs: list[np.ndarray] = []
    for n_rows, n_cols, start, size in zip(n_g.tolist(), n_t.tolist(), starts.tolist(), sizes.tolist()):
        if size:
            rows, cols = linear_sum_assignment(neg_score[start:start + size].reshape(n_rows, n_cols))
            matched_pairs.append(start + rows * n_cols + cols)
    match_g: list[np.ndarray] = []
    match_t: list[np.ndarray] = []
    k_all = np.zeros(0, dtype=np.int64)
    if matched_pairs:
        lengths = [len(p) for p in matched_pairs]
        matched = np.concatenate(matched_pairs)
        matched_sim = pair_sim[matched]
        passes = matched_sim[None, :] >= thresholds[:, None]  # (alpha, match)
        located = passes * matched_sim[None, :]
        bounds = np.cumsum(lengths).tolist()
        for lo, hi in zip([0, *bounds[:-1]], bounds):
            res.loc += located[:, lo:hi].sum(axis=1)  # per frame, in this order: float sums
        k_all = passes.sum(axis=0)
        match_g, match_t = [pair_gt_id[matched]], [pair_tr_id[matched]]

    # TP per alpha: the matches passing it (integer counts, so summing them at once is exact); FN / FP the rest.
    res.tp += np.bincount(k_all, minlength=n_alpha + 1)[::-1].cumsum()[::-1][1:]
    res.fn += num_gt - res.tp
    res.fp += num_tr - res.tp
    if not match_g:
        return res
    # Sparse per-pair counts: hist[p, k] = matches of pair p that passed exactly k thresholds;
    # m[p, a] = matches of pair p counted at alpha a (those passing more than a thresholds).
    g_all, t_all = np.concatenate(match_g), np.concatenate(match_t)
    keys, inverse = np.unique(g_all * n_tr + t_all, return_inverse=True)
    hist = np.zeros((len(keys), n_alpha + 1))
    np.add.at(hist, (inverse, k_all), 1)
    m = np.cumsum(hist[:, ::-1], axis=1)[:, ::-1][:, 1:]  # (pairs, alpha)
    pair_gt = gt_count[keys // n_tr, 0][:, None]
    pair_tr = tr_count[0, keys % n_tr][:, None]
    res.ass_a += np.sum(m * (m / np.maximum(1, pair_gt + pair_tr - m)), axis=0)
    res.ass_re += np.sum(m * (m / np.maximum(1, pair_gt)), axis=0)
    res.ass_pr += np.sum(m * (m / np.maximum(1, pair_tr)), axis=0)
    return res


class HotaAccumulator:
    """One sequence's preprocessed frames, kept until ``counts``: HOTA's global alignment needs all of them."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def update(self, prepared: Any) -> None:
        """Feed one :class:`~mot_bench.metrics.preprocess.PreparedFrame`."""
        self._frames.append((prepared.gt_ids, prepared.track_ids, prepared.iou))

    def counts(self) -> Counts:
        return hota_counts(self._frames).to_dict()


class HotaFamily(MetricFamily):
    """HOTA / DetA / AssA (and DetRe, DetPr, AssRe, AssPr, LocA) from :class:`HotaCounts` sums."""

    name = "hota"
    counts_key = "hota"
    keys = (
        MetricKey("HOTA", "ratio", show={"run": 3, "leaderboard": 3, "eval": 8, "report": 2, "report_folds": 2,
                                         "report_bars": 2}),
        MetricKey("DetA", "ratio", show={"leaderboard": 4, "eval": 9, "report": 3, "report_bars": 3}),
        MetricKey("AssA", "ratio", show={"leaderboard": 5, "eval": 10, "report": 4, "report_bars": 4}),
        MetricKey("DetRe", "ratio", published=False),
        MetricKey("DetPr", "ratio", published=False),
        MetricKey("AssRe", "ratio", published=False),
        MetricKey("AssPr", "ratio", published=False),
        MetricKey("LocA", "ratio", published=False),
    )

    def accumulator(self) -> HotaAccumulator:
        return HotaAccumulator()

    def zero(self) -> Counts:
        return HotaCounts().to_dict()

    def add(self, a: Mapping[str, Any], b: Mapping[str, Any]) -> Counts:
        return (HotaCounts.from_dict(a) + HotaCounts.from_dict(b)).to_dict()

    def summarize(self, counts: Mapping[str, Any]) -> dict[str, Any]:
        summary = HotaCounts.from_dict(counts).summary()
        return {k.name: summary[k.name] for k in self.keys}


FAMILY = HotaFamily()
