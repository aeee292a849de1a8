"""mot-bench's CLEAR, identity and HOTA values against TrackEval 1.3.0 itself (the MOTChallenge evaluator).

TrackEval is run here, not pinned: its own ``MotChallenge2DBox`` reads each result file and preprocesses it (the
MOTChallenge rules: zero-marked GT dropped, distractor matches removed for MOT16+, IoU similarity), its own
``CLEAR`` / ``Identity`` / ``HOTA`` classes score it, and ``combine_sequences`` combines. Cases: the devkit's CEM
results for TUD-Campus / TUD-Stadtmitte (``tests/fixtures/motmetrics``) and PETS09-S2L1 (``cem.txt``), the MOT17-style
``tests/fixtures/mot17_synth``, results of mot-bench's IOU, SORT and ByteTrack trackers on the three MOT15 sequences
(``../shared/data/mot15``; skipped without it), and hypothesis-generated random scenes (scored by TrackEval's
metric classes on mot-bench's own preprocessed frames).

Every key mot-bench publishes (CLEAR, identity, HOTA and their counts) equals TrackEval's to 1e-9 on every file, on
combinations and on the random scenes (metrics version 2: mot-bench's CLEAR follows TrackEval's rules). The one
documented exception is MOTA of a sequence without any GT box (``test_no_gt_mota_rule``). py-motmetrics, the
independent cross-check (``tests/motmetrics_reference.py``), applies other CLEAR rules in four places; each has a
minimal hand-made case below, and :func:`clear_rules` models both rule sets (five switches): the tests check that
it reproduces TrackEval (hence mot-bench) and py-motmetrics exactly, on every file, hand-made case and random scene,
so these rules are the whole difference between the two evaluators.

TrackEval 1.3.0 runs on NumPy 2 as published (no removed NumPy alias is used: no shim is needed). It is installed
with ``pip install --no-deps trackeval==1.3.0`` (the README's test command does it): its package metadata requires
opencv-python, which must not be installed beside opencv-contrib-python-headless.
"""
from __future__ import annotations

import contextlib
import io
import math
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from mot_bench.data.mot import read_mot_gt, read_mot_results, write_mot_results
from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.metrics import combine, evaluate_sequence
from mot_bench.metrics.preprocess import PreparedFrame
from motmetrics_reference import motmetrics_values
from builders import prepared_frames
from paths import FIXTURES, REPO, SHARED_DATA

with contextlib.redirect_stdout(io.StringIO()):  # TrackEval prints a note on import (BURST needs pycocotools)
    trackeval = pytest.importorskip(
        "trackeval", reason="TrackEval 1.3.0 is not installed: pip install --no-deps trackeval==1.3.0")

DATA = FIXTURES
MOT15 = SHARED_DATA / "mot15"
SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte", "PETS09-S2L1")
EPS = np.finfo(float).eps

# --- the reference: TrackEval's own dataset, preprocessing and metric classes -----------------------------------

HOTA_KEYS = ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA")
#: mot-bench key -> TrackEval field (CLEAR and Identity; HOTA's are means over alpha of the same names)
TRACKEVAL_FIELD = {
    "MOTA": "MOTA", "MOTP": "MOTP", "Precision": "CLR_Pr", "Recall": "CLR_Re", "F1": "CLR_F1", "IDSW": "IDSW",
    "FP": "CLR_FP", "FN": "CLR_FN", "TP": "CLR_TP", "MT": "MT", "PT": "PT", "ML": "ML", "Frag": "Frag",
    "IDF1": "IDF1", "IDP": "IDP", "IDR": "IDR", "IDTP": "IDTP", "IDFP": "IDFP", "IDFN": "IDFN",
}
#: the keys compared, grouped by what decides them (a group differs as a whole when its rule differs)
GROUPS = {
    "hota": HOTA_KEYS,
    "identity": ("IDF1", "IDP", "IDR", "IDTP", "IDFP", "IDFN", "GT", "IDs"),
    "matching": ("MOTA", "MOTP", "Precision", "Recall", "F1", "IDSW", "FP", "FN", "TP"),  # CLEAR's per-frame matching
    "coverage": ("MT", "PT", "ML"),
    "frag": ("Frag",),
}
# Not compared: ``frames`` (mot-bench: frames holding a GT or tracker box; TrackEval's CLR_Frames: seqLength).


def _metrics() -> list[Any]:
    quiet = {"PRINT_CONFIG": False}
    return [trackeval.metrics.CLEAR(quiet), trackeval.metrics.Identity(quiet), trackeval.metrics.HOTA()]


