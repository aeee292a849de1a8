"""CLEAR MOT / identity metrics, the stateful SequenceScorer, preprocessing rules and combine()."""
from __future__ import annotations


import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from mot_bench.data.mot import read_mot_gt, read_mot_results
from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.errors import ActionError
from mot_bench.metrics import METRIC_KEYS, METRICS_VERSION, SequenceScorer, combine, evaluate_sequence
from mot_bench.geometry import iou_matrix
from motmetrics_reference import distance_matrix, motmetrics_values
from paths import FIXTURES, SHARED_DATA

DATA = FIXTURES
SHARED = SHARED_DATA / "mot15"
RATIOS = ("MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1", "HOTA", "DetA", "AssA")
COUNTS = ("IDSW", "FP", "FN", "MT", "PT", "ML", "Frag", "GT")


def _gt(rows, **roles) -> GroundTruth:
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return GroundTruth(a[:, 0], a[:, 1], a[:, 2:6], **roles)


def _tracks(rows) -> Tracks:
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return Tracks(a[:, 0], a[:, 1], a[:, 2:6])


def _real(name: str) -> tuple[GroundTruth, Tracks, int]:
    """(gt, result, seqLength) of a real sequence with a real tracker's result (CEM)."""
    if name == "PETS09-S2L1":
        if not SHARED.is_dir():
            pytest.skip("../shared/data/mot15 is not available")
        folder = SHARED / name
        return read_mot_gt(folder / "gt" / "gt.txt"), read_mot_results(folder / "results" / "cem.txt"), 795
    folder = DATA / "motmetrics" / name
    return read_mot_gt(folder / "gt.txt"), read_mot_results(folder / "test.txt"), {"TUD-Campus": 71}.get(name, 179)


# --- agreement with py-motmetrics' own metric functions ----------------------------------------------------------

@pytest.mark.parametrize("name", ["TUD-Campus", "TUD-Stadtmitte", "PETS09-S2L1"])
def test_equals_motmetrics_on_the_devkit_files(name: str) -> None:
    """On these real CEM results py-motmetrics' rules and TrackEval's (mot-bench's) give the same CLEAR and identity
    values, except Frag on PETS09-S2L1 (docs/metrics-trackeval.md, rule 4): an independent cross-check."""
    from builders import prepared_frames

    gt, tr, _ = _real(name)
    ours = evaluate_sequence(gt, tr)
    theirs = motmetrics_values(prepared_frames(gt, tr))
    for key in ("MOTA", "MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "IDSW", "FP", "FN", "TP", "MT", "PT",
                "ML", "GT", "IDTP", "IDFP", "IDFN"):
        assert ours[key] == pytest.approx(theirs[key], abs=1e-12), key
    assert ours["Frag"] - theirs["Frag"] == (2 if name == "PETS09-S2L1" else 0)


def test_pets09_cem_values() -> None:
    # TrackEval 1.3.0's CLEAR/Identity on this pair (tests/metrics/test_trackeval_reference.py runs it); py-motmetrics
    # counts 37 fragmentations where TrackEval counts 39 (different definitions).
    gt, tr, _ = _real("PETS09-S2L1")
    r = evaluate_sequence(gt, tr)
    assert r["MOTA"] == pytest.approx(0.8288650580875782, abs=1e-12)
    assert r["MOTP"] == pytest.approx(0.7307347089581409, abs=1e-12)
    assert r["IDF1"] == pytest.approx(0.6661454261141517, abs=1e-12)
    assert (r["GT"], r["FN"], r["FP"], r["IDSW"], r["MT"], r["PT"], r["ML"], r["Frag"]) == (
        4476, 367, 368, 31, 18, 1, 0, 39)


def test_distance_matrix_follows_motmetrics_rule() -> None:
    d = distance_matrix(np.array([[0.5, 0.49, 1.0, 0.0]]))
    assert d[0, 0] == 0.5 and np.isnan(d[0, 1]) and d[0, 2] == 0.0 and np.isnan(d[0, 3])


