"""VisDrone2019-MOT annotations, result files and the ``visdrone:PATH`` loader."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mot_bench.data.sequence import Tracks
from mot_bench.data.visdrone import (
    format_visdrone_results,
    load_visdrone,
    read_visdrone_annotation,
    read_visdrone_results,
    write_visdrone_results,
)
from mot_bench.errors import DatasetFormatError

ANNOTATION = """\
1,1,10,20,30,60,1,1,0,0
1,2,50,20,30,60,1,2,0,1
1,3,90,20,30,60,0,1,1,2
1,4,100,100,80,40,1,4,0,0
1,0,0,0,40,40,0,0,0,0
2,1,12,20,30,60,1,1,0,1
2,0,150,100,20,20,0,11,0,0
"""


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_annotation_semantics(tmp_path: Path) -> None:
    gt = read_visdrone_annotation(_write(tmp_path / "a.txt", ANNOTATION))
    # car row dropped, ignored regions moved out: pedestrians and people remain
    assert gt.frames.tolist() == [1, 1, 1, 2]
    assert gt.ids.tolist() == [1, 2, 3, 1]
    assert gt.evaluated.tolist() == [True, False, False, True]  # only pedestrian with score 1
    assert gt.distractor.tolist() == [False, True, True, False]  # people, and an ignored (score 0) pedestrian
    assert gt.classes.tolist() == [1, 2, 1, 1]
    assert gt.visibility.tolist() == [1.0, 0.75, 0.25, 0.75]
    assert gt.attributes["truncation"].tolist() == [0, 0, 1, 0]
    assert gt.attributes["occlusion"].tolist() == [0, 1, 2, 1]
    assert gt.boxes[0].tolist() == [10, 20, 30, 60]
    assert gt.ignore_regions.tolist() == [[1, 0, 0, 40, 40], [2, 150, 100, 20, 20]]
    assert gt.identities().tolist() == [1]


def test_blank_lines_and_trailing_comma(tmp_path: Path) -> None:
    gt = read_visdrone_annotation(_write(tmp_path / "a.txt", "\n1,1,1,2,3,4,1,1,0,0,\n\n2,1,1,2,3,4,1,1,0,0\n"))
    assert len(gt) == 2


@pytest.mark.parametrize(
    "line, problem",
    [
        ("1,1,10,20,30,60,1,1,0", "expected 10 comma-separated fields"),
        ("1,1,10,20,30,60,1,1,0,0,5", "expected 10"),
        ("0,1,10,20,30,60,1,1,0,0", "frame 0 is below 1"),
        ("x,1,10,20,30,60,1,1,0,0", "frame 'x' is not a number"),
        ("1.5,1,10,20,30,60,1,1,0,0", "frame '1.5' is not an integer"),
        ("1,1,10,20,0,60,1,1,0,0", "box size 0x60 is not positive"),
        ("1,1,10,nan,30,60,1,1,0,0", "top 'nan' is not finite"),
        ("1,1,10,20,30,60,2,1,0,0", "score 2 must be 0"),
        ("1,1,10,20,30,60,1,12,0,0", "category 12 is not a VisDrone category"),
        ("1,1,10,20,30,60,1,1,3,0", "truncation 3"),
        ("1,1,10,20,30,60,1,1,0,3", "occlusion 3"),
        ("1,1,10,20,30,60,1,-1,0,0", "category -1 is only valid in result files"),
    ],
)
def test_bad_annotation_lines(tmp_path: Path, line: str, problem: str) -> None:
    path = _write(tmp_path / "a.txt", "1,5,1,1,5,5,1,1,0,0\n" + line + "\n")
    with pytest.raises(DatasetFormatError, match=problem) as err:
        read_visdrone_annotation(path)
    assert err.value.path == str(path) and err.value.line == 2
    assert f"{path}:2: " in str(err.value)


def test_duplicate_target_in_frame(tmp_path: Path) -> None:
    path = _write(tmp_path / "a.txt", "1,5,1,1,5,5,1,1,0,0\n1,5,9,9,5,5,1,1,0,0\n")
    with pytest.raises(DatasetFormatError, match=r"target 5 appears twice in frame 1 \(first on line 1\)"):
        read_visdrone_annotation(path)


def test_missing_annotation_file(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist"):
        read_visdrone_annotation(tmp_path / "nope.txt")


def test_results_filter_by_category(tmp_path: Path) -> None:
    path = _write(tmp_path / "r.txt", "1,7,1.5,2.25,10,20,0.9,1,-1,-1\n1,8,5,5,10,10,0.3,4,-1,-1\n")
    tracks = read_visdrone_results(path)
    assert tracks.ids.tolist() == [7, 8] and tracks.scores.tolist() == [0.9, 0.3]
    only = read_visdrone_results(path, categories={1})
    assert only.ids.tolist() == [7] and only.boxes[0].tolist() == [1.5, 2.25, 10, 20]


# -- property tests ----------------------------------------------------------------------------------------------
_coord = st.floats(min_value=-1e4, max_value=1e5, allow_nan=False, allow_infinity=False)
_size = st.floats(min_value=1e-3, max_value=1e4, allow_nan=False, allow_infinity=False)
_row = st.tuples(
    st.integers(1, 5000), st.integers(-1, 10**6), _coord, _coord, _size, _size,
    st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(_row, max_size=40, unique_by=lambda r: (r[0], r[1])))
def test_results_round_trip(tmp_path: Path, rows: list[tuple]) -> None:
    tracks = Tracks(
        frames=np.array([r[0] for r in rows], dtype=np.int64),
        ids=np.array([r[1] for r in rows], dtype=np.int64),
        boxes=np.array([r[2:6] for r in rows], dtype=np.float64).reshape(-1, 4),
        scores=np.array([r[6] for r in rows], dtype=np.float64),
    )
    path = tmp_path / "res.txt"
    write_visdrone_results(path, tracks)
    back = read_visdrone_results(path)
    want = tracks.sorted()
    assert np.array_equal(back.frames, want.frames) and np.array_equal(back.ids, want.ids)
    assert np.array_equal(back.boxes, want.boxes) and np.array_equal(back.scores, want.scores)
    assert format_visdrone_results(back) == path.read_text()


_bad_field = st.sampled_from(["", "abc", "nan", "inf", "1e999", "--1", "0x10", "1,5"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    column=st.integers(0, 9),
    bad=_bad_field,
    good_before=st.integers(0, 3),
    reader=st.sampled_from(["annotation", "results"]),
)
def test_invalid_lines_always_raise_with_file_and_line(
    tmp_path: Path, column: int, bad: str, good_before: int, reader: str
) -> None:
    good = [f"{k + 1},1,10,20,30,40,1,1,0,0" for k in range(good_before)]
    fields = "9,2,10,20,30,40,1,1,0,0".split(",")
    fields[column] = bad
    path = tmp_path / "x.txt"
    path.write_text("\n".join(good + [",".join(fields)]) + "\n")
    read = read_visdrone_annotation if reader == "annotation" else read_visdrone_results
    with pytest.raises(DatasetFormatError) as err:
        read(path)
    assert err.value.path == str(path) and err.value.line == good_before + 1


@settings(max_examples=100, deadline=None)
@given(n_fields=st.integers(0, 20).filter(lambda n: n not in (10, 11)))
def test_wrong_field_counts_always_raise(tmp_path_factory: pytest.TempPathFactory, n_fields: int) -> None:
    path = tmp_path_factory.mktemp("fc") / "x.txt"
    path.write_text(",".join(["1"] * n_fields) + "\n" if n_fields else "1;2;3\n")
    with pytest.raises(DatasetFormatError, match="expected 10 comma-separated fields") as err:
        read_visdrone_results(path)
    assert err.value.line == 1


# -- loader ------------------------------------------------------------------------------------------------------
def _make_root(tmp_path: Path, n_images: int = 3, annotation: str = ANNOTATION) -> Path:
    root = tmp_path / "VisDrone2019-MOT-val"
    for name in ("uav0000086_00000_v", "uav0000117_02622_v"):
        seq = root / "sequences" / name
        seq.mkdir(parents=True)
        for k in range(1, n_images + 1):
            assert cv2.imwrite(str(seq / f"{k:07d}.jpg"), np.full((120, 200, 3), 30 * k, np.uint8))
        (root / "annotations").mkdir(exist_ok=True)
        (root / "annotations" / f"{name}.txt").write_text(annotation)
    return root


def test_load_visdrone(tmp_path: Path) -> None:
    ds = load_visdrone(_make_root(tmp_path))
    assert ds.kind == "visdrone" and ds.names() == ["uav0000086_00000_v", "uav0000117_02622_v"]
    seq = ds["uav0000086_00000_v"]
    assert (seq.info.length, seq.info.width, seq.info.height, seq.info.fps) == (3, 200, 120, 30.0)
    assert seq.info.dataset == "visdrone"
    assert seq.gt is not None and len(seq.gt) == 4
    assert seq.frame(2).shape == (120, 200, 3) and int(seq.frame(2)[0, 0, 0]) == 60


def test_load_visdrone_without_annotations(tmp_path: Path) -> None:
    root = _make_root(tmp_path)
    for f in (root / "annotations").iterdir():
        f.unlink()
    (root / "annotations").rmdir()
    ds = load_visdrone(root)
    assert all(seq.gt is None for seq in ds)


def test_load_visdrone_errors_and_skip_bad(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist"):
        load_visdrone(tmp_path / "none")
    (tmp_path / "flat").mkdir()
    with pytest.raises(DatasetFormatError, match="no 'sequences' folder"):
        load_visdrone(tmp_path / "flat")
    root = _make_root(tmp_path)
    bad = root / "annotations" / "uav0000117_02622_v.txt"
    bad.write_text("1,1,1,1,5,5,1,1,0,0\n9,1,1,1,5,5,1,1,0,0\n")  # frame 9 but only 3 images
    with pytest.raises(DatasetFormatError, match="annotations reach frame 9 but the sequence has 3 images"):
        load_visdrone(root)
    ds = load_visdrone(root, skip_bad=True)
    assert ds.names() == ["uav0000086_00000_v"]
    assert "frame 9" in ds.skipped["uav0000117_02622_v"]
    bad.unlink()
    with pytest.raises(DatasetFormatError, match="annotation file is missing"):
        load_visdrone(root)