def _ours_names(raw: dict[str, Any]) -> dict[str, float]:
    """TrackEval's CLEAR + Identity + HOTA fields of one sequence (or a combination) under mot-bench's key names."""
    out = {ours: float(raw[theirs]) for ours, theirs in TRACKEVAL_FIELD.items()}
    out.update({k: float(np.mean(raw[k])) for k in HOTA_KEYS})
    out["GT"] = float(raw["CLR_TP"] + raw["CLR_FN"])
    out["IDs"] = float(raw["MT"] + raw["PT"] + raw["ML"])
    return out


def trackeval_raw(data: dict[str, Any]) -> dict[str, Any]:
    """TrackEval's ``eval_sequence`` of CLEAR, Identity and HOTA on one preprocessed sequence (its field names)."""
    raw: dict[str, Any] = {}
    for metric in _metrics():
        raw.update(metric.eval_sequence(data))
    return raw


def trackeval_combined(raws: Sequence[dict[str, Any]]) -> dict[str, float]:
    """TrackEval's ``combine_sequences`` of several sequences' fields, under mot-bench's key names."""
    out: dict[str, Any] = {}
    for metric in _metrics():
        out.update(metric.combine_sequences({str(k): {f: r[f] for f in metric.fields} for k, r in enumerate(raws)}))
    return _ours_names(out)


def trackeval_file_data(gt_path: Path, res_path: Path, benchmark: str, tmp: Path) -> dict[str, Any]:
    """TrackEval's ``MotChallenge2DBox`` reading and preprocessing of one result file (the files are copied into the
    folder layout it expects; seqLength is the last frame of either file)."""
    seq, tracker = "SEQ", "T"
    (tmp / "gt" / seq / "gt").mkdir(parents=True)
    (tmp / "trk" / tracker / "data").mkdir(parents=True)
    (tmp / "gt" / seq / "gt" / "gt.txt").write_bytes(gt_path.read_bytes())
    (tmp / "trk" / tracker / "data" / f"{seq}.txt").write_bytes(res_path.read_bytes())
    length = int(max(read_mot_gt(gt_path).frames.max(initial=1), read_mot_results(res_path).frames.max(initial=1)))
    with contextlib.redirect_stdout(io.StringIO()):
        dataset = trackeval.datasets.MotChallenge2DBox({
            "GT_FOLDER": str(tmp / "gt"), "TRACKERS_FOLDER": str(tmp / "trk"), "BENCHMARK": benchmark,
            "SKIP_SPLIT_FOL": True, "SEQ_INFO": {seq: length}, "TRACKERS_TO_EVAL": [tracker], "PRINT_CONFIG": False})
        raw = dataset.get_raw_seq_data(tracker, seq)
        return dataset.get_preprocessed_seq_data(raw, "pedestrian")


# --- mot-bench's side: the frames its scorer feeds, as TrackEval's input --------------------------------------------

def _relabel(ids: list[np.ndarray]) -> tuple[list[np.ndarray], int]:
    uniq = np.unique(np.concatenate(ids)) if ids else np.zeros(0, dtype=np.int64)
    return [np.searchsorted(uniq, i).astype(int) for i in ids], len(uniq)


def trackeval_data(frames: Sequence[PreparedFrame]) -> dict[str, Any]:
    """TrackEval's preprocessed-sequence dict from mot-bench's frames (ids relabelled 0..K-1 in id order, as
    ``MotChallenge2DBox.get_preprocessed_seq_data`` does)."""
    gt_ids, n_gt = _relabel([f.gt_ids for f in frames])
    tr_ids, n_tr = _relabel([f.track_ids for f in frames])
    return {"gt_ids": gt_ids, "tracker_ids": tr_ids, "similarity_scores": [f.iou for f in frames],
            "num_gt_ids": n_gt, "num_tracker_ids": n_tr, "num_gt_dets": sum(map(len, gt_ids)),
            "num_tracker_dets": sum(map(len, tr_ids)), "num_timesteps": len(frames), "seq": "SEQ"}


# --- the two CLEAR rule sets, as five switches --------------------------------------------------------------------

MOTMETRICS_RULES = {"continue": "last", "assign": "cardinality", "mostly_tracked": ">=", "frag": "present",
                    "no_gt_mota": "divide"}
TRACKEVAL_RULES = {"continue": "previous", "assign": "sum", "mostly_tracked": ">", "frag": "steps",
                   "no_gt_mota": "zero"}