# --- the environment's reward identity ------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["TUD-Campus", "TUD-Stadtmitte", "PETS09-S2L1"])
def test_per_frame_counts_sum_to_mota(name: str) -> None:
    gt, tr, length = _real(name)
    scorer = SequenceScorer(gt)
    per_frame = []
    for frame in range(1, length + 1):  # every frame, as the environment feeds them
        rows = tr.rows(frame)
        per_frame.append(scorer.update(frame, tr.ids[rows], tr.boxes[rows]))
    r = scorer.compute()
    assert sum(c.fn for c in per_frame) == r["FN"]
    assert sum(c.fp for c in per_frame) == r["FP"]
    assert sum(c.idsw for c in per_frame) == r["IDSW"]
    assert sum(c.gt for c in per_frame) == r["GT"] == scorer.gt_total
    assert sum(c.matches for c in per_frame) == r["TP"]
    # The integer sums are exact, so the reward sum differs from MOTA - 1 only by float rounding.
    reward = sum(-c.errors / scorer.gt_total for c in per_frame)
    assert 1.0 + reward == pytest.approx(r["MOTA"], abs=1e-12)
    # compute() after feeding every frame equals the one-shot evaluation.
    one_shot = evaluate_sequence(gt, tr)
    assert {k: r[k] for k in METRIC_KEYS} == {k: one_shot[k] for k in METRIC_KEYS}


def test_frames_without_tracker_boxes_count_fn_and_reset() -> None:
    gt = _gt([(1, 1, 0, 0, 10, 10), (1, 2, 50, 0, 10, 10), (2, 1, 0, 0, 10, 10)])
    s = SequenceScorer(gt)
    c = s.update(1, np.zeros(0, dtype=np.int64), np.zeros((0, 4)))
    assert (c.gt, c.fn, c.fp, c.idsw, c.matches) == (2, 2, 0, 0, 0)
    c = s.update(2, np.array([4]), np.array([[0, 0, 10, 10.0]]))
    assert (c.gt, c.fn, c.fp, c.matches) == (1, 0, 0, 1)
    assert s.compute()["MOTA"] == pytest.approx(1 - 2 / 3)
    s.reset()
    assert s.last_frame is None and s.compute()["GT"] == 0
    s.update(1, [], [])
    assert s.compute()["FN"] == 2


def test_scorer_rejects_bad_input() -> None:
    gt = _gt([(1, 1, 0, 0, 10, 10), (3, 1, 0, 0, 10, 10)])
    s = SequenceScorer(gt)
    with pytest.raises(ActionError, match="duplicate track id"):
        s.update(1, np.array([1, 1]), np.array([[0, 0, 1, 1], [2, 2, 1, 1.0]]))
    with pytest.raises(ActionError, match="shape"):
        s.update(1, np.array([1]), np.array([[0, 0, 1]]))
    with pytest.raises(ActionError, match="NaN"):
        s.update(1, np.array([1]), np.array([[0, 0, np.nan, 1]]))
    with pytest.raises(ActionError, match="integers"):
        s.update(1, np.array([1.5]), np.array([[0, 0, 1, 1.0]]))
    s.update(1, [], [])
    with pytest.raises(ValueError, match="increasing order"):
        s.update(1, [], [])
    s.update(2, [], [])  # no GT in frame 2: may be fed or skipped
    with pytest.raises(ValueError, match="frame 3 has GT and was not fed"):
        s.update(4, [], [])


def test_id_switch_counts() -> None:
    gt = _gt([(1, 1, 0, 0, 10, 10), (2, 1, 0, 0, 10, 10), (3, 1, 0, 0, 10, 10)])
    tr = _tracks([(1, 5, 0, 0, 10, 10), (2, 6, 0, 0, 10, 10), (3, 6, 0, 0, 10, 10)])
    r = evaluate_sequence(gt, tr)
    assert (r["IDSW"], r["FP"], r["FN"], r["MOTA"]) == (1, 0, 0, pytest.approx(2 / 3))
    assert r["IDF1"] == pytest.approx(2 * 2 / 6)


# --- preprocessing: distractors, not-evaluated rows, ignore regions ----------------------------------------------

