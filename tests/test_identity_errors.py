"""docs/identity_errors.py, the breakdown behind docs/thesis-comparison.md, on hand-made tracks."""
from __future__ import annotations

import importlib.util
from collections import Counter

import numpy as np

from mot_bench.data.sequence import GroundTruth, Tracks
from paths import REPO

_SPEC = importlib.util.spec_from_file_location("identity_errors", REPO / "docs" / "identity_errors.py")
identity_errors = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(identity_errors)


def _rows(rows: list[tuple[int, int, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frame, id, x) -> arrays; every box is 10 wide and 20 high at y = 0."""
    frames = np.array([r[0] for r in rows])
    ids = np.array([r[1] for r in rows])
    boxes = np.array([[r[2], 0.0, 10.0, 20.0] for r in rows])
    return frames, ids, boxes


def test_transfer_fragmentation_and_continuation_are_told_apart():
    # person 1 walks at x = 0, 1, 2, 3; person 2 stands at x = 100 (frames 1-2) then at x = 40 (frames 3-4)
    gt = GroundTruth(*_rows([(1, 1, 0), (2, 1, 1), (3, 1, 2), (4, 1, 3), (1, 2, 100), (2, 2, 100), (3, 2, 40),
                             (4, 2, 40)]))
    # track 7 follows person 1 then jumps onto person 2 at frame 3 (a transfer of 38 px = 1.9 heights);
    # person 1 is picked up by a new track 8 at frame 3 (a fragmentation); track 9 follows person 2 to frame 2
    tracks = Tracks(*_rows([(1, 7, 0), (2, 7, 1), (3, 7, 40), (4, 7, 40), (3, 8, 2), (4, 8, 3), (1, 9, 100),
                            (2, 9, 100)]))
    counts: Counter = Counter()
    jumps: dict[str, list[float]] = {"continuation": [], "transfer": []}
    identity_errors.classify(gt, tracks, counts, jumps, {1: "g", 2: "g"})
    assert counts == Counter(first_track_of_person=2, continuation=4, transfer=1, fragmentation=1,
                             transfer_between_lookalikes=1)
    np.testing.assert_allclose(jumps["transfer"], [(40 + 5 - (1 + 5)) / 20])
    np.testing.assert_allclose(sorted(jumps["continuation"]), sorted([1 / 20, 0.0, 0.0, 1 / 20]))


def test_a_box_off_every_person_is_not_classified_and_jumps_divide_by_the_gap():
    gt = GroundTruth(*_rows([(1, 1, 0), (2, 1, 10), (3, 1, 20)]))
    tracks = Tracks(*_rows([(1, 5, 0), (2, 5, 500), (3, 5, 20)]))  # frame 2's box matches nobody (IoU 0)
    counts: Counter = Counter()
    jumps: dict[str, list[float]] = {"continuation": [], "transfer": []}
    identity_errors.classify(gt, tracks, counts, jumps, {})
    assert counts == Counter(first_track_of_person=1, continuation=1)
    np.testing.assert_allclose(jumps["continuation"], [20 / 20 / 2])  # 20 px in 2 frames, 20 px high


def test_a_bad_tracker_is_a_one_line_exit(monkeypatch):
    import pytest

    monkeypatch.setattr("sys.argv", ["identity_errors.py", "--tracker", "nope", "--dataset", "synthetic:tiny"])
    with pytest.raises(SystemExit, match=r"^identity_errors: error: unknown tracker 'nope'"):
        identity_errors.main()