CLEAR_COUNTS = ("TP", "FP", "FN", "IDSW", "MOTA", "MOTP", "MT", "PT", "ML", "Frag")
MM_MATCHING = tuple(k for k in GROUPS["matching"] if k != "F1")  # the matching keys py-motmetrics reports


def clear_rules(frames: Sequence[PreparedFrame], rules: dict[str, str]) -> dict[str, float]:
    """CLEAR counts of one sequence under either rule set (see docs/metrics-trackeval.md for sources):

    - ``continue``: which earlier pair keeps its match when both boxes are present with IoU >= 0.5. ``last``
      (py-motmetrics, ``MOTAccumulator.update`` step 1): each object's last matched track, however long ago, taken
      greedily in GT order; ``previous`` (TrackEval): only pairs matched in the previous assignment step (a 1000
      bonus in the Hungarian score); frames without GT or without tracker boxes are no assignment step.
    - ``assign``: the rest. ``cardinality`` (py-motmetrics' ``lap`` with expensive edges): the most pairs, then the
      least summed 1 - IoU; ``sum`` (TrackEval): the largest summed score, which can be fewer pairs.
    - ``mostly_tracked``: MT when the matched share of an object's frames is ``>=`` 0.8 (py-motmetrics) or ``>``
      0.8 (TrackEval); PT from 0.2 (both).
    - ``frag``: ``present`` (py-motmetrics): changes from tracked to missed in frames where the object is present;
      ``steps`` (TrackEval): tracked segments - 1 per object, a segment starting wherever the object was not
      matched in the previous assignment step (absent objects are not matched; frames without an assignment step
      do not interrupt).
    - ``no_gt_mota``: a sequence without a GT box. ``zero``: TrackEval's ``eval_sequence`` returns before computing
      MOTA, which stays 0 (mot-bench, like TrackEval's ``_compute_final_fields`` for a combination, gives
      (TP - FP - IDSW) / max(1, GT) = -FP); ``divide`` (py-motmetrics): 1 - (FN + FP + IDSW) / 0, -inf (NaN
      when there is no error either).
    IDSW (both): a match to another track than the object's last matched one.
    """
    last: dict[int, int] = {}
    previous: dict[int, int] = {}
    present: dict[int, int] = {}
    matched_frames: dict[int, int] = {}
    segments: dict[int, int] = {}
    missing: dict[int, bool] = {}  # for "present": tracked once, and missed since
    frag = tp = fp = fn = idsw = 0
    sum_iou = 0.0
    for f in frames:
        g, t, s = [int(x) for x in f.gt_ids], [int(x) for x in f.track_ids], np.asarray(f.iou)
        for o in g:
            present[o] = present.get(o, 0) + 1
        if not g or not t:
            fp, fn = fp + len(t), fn + len(g)
            missing.update({o: True for o in g if o in matched_frames})
            continue
        valid = s >= 0.5 - EPS
        pairs: list[tuple[int, int]] = []
        if rules["continue"] == "previous":
            bonus = 1000.0 * (np.array(t)[None, :] == np.array([previous.get(o, -1) for o in g])[:, None])
            free = valid
            score = np.where(valid, bonus + s, 0.0)
        else:
            free = valid.copy()
            for i, o in enumerate(g):
                j = t.index(last[o]) if last.get(o) in t else None
                if j is not None and free[i, j]:
                    pairs.append((i, j))
                    free[i, :] = False
                    free[:, j] = False
            score = np.where(free, s, 0.0)
        if rules["assign"] == "sum":
            r, c = linear_sum_assignment(-score)
            pairs += [(i, j) for i, j in zip(r, c) if free[i, j] and score[i, j] > EPS]
        else:
            r, c = linear_sum_assignment(np.where(free, -score, 1e9))
            pairs += [(i, j) for i, j in zip(r, c) if free[i, j]]
        matched = {g[i]: t[j] for i, j in pairs}
        for (i, j) in pairs:
            o, h = g[i], t[j]
            idsw += o in last and last[o] != h
            last[o] = h
            matched_frames[o] = matched_frames.get(o, 0) + 1
            sum_iou += float(s[i, j])
            segments[o] = segments.get(o, 0) + (o not in previous)
        for o in g:
            if o in matched:
                frag += missing.get(o, False)
                missing[o] = False
            elif o in matched_frames:
                missing[o] = True
        previous = matched
        tp, fn, fp = tp + len(pairs), fn + len(g) - len(pairs), fp + len(t) - len(pairs)
    ratios = [matched_frames.get(o, 0) / n for o, n in present.items()]
    mt = sum(r >= 0.8 if rules["mostly_tracked"] == ">=" else r > 0.8 for r in ratios)
    pt = sum(r >= 0.2 for r in ratios) - mt
    if rules["frag"] == "steps":
        frag = sum(n - 1 for n in segments.values())
    if tp + fn:
        mota = (tp - fp - idsw) / (tp + fn)
    elif rules["no_gt_mota"] == "zero":
        mota = 0.0
    else:
        mota = -math.inf if fp + idsw else math.nan
    return {"TP": tp, "FP": fp, "FN": fn, "IDSW": idsw, "MOTA": mota,
            "MOTP": sum_iou / max(1, tp), "MT": mt, "PT": pt, "ML": len(present) - mt - pt, "Frag": frag}