def test_tracker_box_on_distractor_is_removed() -> None:
    gt = _gt([(1, 1, 0, 0, 10, 10), (1, 2, 100, 0, 10, 10)],
             evaluated=[True, False], distractor=[False, True], classes=[1, 7])
    tr = _tracks([(1, 1, 0, 0, 10, 10), (1, 2, 101, 0, 10, 10)])
    s = SequenceScorer(gt)
    c = s.update(1, tr.ids, tr.boxes)
    assert (c.gt, c.matches, c.fp, c.fn, c.removed) == (1, 1, 0, 0, 1)
    # Below IoU 0.5 the box is not matched to the distractor: it stays and is a false positive.
    far = _tracks([(1, 1, 0, 0, 10, 10), (1, 2, 104, 0, 10, 10)])  # IoU 6*10 / 140 < 0.5
    assert evaluate_sequence(gt, far)["FP"] == 1


def test_distractor_matching_competes_with_every_gt_row() -> None:
    # TrackEval matches tracker boxes to all GT rows (any class) before removing those matched to a
    # distractor: a box that fits an ignored class-3 row better than the distractor is not removed.
    gt = _gt([(1, 1, 0, 0, 10, 10), (1, 2, 2, 0, 10, 10)],
             evaluated=[False, False], distractor=[False, True], classes=[3, 7])
    tr = _tracks([(1, 9, 0.2, 0, 10, 10)])
    c = SequenceScorer(gt).update(1, tr.ids, tr.boxes)
    assert (c.removed, c.fp, c.gt) == (0, 1, 0)


def test_not_evaluated_rows_are_dropped_and_boxes_on_them_are_fp() -> None:
    gt = _gt([(1, 1, 0, 0, 10, 10)], evaluated=[False])  # e.g. MOTChallenge flag 0
    r = evaluate_sequence(gt, _tracks([(1, 1, 0, 0, 10, 10)]))
    assert (r["GT"], r["FP"], r["FN"]) == (0, 1, 0)


def test_ignore_regions_remove_boxes_half_inside() -> None:
    gt = _gt([(1, 1, 200, 0, 10, 10)], ignore_regions=[[1, 0, 0, 50, 50], [2, 500, 500, 10, 10]])
    tr = _tracks([(1, 1, 200, 0, 10, 10), (1, 2, 45, 0, 10, 10), (1, 3, 44, 0, 10, 10), (1, 4, 46, 0, 10, 10)])
    c = SequenceScorer(gt).update(1, tr.ids, tr.boxes)
    # Box 2 is exactly half inside (removed), box 3 60 % (removed), box 4 40 % (kept: a false positive).
    assert (c.removed, c.matches, c.fp) == (2, 1, 1)


# --- combine -----------------------------------------------------------------------------------------------------

def test_combine_equals_motmetrics_overall_and_devkit() -> None:
    results = [evaluate_sequence(*_real(n)[:2]) for n in ("TUD-Campus", "TUD-Stadtmitte")]
    c = combine(results)
    # py-motmetrics' OVERALL row of test_motchallenge_files (tests/cli/test_eval_cli.py pins the per-sequence rows);
    # TrackEval's combine_sequences gives the same values on these two files.
    assert c["IDF1"] == pytest.approx(0.624296, abs=1e-6)
    assert c["MOTA"] == pytest.approx(0.555116, abs=1e-6)
    assert c["MOTP"] == pytest.approx(1 - 0.330177, abs=1e-6)
    assert (c["GT"], c["FP"], c["FN"], c["IDSW"], c["MT"], c["PT"], c["ML"], c["Frag"]) == (
        1515, 58, 602, 14, 6, 10, 2, 13)
    scorers = []
    for n in ("TUD-Campus", "TUD-Stadtmitte"):
        gt, tr, _ = _real(n)
        s = SequenceScorer(gt)
        for f in np.union1d(gt.frames, tr.frames):
            s.update(f, tr.ids[tr.rows(f)], tr.boxes[tr.rows(f)])
        scorers.append(s)
    assert {k: combine(scorers)[k] for k in METRIC_KEYS} == {k: c[k] for k in METRIC_KEYS}
    assert combine({"a": results[0]})["MOTA"] == results[0]["MOTA"]
    with pytest.raises(TypeError):
        combine([{"MOTA": 1.0}])


def test_output_keys_types_and_version() -> None:
    r = evaluate_sequence(*_real("TUD-Campus")[:2])
    assert set(METRIC_KEYS) <= set(r) and r["metrics_version"] == METRICS_VERSION == "2"
    assert all(isinstance(r[k], int) for k in COUNTS)
    assert all(isinstance(r[k], float) and 0.0 <= r[k] <= 1.0 for k in RATIOS)


