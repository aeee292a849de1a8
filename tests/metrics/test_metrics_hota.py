"""HOTA / DetA / AssA: hand-computed cases and values pinned from TrackEval 1.3.0 itself.

How the pinned values were made: TrackEval 1.3.0 (PyPI ``trackeval``, which runs on NumPy 2) was installed
with ``--no-deps`` in a throwaway virtual environment (not a project dependency: it requires opencv-python)
and run as ``Evaluator.evaluate([MotChallenge2DBox(...)], [HOTA(), CLEAR(), Identity()])`` on
- BENCHMARK MOT15: TUD-Campus and TUD-Stadtmitte (py-motmetrics' gt.txt / test.txt, ``tests/fixtures/motmetrics``)
  and PETS09-S2L1 (``shared/data/mot15``: gt.txt vs results/cem.txt), seqLength 71 / 179 / 795;
- BENCHMARK MOT17 (distractor preprocessing on): ``tests/fixtures/mot17_synth`` (gt.txt vs result.txt).
Reported figures are TrackEval's means over alpha; HOTA_TP is its per-alpha true-positive array.
``tests/fixtures/trackeval_reference.py`` recomputes them (instructions in its docstring).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mot_bench.data.mot import read_mot_gt, read_mot_results
from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.metrics import combine, evaluate_sequence
from mot_bench.metrics.hota import ALPHAS, HotaCounts, hota_counts
from mot_bench.geometry import iou_matrix
from paths import FIXTURES, SHARED_DATA

DATA = FIXTURES
SHARED = SHARED_DATA / "mot15"

TRACKEVAL = {
    "TUD-Campus": {
        "HOTA": 0.3913974378451139, "DetA": 0.418047030142763, "AssA": 0.36912068120832836,
        "DetRe": 0.4415774813077262, "DetPr": 0.7140825035561879, "AssRe": 0.38322491394349667,
        "AssPr": 0.754049776587294, "LocA": 0.770052227022172,
        "HOTA_TP": [222, 222, 222, 222, 222, 219, 217, 215, 213, 207, 199, 178, 148, 121, 91, 61, 30, 3, 0],
    },
    "TUD-Stadtmitte": {
        "HOTA": 0.3978490169927877, "DetA": 0.3922675723693166, "AssA": 0.4088407518112996,
        "DetRe": 0.4131305773083227, "DetPr": 0.6376220926147144, "AssRe": 0.4492190092628564,
        "AssPr": 0.6312033236759915, "LocA": 0.737521177178062,
        "HOTA_TP": [747, 746, 744, 742, 737, 730, 725, 714, 698, 687, 648, 516, 335, 213, 92, 0, 0, 0, 0],
    },
    "PETS09-S2L1": {
        "HOTA": 0.5162973637154105, "DetA": 0.6222937885954327, "AssA": 0.4328543887283152,
        "DetRe": 0.6934410422839942, "DetPr": 0.6932861526162961, "AssRe": 0.4744317332572157,
        "AssPr": 0.7167095469244342, "LocA": 0.7718826692934129,
        "HOTA_TP": [4252, 4252, 4249, 4247, 4244, 4221, 4204, 4180, 4148, 4092, 4001, 3788, 3302, 2547, 1744,
                    1008, 412, 76, 6],
    },
    "MOT15-combined": {  # TrackEval's COMBINED_SEQ over the three sequences above
        "HOTA": 0.49077037444027727, "DetA": 0.5667053065119768, "AssA": 0.4303823103940646,
        "DetRe": 0.624260952832758, "DetPr": 0.6864807944972564, "AssRe": 0.4721868770893528,
        "AssPr": 0.713152817060849, "LocA": 0.7645003793978599,
        "HOTA_TP": [5221, 5220, 5215, 5211, 5203, 5170, 5146, 5109, 5059, 4986, 4848, 4482, 3785, 2881, 1927,
                    1069, 442, 79, 6],
    },
    "mot17_synth": {
        "HOTA": 0.3278320126111427, "DetA": 0.2566872438980104, "AssA": 0.4191174505946978,
        "DetRe": 0.5375939849624061, "DetPr": 0.2910729863332364, "AssRe": 0.4445079095442888,
        "AssPr": 0.6734348655377697, "LocA": 0.7294317508010215,
        "HOTA_TP": [84, 83, 83, 80, 80, 80, 80, 79, 76, 71, 65, 54, 32, 24, 18, 9, 3, 0, 0],
    },
}
HOTA_KEYS = ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA")


def _assert_matches_trackeval(result: dict, name: str) -> None:
    ref = TRACKEVAL[name]
    for key in HOTA_KEYS:
        assert result[key] == pytest.approx(ref[key], abs=1e-12), key
    assert result["counts"]["hota"]["tp"] == [float(v) for v in ref["HOTA_TP"]]


def _files(name: str) -> tuple[Path, Path]:
    if name == "mot17_synth":
        return DATA / "mot17_synth" / "gt.txt", DATA / "mot17_synth" / "result.txt"
    if name == "PETS09-S2L1":
        if not SHARED.is_dir():
            pytest.skip("../shared/data/mot15 is not available")
        return SHARED / name / "gt" / "gt.txt", SHARED / name / "results" / "cem.txt"
    return DATA / "motmetrics" / name / "gt.txt", DATA / "motmetrics" / name / "test.txt"


@pytest.mark.parametrize("name", ["TUD-Campus", "TUD-Stadtmitte", "PETS09-S2L1", "mot17_synth"])
def test_hota_equals_trackeval(name: str) -> None:
    gt, res = _files(name)
    _assert_matches_trackeval(evaluate_sequence(read_mot_gt(gt), read_mot_results(res)), name)


def test_combined_hota_equals_trackeval_combined_seq() -> None:
    results = [evaluate_sequence(read_mot_gt(g), read_mot_results(r))
               for g, r in map(_files, ["TUD-Campus", "TUD-Stadtmitte", "PETS09-S2L1"])]
    _assert_matches_trackeval(combine(results), "MOT15-combined")


# --- hand-computed cases ------------------------------------------------------------------------------------

def _gt(rows: list[tuple[int, int, float, float, float, float]]) -> GroundTruth:
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return GroundTruth(a[:, 0], a[:, 1], a[:, 2:6])


def _tracks(rows: list[tuple[int, int, float, float, float, float]]) -> Tracks:
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return Tracks(a[:, 0], a[:, 1], a[:, 2:6])


def test_perfect_tracking_is_one() -> None:
    rows = [(t, i, 100.0 * i, 10.0 + t, 20.0, 40.0) for t in range(1, 6) for i in (1, 2, 3)]
    r = evaluate_sequence(_gt(rows), _tracks(rows))
    assert r["HOTA"] == r["DetA"] == r["AssA"] == r["LocA"] == 1.0


def test_id_change_halves_assa() -> None:
    # One object, two frames, the tracker changes id: DetA 1; each (gt, track) pair has 1 match out of
    # |gt| + |track| - 1 = 2 detections, so AssA = (1 * 1/2 + 1 * 1/2) / 2 = 1/2 and HOTA = sqrt(1/2).
    gt = _gt([(1, 1, 0, 0, 10, 10), (2, 1, 0, 0, 10, 10)])
    tr = _tracks([(1, 7, 0, 0, 10, 10), (2, 8, 0, 0, 10, 10)])
    r = evaluate_sequence(gt, tr)
    assert r["DetA"] == 1.0
    assert r["AssA"] == pytest.approx(0.5, abs=1e-15)
    assert r["HOTA"] == pytest.approx(math.sqrt(0.5), abs=1e-15)


def test_localisation_thresholds() -> None:
    # IoU 0.62 passes alpha 0.05 .. 0.60 (12 of 19 thresholds): HOTA = 12/19 there and 0 above.
    # LocA is 0.62 where matched and TrackEval's default 1 where nothing is matched.
    r = evaluate_sequence(_gt([(1, 1, 0, 0, 10, 10)]), _tracks([(1, 5, 0, 0, 10, 6.2)]))
    assert r["HOTA"] == pytest.approx(12 / 19, abs=1e-15)
    assert r["DetA"] == pytest.approx(12 / 19, abs=1e-15)
    assert r["LocA"] == pytest.approx((12 * 0.62 + 7 * 1.0) / 19, abs=1e-12)
    assert r["counts"]["hota"]["fp"] == [0.0] * 12 + [1.0] * 7


def test_hungarian_uses_alignment_not_only_iou() -> None:
    # Frames 1-3: GT a with track 1 and GT b with track 2, both at IoU 1. Frame 4: the boxes of a and b
    # overlap, track 1 sits on b slightly better than on a. Matching on IoU alone would pair (b, 1); HOTA's
    # score A * S prefers the long-lived association (a, 1), which keeps AssA higher.
    gt_rows, tr_rows = [], []
    for t in (1, 2, 3):
        gt_rows += [(t, 1, 0, 0, 10, 10), (t, 2, 50, 0, 10, 10)]
        tr_rows += [(t, 1, 0, 0, 10, 10), (t, 2, 50, 0, 10, 10)]
    gt_rows += [(4, 1, 0, 0, 10, 10), (4, 2, 1, 0, 10, 10)]
    tr_rows += [(4, 1, 0.8, 0, 10, 10)]
    gt, tr = _gt(gt_rows), _tracks(tr_rows)
    counts = hota_counts([
        (gt.ids[gt.rows(t)], tr.ids[tr.rows(t)], iou_matrix(gt.boxes[gt.rows(t)], tr.boxes[tr.rows(t)]))
        for t in (1, 2, 3, 4)
    ])
    # (a, 1) matched in 4 frames at alpha 0.05: AssA pair term 4 * 4 / (4 + 4 - 4) = 4; (b, 2): 3 * 3 / (4 + 3 - 3).
    assert counts.ass_a[0] == pytest.approx(4 * 4 / 4 + 3 * 3 / 4, abs=1e-12)
    assert counts.tp[0] == 7


def test_empty_tracker_and_empty_gt() -> None:
    gt = _gt([(1, 1, 0, 0, 10, 10), (2, 1, 0, 0, 10, 10)])
    r = evaluate_sequence(gt, Tracks.empty())
    assert (r["HOTA"], r["DetA"], r["AssA"], r["LocA"]) == (0.0, 0.0, 0.0, 1.0)
    assert r["counts"]["hota"]["fn"] == [2.0] * len(ALPHAS)
    r = evaluate_sequence(_gt([]), _tracks([(1, 1, 0, 0, 10, 10)]))
    assert r["HOTA"] == 0.0 and r["counts"]["hota"]["fp"] == [1.0] * len(ALPHAS)


def test_alphas_are_trackevals() -> None:
    assert len(ALPHAS) == 19
    assert ALPHAS[0] == pytest.approx(0.05) and ALPHAS[-1] == pytest.approx(0.95)


def test_counts_round_trip_through_json_form() -> None:
    gt, res = _files("TUD-Campus")
    r = evaluate_sequence(read_mot_gt(gt), read_mot_results(res))
    again = HotaCounts.from_dict(r["counts"]["hota"]).summary()
    assert all(again[k] == r[k] for k in ("HOTA", "DetA", "AssA"))


# --- properties -----------------------------------------------------------------------------------------------

@st.composite
def _scene(draw):
    n_frames = draw(st.integers(1, 6))
    gt_rows, tr_rows = [], []
    for t in range(1, n_frames + 1):
        for i in draw(st.sets(st.integers(1, 4), max_size=4)):
            gt_rows.append((t, i, 60.0 * i, 5.0 * t, 20.0, 40.0))
        for j in draw(st.sets(st.integers(1, 5), max_size=4)):
            x = draw(st.floats(0, 300, allow_nan=False))
            tr_rows.append((t, j, x, draw(st.floats(0, 40)), draw(st.floats(5, 40)), draw(st.floats(10, 60))))
    return _gt(gt_rows), _tracks(tr_rows)


@settings(max_examples=60, deadline=None)
@given(_scene())
def test_hota_bounds_and_identities(scene) -> None:
    gt, tr = scene
    r = evaluate_sequence(gt, tr)
    for key in HOTA_KEYS:
        assert 0.0 <= r[key] <= 1.0, key
    h = r["counts"]["hota"]
    tp, fn, fp = (np.array(h[k]) for k in ("tp", "fn", "fp"))
    assert np.all(tp + fn == len(gt)) and np.all(tp + fp == len(tr))
    assert np.all(np.diff(tp) <= 0)  # a stricter alpha never matches more
    assert r["HOTA"] <= max(r["DetA"], r["AssA"]) + 1e-12