# --- cases: the result files ---------------------------------------------------------------------------------------

def _shared(seq: str) -> Path:
    if not (MOT15 / seq).is_dir():
        pytest.skip(f"../shared/data/mot15/{seq} is not available")
    return MOT15 / seq


@lru_cache(maxsize=None)
def _tracker_result(seq: str, tracker: str, folder: str) -> Path:
    """mot-bench's ``tracker`` (default parameters) on one MOT15 sequence's public detections, written as a result
    file by mot-bench's writer (lossless: TrackEval reads exactly the boxes mot-bench scores)."""
    from baselines.bytetrack import ByteTrackTracker
    from baselines.iou import IOUTracker
    from baselines.sort import SORTTracker
    from tracker_harness import load_mot_sequence, run_tracker

    make = {"iou": IOUTracker, "sort": SORTTracker, "bytetrack": ByteTrackTracker}[tracker]
    info, dets = load_mot_sequence(seq)
    rows = run_tracker(make(), info, dets).rows
    path = Path(folder) / f"{seq}-{tracker}.txt"
    write_mot_results(path, Tracks(rows[:, 0], rows[:, 1], rows[:, 2:6]))
    return path


def case_files(case: str, tmp_root: Path) -> tuple[Path, Path, str]:
    """(gt.txt, result file, TrackEval BENCHMARK) of a case ``"<sequence>/<result>"``."""
    seq, result = case.split("/")
    if seq == "mot17_synth":
        return DATA / seq / "gt.txt", DATA / seq / "result.txt", "MOT17"
    if result == "cem" and seq != "PETS09-S2L1":
        return DATA / "motmetrics" / seq / "gt.txt", DATA / "motmetrics" / seq / "test.txt", "MOT15"
    root = _shared(seq)
    if result == "cem":
        return root / "gt" / "gt.txt", root / "results" / "cem.txt", "MOT15"
    return root / "gt" / "gt.txt", _tracker_result(seq, result, str(tmp_root)), "MOT15"


CASES = ("TUD-Campus/cem", "TUD-Stadtmitte/cem", "PETS09-S2L1/cem", "mot17_synth/synth",
         *(f"{s}/{t}" for s in SEQUENCES for t in ("iou", "sort", "bytetrack")))


@pytest.fixture(scope="module")
def scored(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], tuple[dict, dict, dict]]:
    """case -> (mot-bench's result, TrackEval's values under mot-bench's names, TrackEval's raw fields)."""
    root = tmp_path_factory.mktemp("trackeval")
    cache: dict[str, tuple[dict, dict, dict]] = {}

    def get(case: str) -> tuple[dict, dict, dict]:
        if case not in cache:
            gt, res, benchmark = case_files(case, root)
            ours = evaluate_sequence(read_mot_gt(gt), read_mot_results(res))
            raw = trackeval_raw(trackeval_file_data(gt, res, benchmark, root / case.replace("/", "_")))
            cache[case] = ours, _ours_names(raw), raw
        return cache[case]

    return get


def _params() -> Iterable[Any]:
    for case in CASES:
        for group in GROUPS:
            yield pytest.param(case, group, id=f"{case}-{group}")


def assert_equal_keys(ours: dict, ref: dict, keys: Iterable[str], what: str) -> None:
    bad = {k: (ours[k], ref[k]) for k in keys if not math.isclose(float(ours[k]), ref[k], rel_tol=0, abs_tol=1e-9)
           and not (math.isnan(float(ours[k])) and math.isnan(ref[k]))}
    assert not bad, f"{what}: mot-bench vs TrackEval {bad}"


@pytest.mark.parametrize(("case", "group"), list(_params()))
def test_equals_trackeval(scored, case: str, group: str) -> None:
    ours, ref, _ = scored(case)
    assert_equal_keys(ours, ref, GROUPS[group], case)