# --- the whole-result path (evaluate_sequence) equals the per-frame path (the environment's) ---------------------

def _per_frame(gt: GroundTruth, tracks: Tracks) -> dict:
    scorer = SequenceScorer(gt)
    for frame in np.union1d(np.unique(gt.frames), np.unique(tracks.frames)):
        rows = tracks.rows(int(frame))
        scorer.update(int(frame), tracks.ids[rows], tracks.boxes[rows])
    return scorer.compute()


@st.composite
def _scene_with_roles(draw):
    """GT with not-evaluated rows, distractors and ignore regions (or none of them), and a noisy echo of it."""
    rows, evaluated, distractor = [], [], []
    for t in range(1, draw(st.integers(1, 6)) + 1):
        for i in draw(st.sets(st.integers(1, 6), max_size=6)):
            rows.append((t, i, draw(st.floats(0, 200)), draw(st.floats(0, 100)), draw(st.floats(5, 40)),
                         draw(st.floats(5, 60))))
    roles = draw(st.booleans())
    for _ in rows:
        kind = draw(st.sampled_from(["eval", "eval", "ignored", "distractor"])) if roles else "eval"
        evaluated.append(kind == "eval")
        distractor.append(kind == "distractor")
    regions = [[1, 0, 0, 60, 60], [3, 100, 20, 50, 50]] if roles and draw(st.booleans()) else None
    gt = _gt(rows, evaluated=evaluated, distractor=distractor, ignore_regions=regions) if rows else _gt(rows)
    tr = []
    for t, i, x, y, w, h in rows:
        if draw(st.booleans()):
            tr.append((t, 10 + (i + draw(st.integers(0, 1))) % 7, x + draw(st.floats(-8, 8)), y, w, h))
    seen, unique = set(), []
    for r in tr:
        if (r[0], r[1]) not in seen:
            seen.add((r[0], r[1]))
            unique.append(r)
    unique.append((draw(st.integers(1, 8)), 99, 150.0, 50.0, 20.0, 40.0))  # sometimes a frame without GT
    return gt, _tracks(draw(st.permutations(unique)))


@settings(max_examples=80, deadline=None)
@given(_scene_with_roles())
def test_whole_result_path_equals_per_frame_path(scene) -> None:
    """evaluate_sequence (one IoU call for the sequence) gives exactly what feeding update() frame by frame gives."""
    gt, tracks = scene
    whole, per_frame = evaluate_sequence(gt, tracks), _per_frame(gt, tracks)
    assert whole == per_frame


@pytest.mark.parametrize(("rows", "message"), [
    ([(1, 1, 0, 0, 10, 10), (2, 1, 0, 0, np.nan, 10)], "frame 2: boxes contain NaN or infinity"),
    ([(1, 1, 0, 0, 10, 10), (3, 4, 0, 0, 10, 10), (3, 4, 5, 0, 10, 10)], "frame 3: duplicate track id 4"),
])
def test_whole_result_path_names_the_bad_frame(rows, message: str) -> None:
    gt = _gt([(f, 1, 0, 0, 10, 10) for f in (1, 2, 3)])
    with pytest.raises(ActionError, match=message):
        evaluate_sequence(gt, _tracks(rows))


def test_feed_tracks_needs_a_fresh_scorer() -> None:
    gt = _gt([(1, 1, 0, 0, 10, 10)])
    scorer = SequenceScorer(gt)
    scorer.update(1, [1], [[0, 0, 10, 10.0]])
    with pytest.raises(ValueError, match="reset"):
        scorer.feed_tracks(_tracks([(1, 1, 0, 0, 10, 10)]))
    scorer.reset()
    scorer.feed_tracks(_tracks([(1, 1, 0, 0, 10, 10)]))
    assert scorer.compute()["MOTA"] == 1.0


# --- properties ----------------------------------------------------------------------------------------------------

@st.composite
def _gt_rows(draw):
    """GT boxes of distinct ids never overlap (x spaced by id), so an echoed result is unambiguous."""
    rows = []
    for t in range(1, draw(st.integers(1, 6)) + 1):
        for i in draw(st.sets(st.integers(1, 5), max_size=5)):
            rows.append((t, i, 100.0 * i + draw(st.floats(0, 40)), draw(st.floats(0, 50)),
                         draw(st.floats(5, 40)), draw(st.floats(5, 80))))
    return rows


