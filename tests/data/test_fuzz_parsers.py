"""Property tests of the loaders and metrics (issue #9), beyond the per-module ones:

- random valid MOTChallenge folders, VisDrone annotation files and P-DESTRE folders round-trip through
  the *loaders* (write -> load -> the same rows);
- random invalid lines in MOTChallenge gt / det / result files always raise DatasetFormatError naming the
  file and the line; any text or bytes fed to any parser either loads or raises DatasetFormatError, never
  another exception (the atheris target fuzz/fuzz_annotations.py does the same with coverage guidance);
- inputs the fuzzer found crashing, inlined as regression tests;
- metrics on random GT (evaluated, distractor and ignored rows, ignore regions) against random hypotheses
  never crash and stay in range; a perfect result scores MOTA = IDF1 = 1 even with overlapping boxes and
  distractors (the per-module metric tests use well separated, evaluated boxes only).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mot_bench.data import mot, pdestre, visdrone
from mot_bench.data.sequence import Detections, GroundTruth, Tracks
from mot_bench.errors import DatasetFormatError
from mot_bench.metrics import combine, evaluate_sequence

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                              HealthCheck.filter_too_much])
PARSERS = {
    "mot_gt": lambda p: mot.read_mot_gt(p),
    "mot_gt_mot17": lambda p: mot.read_mot_gt(p, "MOT17"),
    "mot_det": mot.read_mot_detections,
    "mot_results": mot.read_mot_results,
    "mot_seqinfo": mot.read_seqinfo,
    "pdestre": pdestre.read_pdestre_annotation,
    "visdrone_gt": visdrone.read_visdrone_annotation,
    "visdrone_results": visdrone.read_visdrone_results,
}

_coord = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)
_size = st.floats(1e-3, 1e4, allow_nan=False, allow_infinity=False)


def _num(v: float) -> str:
    return repr(float(v))


# --- loaders round-trip --------------------------------------------------------------------------------------

@st.composite
def _mot_sequence(draw) -> tuple[GroundTruth, Detections, int]:
    keys = draw(st.lists(st.tuples(st.integers(1, 30), st.integers(0, 15)), unique=True, max_size=25))
    classes = np.array([draw(st.sampled_from([1, 1, 2, 7, 8, 12, 3])) for _ in keys], dtype=np.int64)
    flags = np.array([draw(st.booleans()) for _ in keys], dtype=bool)
    gt = GroundTruth(
        np.array([k[0] for k in keys]), np.array([k[1] for k in keys]),
        np.array([(draw(_coord), draw(_coord), draw(_size), draw(_size)) for _ in keys]).reshape(-1, 4),
        visibility=np.array([draw(st.floats(0, 1)) for _ in keys]),
        evaluated=(classes == 1) & flags, distractor=np.isin(classes, mot.DISTRACTOR_CLASSES), classes=classes,
    )
    n_det = draw(st.integers(0, 20))
    dets = Detections(
        np.array([draw(st.integers(1, 30)) for _ in range(n_det)]),
        np.array([(draw(_coord), draw(_coord), draw(_size), draw(_size)) for _ in range(n_det)]).reshape(-1, 4),
        np.array([draw(st.floats(-10, 10)) for _ in range(n_det)]),
    )
    return gt, dets, draw(st.integers(30, 60))


@settings(max_examples=40, **SETTINGS)
@given(seqs=st.lists(_mot_sequence(), min_size=1, max_size=3))
def test_mot_folder_round_trips_through_load_mot(tmp_path_factory, seqs) -> None:
    root = tmp_path_factory.mktemp("mot")
    for k, (gt, dets, length) in enumerate(seqs):
        folder = root / f"SEQ-{k:02d}"
        (folder / "gt").mkdir(parents=True)
        (folder / "seqinfo.ini").write_text(
            f"[Sequence]\nname=SEQ-{k:02d}\nframeRate=25\nseqLength={length}\nimWidth=640\nimHeight=480\n"
        )
        mot.write_mot_gt(folder / "gt" / "gt.txt", gt)
        mot.write_mot_detections(folder / "det" / "det.txt", dets)
    if not all(gt.evaluated.any() for gt, _, _ in seqs):  # nothing to score: refused (issue #17), not loaded
        with pytest.raises(DatasetFormatError, match="ground truth has no rows|none of the"):
            mot.load_mot(root, benchmark="MOT17")
        return
    ds = mot.load_mot(root, benchmark="MOT17")
    assert ds.names() == [f"SEQ-{k:02d}" for k in range(len(seqs))]
    for seq, (gt, dets, length) in zip(ds, seqs):
        assert seq.gt.equals(gt)
        assert np.array_equal(seq.detections.frames, dets.frames) and np.array_equal(seq.detections.boxes, dets.boxes)
        assert np.array_equal(seq.detections.scores, dets.scores)
        assert (seq.info.length, seq.info.fps, seq.info.width) == (length, 25.0, 640)


_visdrone_row = st.tuples(
    st.integers(1, 40), st.integers(0, 50), _coord, _coord, _size, _size,
    st.sampled_from([0, 1]), st.integers(0, 11), st.integers(0, 2), st.integers(0, 2),
)


@settings(max_examples=80, **SETTINGS)
@given(rows=st.lists(_visdrone_row, max_size=40, unique_by=lambda r: (r[0], r[1])))
def test_visdrone_annotation_round_trips(tmp_path_factory, rows) -> None:
    """No writer exists for VisDrone ground truth: write the documented text, read it, compare row by row."""
    path = tmp_path_factory.mktemp("vd") / "a.txt"
    path.write_text("".join(
        f"{f},{i},{_num(x)},{_num(y)},{_num(w)},{_num(h)},{s},{c},{tr},{oc}\n" for f, i, x, y, w, h, s, c, tr, oc in rows
    ))
    gt = visdrone.read_visdrone_annotation(path)
    people = [r for r in rows if r[7] in (1, 2)]
    regions = [r for r in rows if r[7] in (0, 11)]
    assert gt.frames.tolist() == [r[0] for r in people] and gt.ids.tolist() == [r[1] for r in people]
    assert np.array_equal(gt.boxes, np.array([r[2:6] for r in people], dtype=np.float64).reshape(-1, 4))
    assert gt.evaluated.tolist() == [r[7] == 1 and r[6] == 1 for r in people]
    assert gt.distractor.tolist() == [not (r[7] == 1 and r[6] == 1) for r in people]
    assert gt.visibility.tolist() == [visdrone.OCCLUSION_VISIBILITY[r[9]] for r in people]
    assert np.array_equal(gt.ignore_regions, np.array([(r[0], *r[2:6]) for r in regions], dtype=np.float64).reshape(-1, 5))
    assert gt.attributes["truncation"].tolist() == [r[8] for r in people]


@st.composite
def _pdestre_gt(draw) -> GroundTruth:
    keys = draw(st.lists(st.tuples(st.integers(1, 30), st.integers(0, 20)), unique=True, max_size=20))
    n = len(keys)
    attributes = {name: np.array([draw(st.integers(0, 12)) for _ in range(n)], dtype=np.int64)
                  for name in pdestre.ATTRIBUTE_NAMES}
    flags = np.array([draw(st.integers(0, 3)) for _ in range(n)], dtype=np.int64)
    return GroundTruth(
        np.array([k[0] for k in keys]), np.array([k[1] for k in keys]),
        np.array([(draw(_coord), draw(_coord), draw(_size), draw(_size)) for _ in range(n)]).reshape(-1, 4),
        visibility=np.array([draw(st.floats(0, 1)) for _ in range(n)]),
        evaluated=(flags & 1).astype(bool), distractor=(flags & 2).astype(bool), attributes=attributes,
    )


@settings(max_examples=30, **SETTINGS)
@given(gts=st.lists(_pdestre_gt(), min_size=1, max_size=3), wh_order=st.sampled_from(pdestre.WH_ORDERS))
def test_pdestre_folder_round_trips_through_load_pdestre(tmp_path_factory, gts, wh_order) -> None:
    root = tmp_path_factory.mktemp("pd")
    names = [f"08-11-2019-1-{k + 1}" for k in range(len(gts))]
    for name, gt in zip(names, gts):
        pdestre.write_pdestre_annotation(root / "annotation" / f"{name}.txt", gt, wh_order)
    ds = pdestre.load_pdestre(root, wh_order=wh_order)
    assert ds.names() == names
    for seq, gt in zip(ds, gts):
        assert seq.gt.equals(gt) and seq.meta["day"] == "08-11-2019"
        assert seq.info.length == (int(gt.frames.max()) if len(gt) else 0)


# --- invalid lines always give the documented error -----------------------------------------------------------

_BAD_TOKENS = ["", "abc", "nan", "inf", "-inf", "1e999", "0x10", "--1", "1..2", "5;"]
# (columns the reader parses, required columns, semantic corruptions: (column, value, message))
_MOT_KINDS = {
    "mot_gt": (9, 7, [(0, "0", "frame numbers start at 1"), (0, "2.5", "frame must be an integer"),
                      (1, "-3", "id must not be negative"), (1, "1.5", "id must be an integer"),
                      (4, "0", "box width must be positive"), (5, "-2", "box height must be positive")]),
    "mot_gt_mot17": (9, 7, [(7, "99", "class must be one of 1..13"), (8, "1.5", "visibility must lie in [0, 1]"),
                            (7, "1.5", "class must be an integer")]),
    "mot_det": (7, 7, [(0, "-1", "frame numbers start at 1"), (4, "-1", "box width must be positive")]),
    "mot_results": (7, 6, [(1, "-1", "id must not be negative"), (5, "0", "box height must be positive")]),
}


@settings(max_examples=200, **SETTINGS)
@given(
    kind=st.sampled_from(sorted(_MOT_KINDS)),
    n_good=st.integers(1, 6),
    where=st.integers(0, 6),
    data=st.data(),
)
def test_mot_invalid_line_is_reported_with_file_and_line(tmp_path_factory, kind, n_good, where, data) -> None:
    ncols, required, semantic = _MOT_KINDS[kind]
    good = [f"{k + 1},1,10,20,30,40,1,1,1" for k in range(n_good)]
    where = min(where, n_good)
    bad = f"{n_good + 5},1,10,20,30,40,1,1,1".split(",")  # a frame of its own: only the corruption is wrong
    mode = data.draw(st.sampled_from(["token", "semantic", "short", "duplicate"]))
    if mode == "token":
        col = data.draw(st.integers(0, ncols - 1))
        bad[col] = data.draw(st.sampled_from(_BAD_TOKENS))
        message = f"column {col + 1}"
    elif mode == "semantic":
        col, value, message = data.draw(st.sampled_from(semantic))
        bad[col] = value
    elif mode == "short":
        bad = bad[: data.draw(st.integers(1, required - 1))]
        message = f"needs at least {required}"
    else:
        assume(kind != "mot_det" and where > 0)  # detections carry no ids; a copy of line 1 after it
        bad = good[0].split(",")
        message = "duplicate id 1 in frame 1 (first on line 1)"
    lines = good[:where] + [",".join(bad)] + good[where:]
    path = tmp_path_factory.mktemp("bad") / "f.txt"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetFormatError) as err:
        PARSERS[kind](path)
    assert err.value.path == str(path) and err.value.line == where + 1, str(err.value)
    assert message in str(err.value) and "\n" not in str(err.value)


_TEXTISH = st.text(alphabet="0123456789.,-+eE nainf\t\r\n[]=Sequence", max_size=300)


@settings(max_examples=300, **SETTINGS)
@given(kind=st.sampled_from(sorted(PARSERS)), content=st.one_of(_TEXTISH, st.binary(max_size=200)))
def test_any_input_loads_or_raises_dataset_format_error(tmp_path_factory, kind, content) -> None:
    path = tmp_path_factory.mktemp("any") / "f.txt"
    if isinstance(content, str):
        path.write_text(content, encoding="utf-8")
    else:
        path.write_bytes(content)
    try:
        PARSERS[kind](path)
    except DatasetFormatError as exc:
        assert exc.path == str(path) and "\n" not in str(exc)


# --- regressions found by fuzz/fuzz_annotations.py (atheris) --------------------------------------------------

FUZZ_CRASHES = [
    # OverflowError: Python int too large to convert to C long (np.array(frames, dtype=np.int64));
    # fixed in visdrone._int_field: integers beyond 2**53 are "out of range"
    ("visdrone_gt", b"17777777777777777777777777777777777,1,10,20,30,40,1,1,0,0\n1,2,5,5,9,9,0,0,0,0\n",
     "frame '17777777777777777777777777777777777' is out of range"),
    ("visdrone_results", b"1,99999999999999999999,10,20,30,40,0.9,1,-1,-1\n", "target_id"),
]


@pytest.mark.parametrize("kind, content, message", FUZZ_CRASHES)
def test_fuzz_regressions(tmp_path: Path, kind: str, content: bytes, message: str) -> None:
    path = tmp_path / "crash.txt"
    path.write_bytes(content)
    with pytest.raises(DatasetFormatError, match="out of range") as err:
        PARSERS[kind](path)
    assert message in str(err.value) and err.value.line == 1


# --- metrics ------------------------------------------------------------------------------------------------

@st.composite
def _gt_with_roles(draw) -> GroundTruth:
    rows = []
    for t in range(1, draw(st.integers(1, 5)) + 1):
        for i in draw(st.sets(st.integers(1, 6), max_size=5)):
            rows.append((t, i, draw(st.floats(0, 120)), draw(st.floats(0, 60)), draw(st.floats(1, 50)),
                         draw(st.floats(1, 80)), draw(st.sampled_from(["eval", "eval", "distractor", "ignored"]))))
    regions = [(draw(st.integers(1, 5)), draw(st.floats(0, 100)), draw(st.floats(0, 50)), draw(st.floats(1, 60)),
                draw(st.floats(1, 60))) for _ in range(draw(st.integers(0, 2)))]
    return GroundTruth(
        np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
        np.array([r[2:6] for r in rows]).reshape(-1, 4),
        evaluated=np.array([r[6] == "eval" for r in rows], dtype=bool),
        distractor=np.array([r[6] == "distractor" for r in rows], dtype=bool),
        ignore_regions=np.array(regions).reshape(-1, 5),
    )


@st.composite
def _any_tracks(draw) -> Tracks:
    keys = draw(st.lists(st.tuples(st.integers(1, 6), st.integers(0, 8)), unique=True, max_size=25))
    return Tracks(
        np.array([k[0] for k in keys]), np.array([k[1] for k in keys]),
        np.array([(draw(st.floats(-50, 150)), draw(st.floats(-50, 80)), draw(st.floats(0.5, 80)),
                   draw(st.floats(0.5, 90))) for _ in keys]).reshape(-1, 4),
        np.array([draw(st.floats(0, 1)) for _ in keys]),
    )


RATIO_KEYS = ("MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1", "HOTA", "DetA", "AssA", "LocA")


def _check_ranges(r: dict) -> None:
    assert all(math.isfinite(r[k]) for k in ("MOTA",) + RATIO_KEYS)
    assert r["MOTA"] <= 1.0
    for k in RATIO_KEYS:
        assert 0.0 <= r[k] <= 1.0 + 1e-12, (k, r[k])
    for k in ("FP", "FN", "IDSW", "Frag", "TP", "MT", "PT", "ML"):
        assert r[k] >= 0 and float(r[k]).is_integer(), k


@settings(max_examples=60, **SETTINGS)
@given(gt=_gt_with_roles(), tracks=_any_tracks())
def test_metrics_on_random_roles_never_crash_and_stay_in_range(gt, tracks) -> None:
    r = evaluate_sequence(gt, tracks)
    _check_ranges(r)
    assert r["TP"] + r["FN"] == r["GT"] == int(gt.evaluated.sum())
    assert r["TP"] + r["FP"] <= len(tracks)  # boxes on distractors / in ignore regions are removed, never added


@settings(max_examples=50, **SETTINGS)
@given(gt=_gt_with_roles())
def test_perfect_result_scores_one_with_overlaps_and_distractors(gt) -> None:
    ev = gt.evaluated
    assume(ev.any())
    # overlapping GT boxes are allowed, identical ones are not (a tie has no right answer)
    boxes = gt.boxes[ev]
    keys = {(int(f), tuple(b)) for f, b in zip(gt.frames[ev], boxes)}
    assume(len(keys) == int(ev.sum()))
    # an evaluated box that a distractor overlaps by IoU >= 0.5 may be claimed by it (TrackEval's rule)
    from mot_bench.geometry import iou_matrix

    for f in np.unique(gt.frames):
        e, d = (gt.frames == f) & ev, (gt.frames == f) & gt.distractor
        if e.any() and d.any():
            assume(iou_matrix(gt.boxes[e], gt.boxes[d]).max() < 0.5)
    assume(len(gt.ignore_regions) == 0)
    perfect = Tracks(gt.frames[ev], gt.ids[ev], gt.boxes[ev])
    r = evaluate_sequence(gt, perfect)
    assert r["MOTA"] == 1.0 and r["IDF1"] == 1.0 and r["FP"] == r["FN"] == r["IDSW"] == 0


@settings(max_examples=40, **SETTINGS)
@given(pairs=st.lists(st.tuples(_gt_with_roles(), _any_tracks()), min_size=1, max_size=4))
def test_combined_metrics_stay_in_range_and_sum_counts(pairs) -> None:
    results = [evaluate_sequence(g, t) for g, t in pairs]
    c = combine(results)
    _check_ranges(c)
    for k in ("FP", "FN", "IDSW", "TP", "GT"):
        assert c[k] == sum(r[k] for r in results), k
