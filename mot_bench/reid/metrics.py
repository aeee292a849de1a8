"""Re-identification ranking metrics (CMC, mAP) the standard way, and mean-direction accuracy (eq. 13).

Ranking follows the widely used ``eval_market1501`` (PROTOCOL.md): sort the gallery by distance for each
query (stable sort, so ties keep gallery order); drop gallery entries with the same person AND the same
camera as the query; skip queries with no true match left; CMC is the cumulative first-match curve capped
at 1; AP is the mean precision at the ranks of the true matches; mAP the mean AP over valid queries.
Vectorised over blocks of queries so a large query set does not need a (Q, G) boolean matrix at once.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from mot_bench.errors import MotBenchError


@dataclass(frozen=True)
class RankScores:
    """CMC curve (index k = Rank-(k+1)), mAP, and how many queries were scored / skipped."""

    cmc: np.ndarray
    mAP: float
    num_valid: int
    num_skipped: int

    def rank(self, k: int) -> float:
        """Rank-k accuracy (1-based); beyond the curve's end the curve is flat."""
        return float(self.cmc[min(k, len(self.cmc)) - 1])


def cosine_distance(query: np.ndarray, gallery: np.ndarray) -> np.ndarray:
    """1 - cos for unit vectors; ranks exactly like Euclidean distance on the sphere (thesis 5.2.1)."""
    q = np.asarray(query, dtype=np.float64)
    g = np.asarray(gallery, dtype=np.float64)
    return 1.0 - q @ g.T


def rank_metrics(
    distmat: np.ndarray,
    q_pids: np.ndarray,
    g_pids: np.ndarray,
    q_cams: np.ndarray,
    g_cams: np.ndarray,
    max_rank: int = 20,
    block: int = 512,
) -> RankScores:
    """CMC up to ``max_rank`` and mAP from a (Q, G) distance matrix (smaller = more similar)."""
    distmat = np.asarray(distmat, dtype=np.float64)
    q_pids = np.asarray(q_pids).reshape(-1)
    g_pids = np.asarray(g_pids).reshape(-1)
    if distmat.ndim != 2 or distmat.shape != (q_pids.size, g_pids.size):
        raise ValueError(f"distance matrix {distmat.shape} does not match {q_pids.size} queries x {g_pids.size} gallery")
    return _ranked(lambda a, b: distmat[a:b], q_pids, g_pids, q_cams, g_cams, max_rank, block)


def embedding_rank_metrics(
    q_emb: np.ndarray,
    g_emb: np.ndarray,
    q_pids: np.ndarray,
    g_pids: np.ndarray,
    q_cams: np.ndarray,
    g_cams: np.ndarray,
    max_rank: int = 20,
    block: int = 512,
) -> RankScores:
    """:func:`rank_metrics` with cosine distances computed one block of queries at a time (bounded memory)."""
    q = np.asarray(q_emb, dtype=np.float64)
    g = np.asarray(g_emb, dtype=np.float64)
    if q.ndim != 2 or g.ndim != 2 or q.shape[1] != g.shape[1]:
        raise ValueError(f"embeddings must be (Q, D) and (G, D), got {q.shape} and {g.shape}")
    return _ranked(lambda a, b: cosine_distance(q[a:b], g), q_pids, g_pids, q_cams, g_cams, max_rank, block)


def _ranked(dist_block: Callable[[int, int], np.ndarray], q_pids: np.ndarray, g_pids: np.ndarray, q_cams: np.ndarray,
            g_cams: np.ndarray, max_rank: int, block: int) -> RankScores:
    q_pids, g_pids = np.asarray(q_pids).reshape(-1), np.asarray(g_pids).reshape(-1)
    q_cams, g_cams = np.asarray(q_cams).reshape(-1), np.asarray(g_cams).reshape(-1)
    if q_cams.size != q_pids.size or g_cams.size != g_pids.size:
        raise ValueError("camera arrays must match the pid arrays in length")
    if max_rank < 1:
        raise ValueError("max_rank must be >= 1")
    num_q, num_g = q_pids.size, g_pids.size
    if num_g == 0 or num_q == 0:
        raise MotBenchError(f"re-ID evaluation needs a non-empty query and gallery (got {num_q} queries, {num_g} gallery)")
    width = min(max_rank, num_g)
    cmc_sum = np.zeros(width, dtype=np.float64)
    ap_sum = 0.0
    valid = 0
    for start in range(0, num_q, block):
        stop = min(start + block, num_q)
        order = np.argsort(dist_block(start, stop), axis=1, kind="stable")
        same_pid = g_pids[order] == q_pids[start:stop, None]
        same_cam = g_cams[order] == q_cams[start:stop, None]
        keep = ~(same_pid & same_cam)
        match = same_pid & keep
        has_match = match.any(axis=1)
        if not has_match.any():
            continue
        keep, match = keep[has_match], match[has_match]
        pos = np.cumsum(keep, axis=1) - 1  # rank (0-based) of each kept entry among kept entries
        first = np.where(match, pos, num_g).min(axis=1)
        cmc_sum += (first[:, None] <= np.arange(width)[None, :]).sum(axis=0)
        hits = np.cumsum(match, axis=1)
        precision = np.where(match, hits / np.maximum(pos + 1.0, 1.0), 0.0)  # pos is -1 before the first kept entry
        ap_sum += float((precision.sum(axis=1) / match.sum(axis=1)).sum())
        valid += int(has_match.sum())
    if valid == 0:
        raise MotBenchError("no query has a true match in the gallery (after removing same-person same-camera entries)")
    cmc = cmc_sum / valid
    if width < max_rank:  # fewer gallery entries than ranks: the curve is flat after the last one
        cmc = np.concatenate([cmc, np.full(max_rank - width, cmc[-1])])
    return RankScores(cmc=cmc, mAP=ap_sum / valid, num_valid=valid, num_skipped=num_q - valid)


def nearest_direction(embeddings: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Eq. 13: index of the direction with the largest cosine similarity to each embedding."""
    sims = np.asarray(embeddings, dtype=np.float64) @ np.asarray(directions, dtype=np.float64).T
    return np.argmax(sims, axis=1)


def mean_direction_accuracy(
    embeddings: np.ndarray, pids: np.ndarray, directions: np.ndarray, class_pids: np.ndarray
) -> tuple[float | None, int]:
    """Share of samples whose nearest learned mean direction (eq. 13) is their own identity.

    Only samples whose identity was learned can be scored; returns (accuracy or None, samples scored).
    """
    pids = np.asarray(pids).reshape(-1)
    class_pids = np.asarray(class_pids).reshape(-1)
    known = np.isin(pids, class_pids)
    if not known.any():
        return None, 0
    predicted = class_pids[nearest_direction(np.asarray(embeddings)[known], directions)]
    return float(np.mean(predicted == pids[known])), int(known.sum())
