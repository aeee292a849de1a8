"""MOTChallenge files: parsing rules, strict validation, lossless round trips and split folders."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mot_bench.data.mot import (
    detect_gt_benchmark, format_number, load_mot, read_mot_detections, read_mot_gt, read_mot_gt_as,
    read_mot_results, read_seqinfo, write_mot_detections, write_mot_gt, write_mot_results,
)
from mot_bench.data.sequence import Detections, GroundTruth, Tracks
from mot_bench.errors import DatasetFormatError
from paths import FIXTURES, SHARED_DATA

DATA = FIXTURES
SHARED = SHARED_DATA / "mot15"


def _write(tmp_path: Path, text: str, name: str = "f.txt") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# --- ground truth rules ------------------------------------------------------------------------------------------

def test_mot17_roles(tmp_path: Path) -> None:
    p = _write(tmp_path, "\n".join([
        "1,1,10,10,20,40,1,1,0.9",   # evaluated pedestrian
        "1,2,50,10,20,40,0,1,0.5",   # pedestrian with flag 0: ignored
        "1,3,90,10,20,40,0,7,1.0",   # static person: distractor
        "1,4,130,10,20,40,1,2,1.0",  # person on vehicle: distractor
        "1,5,170,10,20,40,0,3,1",    # car: ignored
        "1,6,210,10,20,40,0,6,1",    # non-MOT vehicle: distractor only for MOT20
        "",
        "2,1,11,10,20,40,1,1,0.25",
    ]) + "\n")
    gt, bench = read_mot_gt_as(p)
    assert bench == "MOT17"
    assert gt.evaluated.tolist() == [True, False, False, False, False, False, True]
    assert gt.distractor.tolist() == [False, False, True, True, False, False, False]
    assert gt.classes.tolist() == [1, 1, 7, 2, 3, 6, 1]
    assert gt.visibility.tolist() == [0.9, 0.5, 1.0, 1.0, 1.0, 1.0, 0.25]
    assert read_mot_gt(p, "MOT20").distractor.tolist() == [False, False, True, True, False, True, False]


def test_mot20_detected_from_folder_name(tmp_path: Path) -> None:
    folder = tmp_path / "MOT20-train" / "MOT20-01" / "gt"
    folder.mkdir(parents=True)
    p = _write(folder, "1,1,10,10,20,40,0,6,1\n", "gt.txt")
    assert detect_gt_benchmark(p) == "MOT20"
    assert read_mot_gt(p).distractor.tolist() == [True]


def test_mot15_detection_and_considered_flag(tmp_path: Path) -> None:
    p = _write(tmp_path, "1,1,10,10,20,40,1,-1,-1,-1\n1,2,50,10,20,40,0,-1,-1,-1\n")
    gt, bench = read_mot_gt_as(p)
    assert bench == "MOT15"
    assert gt.evaluated.tolist() == [True, False] and not gt.distractor.any()
    # World coordinates in the last columns (TUD-Stadtmitte, PETS09-S2L1) are MOT15 too.
    assert detect_gt_benchmark(_write(tmp_path, "1,1,88,99,61.08,218.56,1,4.4852,5.5016,0\n", "w.txt")) == "MOT15"
    # 7 columns only: MOT15.
    assert detect_gt_benchmark(_write(tmp_path, "1,1,88,99,61,218,1\n", "s.txt")) == "MOT15"
    with pytest.raises(DatasetFormatError, match="needs 9 columns") as e:
        read_mot_gt(_write(tmp_path, "1,1,88,99,61,218,1\n", "s.txt"), "MOT17")
    assert e.value.line == 1


def test_real_mot15_ground_truth() -> None:
    if not SHARED.is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    pets = read_mot_gt(SHARED / "PETS09-S2L1" / "gt" / "gt.txt")
    assert len(pets) == 4650 and int((~pets.evaluated).sum()) == 174  # rows with "considered" 0
    for name, n in (("TUD-Campus", 359), ("TUD-Stadtmitte", 1156)):
        gt, bench = read_mot_gt_as(SHARED / name / "gt" / "gt.txt")
        assert (len(gt), int(gt.evaluated.sum()), bench) == (n, n, "MOT15")


# --- malformed input ---------------------------------------------------------------------------------------------

BAD_GT = [
    ("1,1,10,10,20\n", 1, "at least 7"),
    ("1,1,10,10,20,40,1,1,1\n2,1,x,10,20,40,1,1,1\n", 2, "column 3 (x) is not a number"),
    ("1.5,1,10,10,20,40,1,1,1\n", 1, "frame must be an integer"),
    ("1,2.5,10,10,20,40,1,1,1\n", 1, "id must be an integer"),
    ("0,1,10,10,20,40,1,1,1\n", 1, "frame numbers start at 1"),
    ("1,1,10,10,0,40,1,1,1\n", 1, "width must be positive"),
    ("1,1,10,10,20,-4,1,1,1\n", 1, "height must be positive"),
    ("\n1,1,10,10,20,40,1,1,1\n\n1,1,12,10,20,40,1,1,1\n", 4, "duplicate id 1 in frame 1 (first on line 2)"),
    ("1,1,nan,10,20,40,1,1,1\n", 1, "not a finite number"),
    ("1,1,10,inf,20,40,1,1,1\n", 1, "not a finite number"),
    ("1,-3,10,10,20,40,1,1,1\n", 1, "must not be negative"),
]


@pytest.mark.parametrize("text,line,message", BAD_GT)
def test_bad_gt_lines(tmp_path: Path, text: str, line: int, message: str) -> None:
    p = _write(tmp_path, text)
    with pytest.raises(DatasetFormatError) as e:
        read_mot_gt(p)
    assert (e.value.path, e.value.line) == (str(p), line)
    assert message in str(e.value) and str(e.value).startswith(f"{p}:{line}: ")


def test_bad_explicit_mot17_columns(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="class must be one of 1..13") as e:
        read_mot_gt(_write(tmp_path, "1,1,10,10,20,40,1,1,1\n1,2,10,10,20,40,1,14,1\n"), "MOT17")
    assert e.value.line == 2
    with pytest.raises(DatasetFormatError, match="visibility must lie in"):
        read_mot_gt(_write(tmp_path, "1,1,10,10,20,40,1,1,1.5\n"), "MOT16")
    with pytest.raises(DatasetFormatError, match="class must be an integer"):
        read_mot_gt(_write(tmp_path, "1,1,10,10,20,40,1,1.5,1\n"), "MOT17")
    with pytest.raises(ValueError, match="benchmark"):
        read_mot_gt(_write(tmp_path, ""), "MOT99")


@pytest.mark.parametrize("text,line,message", [
    ("1,1,10,10,20\n", 1, "at least 6"),
    ("1,3,10,10,20,40,1\n1,3,10,10,20,40,1\n", 2, "duplicate id 3 in frame 1"),
    ("1,-1,10,10,20,40,0.9\n", 1, "a detection file?"),
    ("1,1,10,10,20,0,1\n", 1, "height must be positive"),
    ("1,1,10,10,20,40,abc\n", 1, "column 7 (score) is not a number"),
])
def test_bad_result_lines(tmp_path: Path, text: str, line: int, message: str) -> None:
    with pytest.raises(DatasetFormatError, match=re.escape(message)) as e:
        read_mot_results(_write(tmp_path, text))
    assert e.value.line == line


@pytest.mark.parametrize("text,line,message", [
    ("1,-1,10,10,20,40\n", 1, "at least 7"),
    ("1,-1,10,10,20,40,0.9\n0,-1,10,10,20,40,0.9\n", 2, "frame numbers start at 1"),
    ("1,-1,10,10,-2,40,0.9\n", 1, "width must be positive"),
    ("1,-1,10,10,20,40,nan\n", 1, "not a finite number"),
])
def test_bad_detection_lines(tmp_path: Path, text: str, line: int, message: str) -> None:
    with pytest.raises(DatasetFormatError, match=re.escape(message)) as e:
        read_mot_detections(_write(tmp_path, text))
    assert e.value.line == line


def test_missing_empty_and_binary_files(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist"):
        read_mot_results(tmp_path / "nope.txt")
    with pytest.raises(DatasetFormatError, match="not a file"):
        read_mot_gt(tmp_path)
    assert len(read_mot_gt(_write(tmp_path, ""))) == 0
    assert len(read_mot_results(_write(tmp_path, "\n  \n"))) == 0
    assert len(read_mot_detections(_write(tmp_path, ""))) == 0
    (tmp_path / "b.txt").write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(DatasetFormatError, match="not a text file"):
        read_mot_gt(tmp_path / "b.txt")


def test_detections_keep_file_order_and_results_optional_score(tmp_path: Path) -> None:
    d = read_mot_detections(_write(tmp_path, "2,-1,5,5,10,10,0.3\n1,-1,1,1,10,10,0.9\n2,-1,0,0,10,10,0.8\n"))
    assert d.frames.tolist() == [2, 1, 2]
    assert d.frame(2)[:, 4].tolist() == [0.3, 0.8]  # file order within the frame, not by score
    r = read_mot_results(_write(tmp_path, "1 4 1 1 10 10\n", "ws.txt"))  # whitespace separated, no score
    assert r.ids.tolist() == [4] and r.scores.tolist() == [1.0]


# --- round trips ---------------------------------------------------------------------------------------------------

_num = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
_pos = st.floats(1e-6, 1e6, allow_nan=False, allow_infinity=False)


@st.composite
def _tracks(draw) -> Tracks:
    keys = draw(st.lists(st.tuples(st.integers(1, 50), st.integers(0, 30)), unique=True, max_size=30))
    n = len(keys)
    boxes = [(draw(_num), draw(_num), draw(_pos), draw(_pos)) for _ in range(n)]
    scores = [draw(st.one_of(_num, st.integers(-5, 5).map(float))) for _ in range(n)]
    return Tracks(np.array([k[0] for k in keys]), np.array([k[1] for k in keys]),
                  np.array(boxes).reshape(-1, 4), np.array(scores))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_tracks())
def test_results_round_trip_exactly(tmp_path: Path, tracks: Tracks) -> None:
    path = tmp_path / "r.txt"
    write_mot_results(path, tracks)
    back = read_mot_results(path)
    want = tracks.sorted()
    for a, b in ((want.frames, back.frames), (want.ids, back.ids), (want.boxes, back.boxes),
                 (want.scores, back.scores)):
        assert a.shape == b.shape and np.array_equal(a, b)
    lines = path.read_text().splitlines()
    assert all(line.endswith(",-1,-1,-1") for line in lines)
    pairs = [tuple(map(int, line.split(",")[:2])) for line in lines]
    assert pairs == sorted(pairs)  # sorted by frame, then id
    assert not list(tmp_path.glob(".*.tmp"))  # atomic write leaves no temporary file


@st.composite
def _gt(draw) -> GroundTruth:
    keys = draw(st.lists(st.tuples(st.integers(1, 40), st.integers(1, 20)), unique=True, max_size=30))
    classes = np.array([draw(st.sampled_from([1, 1, 1, 2, 3, 7, 8, 12])) for _ in keys], dtype=np.int64)
    flags = np.array([draw(st.booleans()) for _ in keys], dtype=bool)
    return GroundTruth(
        np.array([k[0] for k in keys]), np.array([k[1] for k in keys]),
        np.array([(draw(_num), draw(_num), draw(_pos), draw(_pos)) for _ in keys]).reshape(-1, 4),
        visibility=np.array([draw(st.floats(0, 1)) for _ in keys]),
        evaluated=(classes == 1) & flags, distractor=np.isin(classes, [2, 7, 8, 12]), classes=classes,
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_gt())
def test_gt_round_trips_exactly(tmp_path: Path, gt: GroundTruth) -> None:
    path = tmp_path / "gt.txt"
    write_mot_gt(path, gt)
    assert read_mot_gt(path, "MOT17").equals(gt)
    write_mot_gt(path, gt, "MOT15")
    back, bench = read_mot_gt_as(path)
    assert bench == "MOT15" or len(gt) == 0
    assert np.array_equal(back.evaluated, gt.evaluated) and np.array_equal(back.boxes, gt.boxes)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_tracks())
def test_detections_round_trip_in_stored_order(tmp_path: Path, tracks: Tracks) -> None:
    dets = Detections(tracks.frames, tracks.boxes, tracks.scores)
    write_mot_detections(tmp_path / "det.txt", dets)
    back = read_mot_detections(tmp_path / "det.txt")
    assert np.array_equal(back.frames, dets.frames) and np.array_equal(back.boxes, dets.boxes)
    assert np.array_equal(back.scores, dets.scores)


def test_format_number() -> None:
    assert [format_number(v) for v in (3.0, -1.0, 0.1, 1e300, 12.5)] == ["3", "-1", "0.1", "1e+300", "12.5"]
    assert float(format_number(0.1 + 0.2)) == 0.1 + 0.2
    with pytest.raises(ValueError):
        format_number(float("nan"))


def test_writer_refuses_unreadable_rows(tmp_path: Path) -> None:
    bad = Tracks(np.array([0]), np.array([1]), np.array([[0, 0, 1, 1.0]]))
    with pytest.raises(DatasetFormatError, match="frame < 1"):
        write_mot_results(tmp_path / "r.txt", bad)
    assert not (tmp_path / "r.txt").exists()


# --- seqinfo.ini and split folders -----------------------------------------------------------------------------

SEQINFO = "[Sequence]\nname=S1\nimDir=img1\nframeRate=25\nseqLength=3\nimWidth=64\nimHeight=48\nimExt=.jpg\n"


def test_read_seqinfo(tmp_path: Path) -> None:
    info = read_seqinfo(_write(tmp_path, SEQINFO, "seqinfo.ini"))
    assert (info.name, info.fps, info.length, info.width, info.height, info.dataset) == ("S1", 25.0, 3, 64, 48, "mot")
    with pytest.raises(DatasetFormatError, match="no seqLength"):
        read_seqinfo(_write(tmp_path, SEQINFO.replace("seqLength=3\n", ""), "a.ini"))
    with pytest.raises(DatasetFormatError, match="imWidth is not a number"):
        read_seqinfo(_write(tmp_path, SEQINFO.replace("imWidth=64", "imWidth=wide"), "b.ini"))
    with pytest.raises(DatasetFormatError, match=r"no \[Sequence\] section"):
        read_seqinfo(_write(tmp_path, "[Other]\nx=1\n", "c.ini"))
    with pytest.raises(DatasetFormatError, match="not an INI file"):
        read_seqinfo(_write(tmp_path, "garbage without section\n", "d.ini"))


def _make_split(root: Path) -> None:
    s1 = root / "S1"
    (s1 / "gt").mkdir(parents=True)
    (s1 / "det").mkdir()
    (s1 / "seqinfo.ini").write_text(SEQINFO)
    (s1 / "gt" / "gt.txt").write_text("1,1,1,1,10,10,1,1,1\n3,1,2,1,10,10,1,1,1\n")
    (s1 / "det" / "det.txt").write_text("1,-1,1,1,10,10,0.9\n")
    s2 = root / "S2" / "gt"  # no seqinfo, no det: size and length from its 7 images
    s2.mkdir(parents=True)
    (s2 / "gt.txt").write_text("1,1,1,1,10,10,1,-1,-1,-1\n7,2,1,1,10,10,1,-1,-1,-1\n")
    import cv2

    (root / "S2" / "img1").mkdir()
    for k in range(1, 8):
        cv2.imwrite(str(root / "S2" / "img1" / f"{k:06d}.jpg"), np.zeros((24, 40, 3), np.uint8))
    (root / "notes").mkdir()  # not a sequence folder


def test_load_mot_split(tmp_path: Path) -> None:
    _make_split(tmp_path)
    ds = load_mot(tmp_path)
    assert ds.kind == "mot" and ds.names() == ["S1", "S2"]
    s1, s2 = ds["S1"], ds["S2"]
    assert s1.info.length == 3 and s1.frames is None and len(s1.detections) == 1
    assert s1.meta["gt_benchmark"] == "MOT17" and s2.meta["gt_benchmark"] == "MOT15"
    assert (s2.info.name, s2.info.length, s2.info.width, s2.info.height, s2.info.fps) == ("S2", 7, 40, 24, 30.0)
    assert "seqinfo.ini does not exist: frame size 40x24 and length 7 taken from the frames" in s2.meta["warnings"][0]
    assert s2.detections is None
    assert load_mot(tmp_path / "S1").names() == ["S1"]  # a single sequence folder works too


def test_load_mot_skip_bad(tmp_path: Path) -> None:
    _make_split(tmp_path)
    (tmp_path / "S2" / "gt" / "gt.txt").write_text("1,1,1,1,10,10,1,1,1\nbroken\n")
    with pytest.raises(DatasetFormatError) as e:
        load_mot(tmp_path)
    assert e.value.line == 2
    ds = load_mot(tmp_path, skip_bad=True)
    assert ds.names() == ["S1"] and "gt.txt:2" in ds.skipped["S2"]
    with pytest.raises(DatasetFormatError, match="no MOTChallenge sequence folder"):
        load_mot(tmp_path / "notes")
    with pytest.raises(DatasetFormatError, match="does not exist"):
        load_mot(tmp_path / "missing")


def test_load_mot_image_folder(tmp_path: Path) -> None:
    cv2 = pytest.importorskip("cv2")
    pytest.importorskip("mot_bench.data.video")
    _make_split(tmp_path)
    img = tmp_path / "S1" / "img1"
    img.mkdir()
    for k in (1, 2, 3):
        frame = np.zeros((48, 64, 3), dtype=np.uint8)
        frame[..., 2] = 200  # BGR red on disk
        cv2.imwrite(str(img / f"{k:06d}.png"), frame)
    seq = load_mot(tmp_path)["S1"]
    assert len(seq.frames) == 3 and seq.frame(1).shape == (48, 64, 3)
    assert seq.frame(2)[0, 0].tolist() == [200, 0, 0]  # RGB


def test_load_real_mot15() -> None:
    if not SHARED.is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    pytest.importorskip("mot_bench.data.video")
    ds = load_mot(SHARED)
    assert ds.names() == ["PETS09-S2L1", "TUD-Campus", "TUD-Stadtmitte"]
    pets = ds["PETS09-S2L1"]
    assert (pets.info.length, pets.info.width, pets.info.height, pets.info.fps) == (795, 768, 576, 7.0)
    assert pets.frames is not None and len(pets.frames) == 795  # vtest.avi: the folder's one video
    assert pets.frame(1).shape == (576, 768, 3)
    assert len(pets.detections) == 4359 and ds["TUD-Campus"].frames is None
    assert len(ds["TUD-Stadtmitte"].gt) == 1156


def _folder_with_bad_video(root: Path) -> Path:
    """A sequence folder with seqinfo.ini, GT, detections and a video file that is not a video."""
    seq = root / "S1"
    (seq / "gt").mkdir(parents=True)
    (seq / "det").mkdir()
    (seq / "seqinfo.ini").write_text(SEQINFO)
    (seq / "gt" / "gt.txt").write_text("".join(f"{f},1,10,10,20,30,1,1,1\n" for f in (1, 2, 3)))
    (seq / "det" / "det.txt").write_text("".join(f"{f},-1,11,10,20,30,0.9,-1,-1,-1\n" for f in (1, 2, 3)))
    (seq / "video.avi").write_bytes(bytes(range(256)) * 64)
    return seq


def test_a_seqinfo_folder_opens_its_frames_when_they_are_first_needed(tmp_path: Path) -> None:
    """seqinfo.ini gives the size and length, so loading opens no video (nor imports OpenCV): a tracker without
    pixels runs although the video is unreadable; one that needs pixels stops with one line naming the video."""
    import subprocess
    import sys

    seq = _folder_with_bad_video(tmp_path)
    code = ("import sys; from mot_bench.data.mot import load_sequence; "
            f"s = load_sequence({str(seq)!r}); print(s.has_frames, 'cv2' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "False"]

    def run(tracker: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "mot_bench", "run", "--tracker", tracker, "--dataset",
                               f"mot:{seq}", "--output", str(tmp_path / tracker), "--quiet"],
                              capture_output=True, text=True)

    ok = run("iou")
    assert ok.returncode == 0, ok.stderr
    bad = run("viou")
    lines = [line for line in bad.stderr.splitlines() if line.strip() and "note:" not in line]
    assert bad.returncode != 0 and len(lines) == 1 and "video.avi" in lines[0] and "cannot open video" in lines[0], \
        bad.stderr