def test_combined_equals_trackeval_combine_sequences(scored) -> None:
    """The devkit CEM files together: mot-bench's ``combine`` = TrackEval's ``combine_sequences`` (every group)."""
    cases = ["TUD-Campus/cem", "TUD-Stadtmitte/cem", "PETS09-S2L1/cem"]
    results = [scored(c) for c in cases]
    ref = trackeval_combined([raw for _, _, raw in results])
    keys = [k for ks in GROUPS.values() for k in ks]
    assert_equal_keys(combine([ours for ours, _, _ in results]), ref, keys, "MOT15 CEM combined")


@pytest.mark.parametrize("case", CASES)
def test_preprocessing_equals_trackevals(case: str, tmp_path: Path) -> None:
    """The frames mot-bench scores are TrackEval's: same GT and tracker ids per frame, IoU to 1e-12."""
    gt, res, benchmark = case_files(case, tmp_path)
    theirs = trackeval_file_data(gt, res, benchmark, tmp_path / "te")
    frames = prepared_frames(read_mot_gt(gt), read_mot_results(res))
    ours = trackeval_data(frames)
    by_frame = dict(zip((f.frame for f in frames), zip(ours["gt_ids"], ours["tracker_ids"], ours["similarity_scores"])))
    for key in ("num_gt_ids", "num_tracker_ids", "num_gt_dets", "num_tracker_dets"):
        assert ours[key] == theirs[key], key
    for t in range(theirs["num_timesteps"]):
        g, tr, sim = by_frame.get(t + 1, (np.zeros(0, int), np.zeros(0, int), np.zeros((0, 0))))
        tg, ttr, tsim = theirs["gt_ids"][t], theirs["tracker_ids"][t], theirs["similarity_scores"][t]
        gi, ti = np.argsort(tg, kind="stable"), np.argsort(ttr, kind="stable")
        assert (np.sort(g) == tg[gi]).all() and (np.sort(tr) == ttr[ti]).all(), f"frame {t + 1}"
        ours_sim = np.asarray(sim)[np.argsort(g, kind="stable")][:, np.argsort(tr, kind="stable")]
        np.testing.assert_allclose(ours_sim, tsim[gi][:, ti], rtol=0, atol=1e-12, err_msg=f"frame {t + 1}")


@pytest.mark.parametrize("case", CASES)
def test_the_rules_model_both_evaluators(scored, case: str, tmp_path: Path) -> None:
    """:func:`clear_rules` gives py-motmetrics' own CLEAR counts with py-motmetrics' rules and TrackEval's (hence
    mot-bench's) with TrackEval's: the five rules are the whole difference on every file. py-motmetrics' identity
    counts equal mot-bench's (the same definition)."""
    ours, ref, _ = scored(case)
    gt, res, _ = case_files(case, tmp_path)
    frames = prepared_frames(read_mot_gt(gt), read_mot_results(res))
    mm_values = motmetrics_values(frames)
    assert_equal_keys(clear_rules(frames, MOTMETRICS_RULES), mm_values, CLEAR_COUNTS, f"{case} model vs py-motmetrics")
    assert_equal_keys(clear_rules(frames, TRACKEVAL_RULES), ref, CLEAR_COUNTS, f"{case} model vs TrackEval")
    assert_equal_keys(mm_values, ours, ("IDF1", "IDP", "IDR", "IDTP", "IDFP", "IDFN", "GT", "IDs"),
                      f"{case} py-motmetrics vs mot-bench")