@st.composite
def _result_rows(draw, gt_rows):
    rows = []
    for t, i, x, y, w, h in gt_rows:
        if draw(st.booleans()):
            rows.append((t, draw(st.integers(1, 4)) * 10 + i % 2, x + draw(st.floats(-10, 10)),
                         y + draw(st.floats(-10, 10)), w * draw(st.floats(0.7, 1.3)), h * draw(st.floats(0.7, 1.3))))
    # keep one box per (frame, id)
    seen, out = set(), []
    for r in rows:
        if (r[0], r[1]) not in seen:
            seen.add((r[0], r[1]))
            out.append(r)
    for t in range(1, draw(st.integers(0, 3)) + 1):
        out.append((t, 99, draw(st.floats(0, 600)), draw(st.floats(0, 60)), 20.0, 40.0))
    return out


@settings(max_examples=60, deadline=None)
@given(_gt_rows())
def test_perfect_result_scores_one(rows) -> None:
    assume(rows)  # with no GT at all HOTA is 0 by TrackEval's convention (nothing to detect)
    r = evaluate_sequence(_gt(rows), _tracks(rows))
    assert r["MOTA"] == r["IDF1"] == r["HOTA"] == r["MOTP"] == 1.0
    assert (r["FP"], r["FN"], r["IDSW"]) == (0, 0, 0)
    # TrackEval's Frag: an object absent from a frame where others are scored starts a new segment there.
    frames = sorted({t for t, *_ in rows})
    present = {(t, i) for t, i, *_ in rows}
    segments = sum((t, i) in present and (k == 0 or (frames[k - 1], i) not in present)
                   for i in {i for _, i, *_ in rows} for k, t in enumerate(frames))
    assert r["Frag"] == segments - r["IDs"]


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_bounds_and_count_identities(data) -> None:
    gt_rows = data.draw(_gt_rows())
    tr_rows = data.draw(_result_rows(gt_rows))
    r = evaluate_sequence(_gt(gt_rows), _tracks(tr_rows))
    for k in RATIOS:
        assert 0.0 <= r[k] <= 1.0, k
    assert r["MOTA"] <= 1.0
    assert r["TP"] + r["FN"] == r["GT"] == len(gt_rows)
    assert r["TP"] + r["FP"] == len(tr_rows)
    assert r["MT"] + r["PT"] + r["ML"] == r["IDs"]


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_row_order_does_not_matter(data) -> None:
    gt_rows = data.draw(_gt_rows())
    tr_rows = data.draw(_result_rows(gt_rows))
    perm = data.draw(st.permutations(range(len(tr_rows))))
    a = evaluate_sequence(_gt(gt_rows), _tracks(tr_rows))
    b = evaluate_sequence(_gt(gt_rows), _tracks([tr_rows[i] for i in perm]))
    assert {k: a[k] for k in METRIC_KEYS} == {k: b[k] for k in METRIC_KEYS}


@settings(max_examples=40, deadline=None)
@given(_gt_rows())
def test_shifted_result_finds_nothing(rows) -> None:
    shifted = [(t, i, x + 10_000.0, y, w, h) for t, i, x, y, w, h in rows]
    r = evaluate_sequence(_gt(rows), _tracks(shifted))
    assert r["Recall"] == r["Precision"] == r["HOTA"] == r["DetA"] == r["IDF1"] == 0.0
    assert r["FN"] == r["FP"] == len(rows)
    assert r["MOTA"] == -1.0 if rows else r["MOTA"] == 0.0


@settings(max_examples=40, deadline=None)
@given(_gt_rows(), st.floats(0.0, 1.0))
def test_shift_beyond_iou_half_gives_zero_recall(rows, extra) -> None:
    # A horizontal shift of s * w leaves IoU (1 - s) / (1 + s) with the own box: below 0.5 for s > 1/3.
    s = 0.34 + 0.6 * extra
    shifted = [(t, i, x + s * w, y, w, h) for t, i, x, y, w, h in rows]
    gt = _gt(rows)
    assume(np.all(iou_matrix(gt.boxes, _tracks(shifted).boxes).max(axis=1, initial=0) < 0.5))
    assert evaluate_sequence(gt, _tracks(shifted))["Recall"] == 0.0
