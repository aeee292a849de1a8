"""The project's one IoU function against a scalar reference, and intersection over area."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mot_bench.geometry import ioa_matrix, iou_matrix, iou_pairs


def _scalar_iou(a, b) -> float:
    ax2, ay2, bx2, by2 = a[0] + a[2], a[1] + a[3], b[0] + b[2], b[1] + b[3]
    iw = max(0.0, min(ax2, bx2) - max(a[0], b[0]))
    ih = max(0.0, min(ay2, by2) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


_coord = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)
_size = st.floats(1e-3, 1e4, allow_nan=False, allow_infinity=False)
_box = st.tuples(_coord, _coord, _size, _size)


@settings(max_examples=200, deadline=None)
@given(st.lists(_box, max_size=6), st.lists(_box, max_size=6))
def test_iou_matrix_matches_scalar_reference(a, b) -> None:
    a_arr, b_arr = np.array(a, dtype=float).reshape(-1, 4), np.array(b, dtype=float).reshape(-1, 4)
    m = iou_matrix(a_arr, b_arr)
    assert m.shape == (len(a), len(b)) and m.dtype == np.float64
    for i in range(len(a)):
        for j in range(len(b)):
            assert m[i, j] == pytest.approx(_scalar_iou(a[i], b[j]), rel=1e-6, abs=1e-9)
    assert np.all((m >= 0) & (m <= 1))
    np.testing.assert_allclose(iou_matrix(b_arr, a_arr), m.T, rtol=1e-12, atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, (5, 4), elements=st.floats(1, 100)))
def test_iou_of_a_box_with_itself_is_one(boxes) -> None:
    np.testing.assert_allclose(np.diag(iou_matrix(boxes, boxes)), 1.0, rtol=1e-12)


def test_known_values_and_degenerate_boxes() -> None:
    a = np.array([[0, 0, 10, 10]], dtype=float)
    b = np.array([[5, 0, 10, 10], [10, 0, 5, 5], [0, 0, 10, 6.2], [0, 0, 0, 10]], dtype=float)
    np.testing.assert_allclose(iou_matrix(a, b), [[50 / 150, 0.0, 0.62, 0.0]], atol=1e-15)
    assert iou_matrix(np.zeros((0, 4)), b).shape == (0, 4)
    assert iou_matrix(a, np.zeros((0, 4))).shape == (1, 0)


def test_ioa_is_fraction_of_first_box_covered() -> None:
    box = np.array([[0, 0, 10, 10]], dtype=float)
    regions = np.array([[5, 0, 100, 100], [0, 0, 4, 10], [-50, -50, 200, 200]], dtype=float)
    np.testing.assert_allclose(ioa_matrix(box, regions), [[0.5, 0.4, 1.0]])
    assert ioa_matrix(np.array([[0, 0, 0, 5.0]]), regions).tolist() == [[0.0, 0.0, 0.0]]


def test_centre_distances_by_hand():
    from mot_bench.geometry import centre_distances

    a = np.array([[0, 0, 2, 2], [10, 0, 2, 4.0]])  # centres (1, 1), (11, 2)
    b = np.array([[4, 4, 2, 0.0]])  # centre (5, 4)
    np.testing.assert_allclose(centre_distances(a, b), [[5.0], [np.hypot(6, 2)]])
    assert centre_distances(np.zeros((0, 4)), b).shape == (0, 1)
    np.testing.assert_allclose(centre_distances(a[0], a[0]), [[0.0]])  # one box as a flat row


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(-20, 20), st.integers(-20, 20), st.integers(1, 15), st.integers(1, 15)),
                min_size=1, max_size=6),
       st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(1e-3, 30), st.floats(1e-3, 30)),
                min_size=1, max_size=6))
def test_plain_python_iou_equals_iou_matrix_bit_for_bit(a: list, b: list) -> None:
    """geometry.iou_lists (the trackers' small-frame path) gives iou_matrix's values exactly: ties included."""
    from mot_bench.geometry import box_corners, iou_lists

    for x, y in ((a, b), (b, a), (a, a)):
        x = [list(map(float, r)) for r in x]
        y = [list(map(float, r)) for r in y]
        got = np.array(iou_lists(box_corners(x), box_corners(y)))
        np.testing.assert_array_equal(got, iou_matrix(np.array(x), np.array(y)))
    assert box_corners([[0.0, 0.0, float("inf"), 1.0]]) is None and box_corners([[float("nan"), 0, 1, 1]]) is None


_any_size = st.floats(-5.0, 1e4, allow_nan=False, allow_infinity=False)  # degenerate and negative sizes too


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_coord, _coord, _any_size, _any_size), min_size=1, max_size=6),
       st.lists(st.tuples(_coord, _coord, _any_size, _any_size), min_size=1, max_size=6))
def test_iou_pairs_equals_iou_matrix_bit_for_bit(a: list, b: list) -> None:
    """The sequence scorer's one-call IoU gives exactly the per-frame matrix's values (same operations)."""
    a_arr, b_arr = np.array(a, dtype=float), np.array(b, dtype=float)
    i, j = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
    pairs = iou_pairs(a_arr[i.ravel()], b_arr[j.ravel()]).reshape(len(a), len(b))
    assert np.array_equal(pairs, iou_matrix(a_arr, b_arr))
    indexed = iou_pairs(a_arr, b_arr, i.ravel(), j.ravel()).reshape(len(a), len(b))  # per-box corners, gathered
    assert np.array_equal(indexed, pairs)
    assert iou_pairs(np.zeros((0, 4)), np.zeros((0, 4))).shape == (0,)
