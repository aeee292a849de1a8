"""Gated linear assignment on scipy's ``linear_sum_assignment``, in the two forms the references use.

- :func:`assign_max_matches`: V-IOU's ``associate`` (lapsolver ``solve_dense`` with pairs above the gate set
  to NaN, i.e. not allowed): the largest number of allowed pairs, and among those the least total cost.
  Implemented by giving forbidden pairs a cost larger than any allowed assignment could save and
  dropping them afterwards.
- :func:`assign_with_cost_limit`: ByteTrack's ``linear_assignment`` (``lap.lapjv(cost, extend_cost=True,
  cost_limit=thresh)``): leaving a row or a column unmatched costs ``thresh / 2``, so a pair is worth
  taking only when its cost is below ``thresh``; the total of ``cost - thresh`` over the pairs taken is
  minimised. Implemented as ``linear_sum_assignment(min(cost - thresh, 0))``, keeping pairs below
  ``thresh``.

Both return ``(matches (K, 2) row col sorted by row, unmatched rows, unmatched cols)`` as int arrays, unmatched
indices ascending (the order the references iterate them in).
"""
from __future__ import annotations

import numpy as np

_NO_MATCH = np.zeros((0, 2), dtype=np.int64)


def linear_sum_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """scipy's ``linear_sum_assignment``, loaded on first use by :mod:`mot_bench.lsap` (SciPy's own function,
    without the ~0.3 s import of all of ``scipy.optimize``); listing or building trackers needs none of it."""
    from mot_bench.lsap import linear_sum_assignment as solve

    return solve(cost)


def _result(n_rows: int, n_cols: int, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matches sorted by row (as linear_sum_assignment gives them) and the free indices, ascending. Built
    from Python lists: with a few tracks per frame ``np.setdiff1d``'s sorting costs more than the solver."""
    rows_l, cols_l = rows.tolist(), cols.tolist()
    matches = np.array([rows_l, cols_l], dtype=np.int64).T if rows_l else _NO_MATCH
    taken_rows, taken_cols = set(rows_l), set(cols_l)
    free_rows = np.array([i for i in range(n_rows) if i not in taken_rows], dtype=np.int64)
    free_cols = np.array([j for j in range(n_cols) if j not in taken_cols], dtype=np.int64)
    return matches, free_rows, free_cols


def assign_max_matches(cost: np.ndarray, max_cost: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Most pairs with ``cost <= max_cost``, then least total cost among them (V-IOU's association)."""
    cost = np.asarray(cost, dtype=np.float64)
    n, m = cost.shape
    if n == 0 or m == 0:
        return _result(n, m, np.zeros(0, int), np.zeros(0, int))
    allowed = cost <= max_cost
    if not allowed.any():
        return _result(n, m, np.zeros(0, int), np.zeros(0, int))
    # One forbidden pair must cost more than any allowed assignment's total: allowed costs lie in
    # [lo, hi], an assignment has at most min(n, m) pairs.
    lo, hi = cost[allowed].min(), cost[allowed].max()
    big = (hi - min(lo, 0.0) + 1.0) * (min(n, m) + 1)
    rows, cols = linear_sum_assignment(np.where(allowed, cost, big))
    ok = allowed[rows, cols]
    return _result(n, m, rows[ok], cols[ok])


def assign_with_cost_limit(cost: np.ndarray, thresh: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs below ``thresh`` minimising the total of ``cost - thresh`` (``lapjv`` with ``cost_limit``)."""
    cost = np.asarray(cost, dtype=np.float64)
    n, m = cost.shape
    if n == 0 or m == 0:
        return _result(n, m, np.zeros(0, int), np.zeros(0, int))
    below = cost < thresh
    if below.sum(axis=1).max() <= 1 and below.sum(axis=0).max() <= 1:
        # at most one pair below thresh per row and per column: taking them all is the unique optimum (any
        # assignment without one of them has a larger total), so the solver would return exactly these
        rows, cols = np.nonzero(below)
        return _result(n, m, rows, cols)
    gain = np.minimum(cost - thresh, 0.0)
    rows, cols = linear_sum_assignment(gain)
    ok = cost[rows, cols] < thresh
    return _result(n, m, rows[ok], cols[ok])