def test_benchmark_scene_equals_trackeval() -> None:
    """``benchmarks/bench_metrics.py``'s fixed scene (1,000 frames, 12 walkers, misses, switches, false positives):
    every key equals TrackEval's (its metric classes on mot-bench's frames), and the model reproduces both."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_metrics", REPO / "benchmarks"
                                                  / "bench_metrics.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    gt, tracks = module._scene()
    ours, ref = _both(gt, tracks)
    assert_equal_keys(ours, ref, [k for keys in GROUPS.values() for k in keys], "bench_metrics scene")
    frames = prepared_frames(gt, tracks)
    assert_equal_keys(clear_rules(frames, MOTMETRICS_RULES), motmetrics_values(frames), CLEAR_COUNTS,
                      "bench_metrics model vs py-motmetrics")
    assert_equal_keys(clear_rules(frames, TRACKEVAL_RULES), ref, CLEAR_COUNTS, "bench_metrics model vs TrackEval")


def test_reference_is_trackeval_1_3_0() -> None:
    assert metadata.version("trackeval") == "1.3.0"


# --- minimal hand-made cases, one per rule -------------------------------------------------------------------------

def _gt(rows: list[tuple[float, ...]]) -> GroundTruth:
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return GroundTruth(a[:, 0], a[:, 1], a[:, 2:6])


def _tracks(rows: list[tuple[float, ...]]) -> Tracks:
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return Tracks(a[:, 0], a[:, 1], a[:, 2:6])


def _both(gt: GroundTruth, tracks: Tracks) -> tuple[dict, dict]:
    """mot-bench's result and TrackEval's (its metric classes on mot-bench's preprocessed frames)."""
    return evaluate_sequence(gt, tracks), _ours_names(trackeval_raw(trackeval_data(prepared_frames(gt, tracks))))


def _three(gt: GroundTruth, tracks: Tracks) -> tuple[dict, dict, dict]:
    """mot-bench's, TrackEval's and py-motmetrics' values; mot-bench's must equal TrackEval's on every key."""
    ours, ref = _both(gt, tracks)
    assert_equal_keys(ours, ref, [k for keys in GROUPS.values() for k in keys], "hand-made case")
    return ours, ref, motmetrics_values(prepared_frames(gt, tracks))


def _continuation_case() -> tuple[GroundTruth, Tracks]:
    # One object (10 x 10 box at the origin). Frame 1: track 1 on it. Frame 2: track 1 is elsewhere (a miss and a
    # false positive). Frame 3: track 1 is back at IoU 0.6, track 2 at IoU 0.9.
    gt = _gt([(f, 1, 0, 0, 10, 10) for f in (1, 2, 3)])
    tracks = _tracks([(1, 1, 0, 0, 10, 10), (2, 1, 50, 50, 10, 10), (3, 1, 0, 0, 10, 6), (3, 2, 0, 0, 10, 9)])
    return gt, tracks


def test_continuation_rule() -> None:
    """py-motmetrics continues the object's last match (track 1): no switch, MOTA 0, MOTP (1 + 0.6) / 2; TrackEval's
    (and mot-bench's) continuation bonus needs a match in the previous step, so it takes the best IoU (track 2):
    1 IDSW, MOTA -1/3."""
    ours, _, mm_values = _three(*_continuation_case())
    assert (mm_values["IDSW"], mm_values["TP"], mm_values["FP"], mm_values["FN"]) == (0, 2, 2, 1)
    assert mm_values["MOTA"] == pytest.approx(0.0, abs=1e-12) and mm_values["MOTP"] == pytest.approx(0.8, abs=1e-12)
    assert (ours["IDSW"], ours["TP"], ours["FP"], ours["FN"]) == (1, 2, 2, 1)
    assert ours["MOTA"] == pytest.approx(-1 / 3, abs=1e-12) and ours["MOTP"] == pytest.approx(0.95, abs=1e-12)


def _assignment_case() -> tuple[GroundTruth, Tracks]:
    # 1-D layout (all boxes y 0, h 10). GT a = [0, 10], b = [3, 13], c = [-3, 7]; tracks 1 = a, 2 = b, 3 = [6, 16].
    # IoU >= 0.5 pairs: a-1 1, b-2 1, a-2 = b-1 = 7/13, c-1 7/13, b-3 7/13. Three pairs (a-2, b-3, c-1) sum to 21/13,
    # two (a-1, b-2) to 2.
    gt = _gt([(1, 1, 0, 0, 10, 10), (1, 2, 3, 0, 10, 10), (1, 3, -3, 0, 10, 10)])
    tracks = _tracks([(1, 1, 0, 0, 10, 10), (1, 2, 3, 0, 10, 10), (1, 3, 6, 0, 10, 10)])
    return gt, tracks


def test_assignment_rule() -> None:
    """py-motmetrics matches as many pairs as it can (3 TP at IoU 7/13); TrackEval and mot-bench maximise the summed
    IoU (2 TP)."""
    ours, _, mm_values = _three(*_assignment_case())
    assert (mm_values["TP"], mm_values["FP"], mm_values["FN"]) == (3, 0, 0)
    assert mm_values["MOTP"] == pytest.approx(7 / 13, abs=1e-12)
    assert (ours["TP"], ours["FP"], ours["FN"]) == (2, 1, 1)
    assert ours["MOTP"] == pytest.approx(1.0, abs=1e-12)


def _mostly_tracked_case() -> tuple[GroundTruth, Tracks]:
    # One object in frames 1-5, tracked in frames 1-4: tracked share exactly 0.8.
    return _gt([(f, 1, 0, 0, 10, 10) for f in range(1, 6)]), _tracks([(f, 1, 0, 0, 10, 10) for f in range(1, 5)])


def test_mostly_tracked_rule() -> None:
    """At exactly 80 % tracked, py-motmetrics says MT (>= 0.8), TrackEval and mot-bench PT (MT needs > 0.8)."""
    ours, _, mm_values = _three(*_mostly_tracked_case())
    assert (mm_values["MT"], mm_values["PT"], mm_values["ML"]) == (1, 0, 0)
    assert (ours["MT"], ours["PT"], ours["ML"]) == (0, 1, 0)
    assert_equal_keys(ours, mm_values, MM_MATCHING, "mostly-tracked case")


def _frag_absent_case() -> tuple[GroundTruth, Tracks]:
    # Object 1 in frames 1 and 3 (absent in 2), always tracked by track 1; object 2 tracked by track 2 in frame 2.
    gt = _gt([(1, 1, 0, 0, 10, 10), (2, 2, 50, 0, 10, 10), (3, 1, 0, 0, 10, 10)])
    tracks = _tracks([(1, 1, 0, 0, 10, 10), (2, 2, 50, 0, 10, 10), (3, 1, 0, 0, 10, 10)])
    return gt, tracks


def _frag_empty_frame_case() -> tuple[GroundTruth, Tracks]:
    # One object in frames 1-3, tracked in 1 and 3; the tracker reports nothing in frame 2.
    return _gt([(f, 1, 0, 0, 10, 10) for f in (1, 2, 3)]), _tracks([(f, 1, 0, 0, 10, 10) for f in (1, 3)])


def test_frag_rule() -> None:
    """An absent object interrupts TrackEval's (mot-bench's) segment (Frag 1; py-motmetrics 0: nothing was missed);
    a frame where the tracker reports nothing does not (Frag 0; py-motmetrics 1: tracked, missed, tracked)."""
    ours, _, mm_values = _three(*_frag_absent_case())
    assert (ours["Frag"], mm_values["Frag"]) == (1, 0)
    ours, _, mm_values = _three(*_frag_empty_frame_case())
    assert (ours["Frag"], mm_values["Frag"]) == (0, 1)
    assert_equal_keys(ours, mm_values, MM_MATCHING, "empty-frame case")


def _no_gt_case() -> tuple[GroundTruth, Tracks]:
    # No GT box at all; the tracker reports one box in frame 1.
    return _gt([]), _tracks([(1, 1, 0, 0, 10, 10)])


def test_no_gt_mota_rule() -> None:
    """Without GT, mot-bench's MOTA is (TP - FP - IDSW) / max(1, GT) = -1 here (TrackEval's formula, and its value
    for a combination, so that one sequence and a combination use one formula); TrackEval's per-sequence
    ``eval_sequence`` returns early and leaves MOTA at 0. The one key where mot-bench differs from TrackEval."""
    ours, ref = _both(*_no_gt_case())
    assert (ours["MOTA"], ref["MOTA"]) == (-1.0, 0.0)
    assert_equal_keys(ours, ref, [k for keys in GROUPS.values() for k in keys if k != "MOTA"], "no-GT case")
    assert trackeval_combined([trackeval_raw(trackeval_data(prepared_frames(*_no_gt_case())))])["MOTA"] == -1.0


def test_the_rules_model_the_hand_made_cases() -> None:
    for make in (_continuation_case, _assignment_case, _mostly_tracked_case, _frag_absent_case, _frag_empty_frame_case,
                 _no_gt_case):
        gt, tracks = make()
        _, ref = _both(gt, tracks)
        frames = prepared_frames(gt, tracks)
        assert_equal_keys(clear_rules(frames, MOTMETRICS_RULES), motmetrics_values(frames), CLEAR_COUNTS,
                          f"{make.__name__} motmetrics")
        assert_equal_keys(clear_rules(frames, TRACKEVAL_RULES), ref, CLEAR_COUNTS, f"{make.__name__} TrackEval")


# --- random scenes --------------------------------------------------------------------------------------------------

@st.composite
def scenes(draw: st.DrawFn) -> tuple[GroundTruth, Tracks]:
    """A small crowded scene: objects walking in a 60 x 60 area, a tracker that follows them with box noise, misses,
    identity changes and false positives. Coordinates come from a generator seeded by hypothesis (continuous values:
    no exact IoU ties, where the two evaluators' Hungarian solvers could break ties differently)."""
    n_frames = draw(st.integers(1, 10))
    n_objects = draw(st.integers(0, 5))
    p_present, p_detect = draw(st.sampled_from([0.7, 0.9, 1.0])), draw(st.sampled_from([0.5, 0.8, 0.95]))
    p_switch, n_fp = draw(st.sampled_from([0.0, 0.1, 0.3])), draw(st.integers(0, 2))
    noise = draw(st.sampled_from([0.5, 2.0, 4.0]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    pos = rng.uniform(0, 50, (n_objects, 2))
    size = rng.uniform(8, 20, (n_objects, 2))
    track_of = list(range(1, n_objects + 1))
    next_id = n_objects + 1
    gt_rows, tr_rows = [], []
    for f in range(1, n_frames + 1):
        pos += rng.normal(0, 2, pos.shape)
        for k in range(n_objects):
            if rng.random() > p_present:
                continue
            gt_rows.append((f, k + 1, *pos[k], *size[k]))
            if rng.random() < p_switch:
                track_of[k], next_id = next_id, next_id + 1
            if rng.random() < p_detect:
                tr_rows.append((f, track_of[k], *(pos[k] + rng.normal(0, noise, 2)),
                                *np.maximum(1.0, size[k] + rng.normal(0, noise, 2))))
        for _ in range(int(rng.integers(0, n_fp + 1))):
            tr_rows.append((f, next_id, *rng.uniform(0, 50, 2), *rng.uniform(8, 20, 2)))
            next_id += 1
    return _gt(gt_rows), _tracks(tr_rows)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes())
def test_random_scenes(scene: tuple[GroundTruth, Tracks]) -> None:
    """On random scenes every key equals TrackEval's to 1e-9 (MOTA only where there is GT: test_no_gt_mota_rule);
    py-motmetrics' CLEAR equals :func:`clear_rules` with py-motmetrics' rules, TrackEval's with TrackEval's."""
    gt, tracks = scene
    ours, ref = _both(gt, tracks)
    keys = [k for ks in GROUPS.values() for k in ks if k != "MOTA" or ours["GT"]]
    assert_equal_keys(ours, ref, keys, "random scene")
    frames = prepared_frames(gt, tracks)
    assert_equal_keys(clear_rules(frames, MOTMETRICS_RULES), motmetrics_values(frames), CLEAR_COUNTS,
                      "model vs py-motmetrics")
    assert_equal_keys(clear_rules(frames, TRACKEVAL_RULES), ref, CLEAR_COUNTS, "model vs TrackEval")


@st.composite
def _event_frames(draw: st.DrawFn) -> list[PreparedFrame]:
    """Random frames of GT ids, tracker ids and IoU drawn from a few values (ties included: both sides solve the
    same matrix with SciPy, so they break ties alike), objects coming and going, empty frames."""
    frames = []
    for t in range(1, draw(st.integers(1, 12)) + 1):
        gt = np.array(sorted(draw(st.sets(st.integers(1, 4), max_size=4))), dtype=np.int64)
        hyp = np.array(sorted(draw(st.sets(st.integers(10, 14), max_size=4))), dtype=np.int64)
        iou = np.array([[draw(st.sampled_from([0.0, 0.3, 0.5, 0.6, 0.9])) for _ in hyp] for _ in gt]).reshape(
            len(gt), len(hyp))
        frames.append(PreparedFrame(t, gt, np.zeros((len(gt), 4)), hyp, np.zeros((len(hyp), 4)), iou, 0))
    return frames


@settings(max_examples=150, deadline=None)
@given(_event_frames())
def test_clear_accumulator_equals_trackeval_on_event_frames(frames: list[PreparedFrame]) -> None:
    """The accumulator alone (no preprocessing) against TrackEval's CLEAR and Identity, with exact IoU ties and IoU
    exactly 0.5 (CLEAR and Identity both count it)."""
    from mot_bench.metrics.clear import FAMILY, ClearAccumulator

    acc = ClearAccumulator()
    per_frame = [acc.update(f) for f in frames]
    ours = FAMILY.summarize(acc.counts())
    ref = _ours_names(trackeval_raw(trackeval_data(frames)))
    keys = [k for g in ("identity", "matching", "coverage", "frag") for k in GROUPS[g] if k != "MOTA" or ours["GT"]]
    assert_equal_keys(ours, ref, keys, "event frames")
    assert sum(e["idsw"] for e in per_frame) == ours["IDSW"] and sum(e["matches"] for e in per_frame) == ours["TP"]
    acc.reset()
    assert FAMILY.summarize(acc.counts())["TP"] == 0
