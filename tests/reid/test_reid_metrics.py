"""Re-ID ranking metrics against a per-query brute-force reference written from the protocol text."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mot_bench.errors import MotBenchError
from mot_bench.reid.evaluate import score_embeddings, summarise_folds
from mot_bench.reid.metrics import cosine_distance, embedding_rank_metrics, mean_direction_accuracy, rank_metrics


def brute_force(dist, q_pids, g_pids, q_cams, g_cams, max_rank):
    """One query at a time, with Python lists: the eval_market1501 rules as PROTOCOL.md states them."""
    cmc_total = [0.0] * max_rank
    aps = []
    for i in range(len(q_pids)):
        order = sorted(range(len(g_pids)), key=lambda j: (dist[i][j], j))
        kept = [j for j in order if not (g_pids[j] == q_pids[i] and g_cams[j] == q_cams[i])]
        good = [g_pids[j] == q_pids[i] for j in kept]
        if not any(good):
            continue
        first = good.index(True)
        for k in range(max_rank):
            cmc_total[k] += 1.0 if first <= k else 0.0
        hits, precisions = 0, []
        for r, g in enumerate(good):
            if g:
                hits += 1
                precisions.append(hits / (r + 1))
        aps.append(sum(precisions) / len(precisions))
    if not aps:
        return None
    return [c / len(aps) for c in cmc_total], sum(aps) / len(aps), len(aps)


@st.composite
def ranking_problem(draw):
    nq = draw(st.integers(1, 7))
    ng = draw(st.integers(1, 12))
    n_ids = draw(st.integers(1, 4))
    q_pids = draw(st.lists(st.integers(0, n_ids), min_size=nq, max_size=nq))
    g_pids = draw(st.lists(st.integers(0, n_ids), min_size=ng, max_size=ng))
    q_cams = draw(st.lists(st.integers(0, 2), min_size=nq, max_size=nq))
    g_cams = draw(st.lists(st.integers(0, 2), min_size=ng, max_size=ng))
    # few distinct values so ties happen: both sides must break them by gallery order
    dist = draw(st.lists(st.lists(st.sampled_from([0.0, 0.25, 0.5, 1.0, 2.0]), min_size=ng, max_size=ng),
                         min_size=nq, max_size=nq))
    max_rank = draw(st.integers(1, 15))
    block = draw(st.integers(1, 8))
    return dist, q_pids, g_pids, q_cams, g_cams, max_rank, block


@settings(max_examples=300, deadline=None)
@given(ranking_problem())
def test_rank_metrics_match_brute_force(problem):
    dist, q_pids, g_pids, q_cams, g_cams, max_rank, block = problem
    ref = brute_force(dist, q_pids, g_pids, q_cams, g_cams, max_rank)
    args = (np.array(dist), np.array(q_pids), np.array(g_pids), np.array(q_cams), np.array(g_cams))
    if ref is None:
        with pytest.raises(MotBenchError, match="no query has a true match"):
            rank_metrics(*args, max_rank=max_rank, block=block)
        return
    got = rank_metrics(*args, max_rank=max_rank, block=block)
    np.testing.assert_allclose(got.cmc, ref[0], rtol=0, atol=1e-12)
    assert got.mAP == pytest.approx(ref[1], abs=1e-12)
    assert got.num_valid == ref[2]
    assert got.num_skipped == len(q_pids) - ref[2]
    assert np.all(np.diff(got.cmc) >= -1e-15) and got.cmc[-1] <= 1.0


def test_hand_worked_example():
    # query pid 1 cam 0; gallery sorted by distance: [pid1 cam0 (dropped), pid2, pid1 cam1, pid3, pid1 cam2]
    dist = np.array([[0.0, 0.1, 0.2, 0.3, 0.4]])
    scores = rank_metrics(dist, np.array([1]), np.array([1, 2, 1, 3, 1]), np.array([0]), np.array([0, 0, 1, 0, 2]),
                          max_rank=4)
    # kept ranking: pid2, pid1, pid3, pid1 -> first match at rank 2; AP = (1/2 + 2/4) / 2
    assert scores.cmc.tolist() == [0.0, 1.0, 1.0, 1.0]
    assert scores.mAP == pytest.approx(0.5)
    assert scores.rank(1) == 0.0 and scores.rank(20) == 1.0


def test_rank_beyond_gallery_is_flat():
    scores = rank_metrics(np.array([[0.5, 0.1]]), np.array([1]), np.array([1, 2]), np.array([0]), np.array([1, 1]),
                          max_rank=20)
    assert scores.cmc.shape == (20,) and scores.rank(1) == 0.0 and scores.rank(20) == 1.0


def test_shape_errors():
    with pytest.raises(ValueError, match="does not match"):
        rank_metrics(np.zeros((2, 3)), np.array([1]), np.array([1, 2, 3]), np.array([0]), np.array([0, 0, 0]))
    with pytest.raises(MotBenchError, match="non-empty"):
        rank_metrics(np.zeros((1, 0)), np.array([1]), np.array([], dtype=int), np.array([0]), np.array([], dtype=int))


def test_mean_direction_accuracy_only_scores_learned_identities():
    means = np.eye(3)
    emb = np.array([[1.0, 0, 0], [0, 0.9, 0.1], [0.2, 0, 0.9], [1.0, 0, 0]])
    acc, n = mean_direction_accuracy(emb, np.array([10, 20, 10, 99]), means, np.array([10, 20, 30]))
    # pid 99 was not learned; of the rest, sample 3 (pid 10) is nearest to pid 30's mean
    assert n == 3 and acc == pytest.approx(2 / 3)
    assert mean_direction_accuracy(emb, np.array([7, 7, 7, 7]), means, np.array([10, 20, 30])) == (None, 0)


def test_score_embeddings_keys_and_perfect_separation():
    rng = np.random.default_rng(0)
    centres = np.linalg.qr(rng.normal(size=(8, 8)))[0][:4]
    g = np.repeat(centres, 3, axis=0)
    q = np.repeat(centres, 2, axis=0)
    out = score_embeddings(g, np.repeat(np.arange(4), 3), np.zeros(12), q, np.repeat(np.arange(4), 2), np.ones(8),
                           centres, np.arange(4))
    assert {"mAP", "Rank-1", "Rank-20", "MeanDirection"} <= set(out)
    assert out["mAP"] == pytest.approx(1.0) and out["Rank-1"] == 1.0 and out["MeanDirection"] == 1.0
    assert np.allclose(cosine_distance(q, q).diagonal(), 0.0)


def test_summarise_folds_mean_std_and_none():
    s = summarise_folds([{"mAP": 0.2, "Rank-1": 0.5, "Rank-20": 1.0, "MeanDirection": None},
                         {"mAP": 0.4, "Rank-1": 0.7, "Rank-20": 1.0, "MeanDirection": None}])
    assert s["mAP"]["mean"] == pytest.approx(0.3) and s["mAP"]["std"] == pytest.approx(0.1)
    assert s["MeanDirection"] == {"mean": None, "std": None}


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 30), st.integers(1, 30), st.integers(1, 9), st.integers(0, 2**31 - 1))
def test_blocked_embedding_ranking_equals_full_matrix(nq, ng, block, seed):
    rng = np.random.default_rng(seed)
    q, g = rng.normal(size=(nq, 4)), rng.normal(size=(ng, 4))
    q_pids, g_pids = rng.integers(0, 3, nq), rng.integers(0, 3, ng)
    q_cams, g_cams = rng.integers(0, 2, nq), rng.integers(0, 2, ng)
    try:
        full = rank_metrics(cosine_distance(q, g), q_pids, g_pids, q_cams, g_cams, max_rank=5)
    except MotBenchError:
        with pytest.raises(MotBenchError):
            embedding_rank_metrics(q, g, q_pids, g_pids, q_cams, g_cams, max_rank=5, block=block)
        return
    blocked = embedding_rank_metrics(q, g, q_pids, g_pids, q_cams, g_cams, max_rank=5, block=block)
    assert np.array_equal(full.cmc, blocked.cmc) and full.num_valid == blocked.num_valid
    assert blocked.mAP == pytest.approx(full.mAP, abs=1e-12)  # AP sums in another block order
