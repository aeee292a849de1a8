"""P-DESTRE annotation reader/writer and folder loader."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mot_bench.data import pdestre
from mot_bench.data.pdestre import (
    ATTRIBUTE_CODES,
    ATTRIBUTE_NAMES,
    check_wh_order,
    decode_attribute,
    load_pdestre,
    parse_day,
    read_official_splits,
    read_pdestre_annotation,
    write_pdestre_annotation,
)
from mot_bench.data.sequence import GroundTruth, Sequence, SequenceInfo
from mot_bench.errors import DatasetFormatError

HYPO = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def row(frame=1, pid=1, x=10, y=20, w=5, h=12, rest=None) -> str:
    """A valid 25-column line; ``rest`` overrides columns 6..24."""
    tail = rest if rest is not None else ["-1"] * 4 + [str(c % 3) for c in range(10, 25)]
    return ",".join([str(frame), str(pid), str(x), str(y), str(w), str(h)] + tail)


def write(tmp_path: Path, text: str, name: str = "seq.txt") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def full_gt(n: int, rng: np.random.Generator) -> GroundTruth:
    frames = np.sort(rng.integers(1, 40, n))
    ids = np.zeros(n, np.int64)
    for f in np.unique(frames):  # unique ids inside each frame
        idx = np.flatnonzero(frames == f)
        ids[idx] = rng.choice(1000, len(idx), replace=False)
    boxes = np.column_stack([rng.normal(0, 300, n), rng.normal(0, 300, n), rng.uniform(0.01, 400, n), rng.uniform(0.01, 400, n)])
    boxes[::3] = np.ceil(boxes[::3])  # integral values are written as integers (sizes stay >= 1)
    return GroundTruth(
        frames=frames, ids=ids, boxes=boxes, visibility=rng.uniform(0, 1, n), evaluated=rng.random(n) < 0.8,
        distractor=rng.random(n) < 0.2,
        attributes={name: rng.integers(-1, 13, n) for name in ATTRIBUTE_NAMES},
    )


# ----------------------------------------------------------------------------------------------- round trip


@pytest.mark.parametrize("wh_order", ["wh", "hw"])
def test_round_trip_is_exact(tmp_path: Path, wh_order: str) -> None:
    gt = full_gt(300, np.random.default_rng(1))
    path = tmp_path / "a.txt"
    write_pdestre_annotation(path, gt, wh_order=wh_order)
    back = read_pdestre_annotation(path, wh_order=wh_order)
    assert back.equals(gt)
    assert not list(tmp_path.glob(".*.tmp"))  # atomic write left no temporary file


def test_wh_order_swaps_the_size_columns(tmp_path: Path) -> None:
    path = write(tmp_path, row(w=5, h=12) + "\n")
    assert read_pdestre_annotation(path).boxes[0].tolist() == [10, 20, 5, 12]
    assert read_pdestre_annotation(path, wh_order="hw").boxes[0].tolist() == [10, 20, 12, 5]
    gt = read_pdestre_annotation(path)
    write_pdestre_annotation(tmp_path / "b.txt", gt, wh_order="hw")
    assert (tmp_path / "b.txt").read_text().split(",")[4:6] == ["12", "5"]
    with pytest.raises(ValueError, match="wh_order"):
        read_pdestre_annotation(path, wh_order="xy")


finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e12, max_value=1e12)
positive = st.floats(min_value=1e-9, max_value=1e9, allow_nan=False, allow_infinity=False)


@st.composite
def gts(draw) -> GroundTruth:
    n = draw(st.integers(0, 25))
    keys = draw(st.lists(st.tuples(st.integers(1, 10**6), st.integers(0, 10**6)), min_size=n, max_size=n, unique=True))
    return GroundTruth(
        frames=[k[0] for k in keys], ids=[k[1] for k in keys],
        boxes=[[draw(finite), draw(finite), draw(positive), draw(positive)] for _ in keys],
        visibility=[draw(st.floats(0, 1)) for _ in keys],
        evaluated=[draw(st.booleans()) for _ in keys], distractor=[draw(st.booleans()) for _ in keys],
        attributes={name: [draw(st.integers(-(2**40), 2**40)) for _ in keys] for name in ATTRIBUTE_NAMES},
    )


@HYPO
@given(gt=gts(), wh_order=st.sampled_from(["wh", "hw"]))
def test_property_round_trip(tmp_path: Path, gt: GroundTruth, wh_order: str) -> None:
    path = tmp_path / "p.txt"
    write_pdestre_annotation(path, gt, wh_order=wh_order)
    assert read_pdestre_annotation(path, wh_order=wh_order).equals(gt)


@HYPO
@given(gt=gts())
def test_property_fast_and_line_by_line_parsers_agree(tmp_path: Path, gt: GroundTruth) -> None:
    path = tmp_path / "f.txt"
    write_pdestre_annotation(path, gt)
    lines = pdestre._numbered_lines(path.read_text())
    fast = pdestre._parse_fast(lines)
    assert fast is not None  # written files always take the fast path
    assert np.array_equal(fast, pdestre._parse_slow(lines, path))


# ----------------------------------------------------------------------------------------------- malformed input

MALFORMED = [
    ("1,2,3,4,5", "at least 25"),
    (row(x="abc"), "x (column 3) is not a number"),
    (row(y="1_0"), "is not a number"),
    (row(w="nan"), "is not a number"),
    (row(w="1e999"), "not finite"),
    (row(frame="1.5"), "frame (column 1) must be an integer"),
    (row(pid="2.5"), "identity (column 2) must be an integer"),
    (row(frame=0), "must be >= 1"),
    (row(frame=-3), "must be >= 1"),
    (row(pid=-2), "-1 for a distractor"),
    (row(w=0), "box size (column 5) must be > 0"),
    (row(h=-4), "box size (column 6) must be > 0"),
    (row(frame="1e30"), "out of range"),
    (row(rest=["-1"] * 4 + ["0.5"] + ["0"] * 14), "gender (column 11) must be an integer code"),
    (row(rest=["-1"] * 4 + ["0"] * 14 + [""]), "accessories (column 25) is not a number"),
]


@pytest.mark.parametrize("bad, message", MALFORMED)
def test_each_malformation_names_file_and_line(tmp_path: Path, bad: str, message: str) -> None:
    path = write(tmp_path, row(frame=1) + "\n\n" + bad + "\n" + row(frame=9) + "\n")
    with pytest.raises(DatasetFormatError) as info:
        read_pdestre_annotation(path)
    assert info.value.path == str(path)
    assert info.value.line == 3
    assert message in str(info.value)
    assert str(info.value).startswith(f"{path}:3: ")


def test_duplicate_identity_in_a_frame(tmp_path: Path) -> None:
    path = write(tmp_path, "\n".join([row(frame=1, pid=4), row(frame=2, pid=4), row(frame=1, pid=4)]) + "\n")
    with pytest.raises(DatasetFormatError, match=r"identity 4 appears twice in frame 1 \(first on line 1\)") as info:
        read_pdestre_annotation(path)
    assert info.value.line == 3


def test_distractor_rows_are_dropped_even_if_repeated(tmp_path: Path) -> None:
    lines = [row(frame=1, pid=-1, w=0), row(frame=1, pid=-1), row(frame=1, pid=3), row(frame=2, pid=3)]
    gt = read_pdestre_annotation(write(tmp_path, "\n".join(lines)))
    assert gt.ids.tolist() == [3, 3] and gt.frames.tolist() == [1, 2]


def test_empty_and_blank_files_are_sequences_without_boxes(tmp_path: Path) -> None:
    assert len(read_pdestre_annotation(write(tmp_path, ""))) == 0
    gt = read_pdestre_annotation(write(tmp_path, "\n  \n\t\n"))
    assert len(gt) == 0 and set(gt.attributes) == set(ATTRIBUTE_NAMES)


def test_crlf_bom_trailing_blank_lines_and_extra_columns(tmp_path: Path) -> None:
    text = "\ufeff" + row(frame=1) + ",7,8\r\n" + row(frame=2) + "\r\n\r\n\n"
    gt = read_pdestre_annotation(write(tmp_path, text))
    assert gt.frames.tolist() == [1, 2]
    assert gt.visibility.tolist() == [1.0, 1.0] and gt.evaluated.all() and not gt.distractor.any()


def test_real_file_slots_6_to_9_read_as_not_given(tmp_path: Path) -> None:
    rest = ["-1", "-1", "-1", "-1"] + ["1"] * 15
    gt = read_pdestre_annotation(write(tmp_path, row(rest=rest)))
    assert gt.visibility[0] == 1.0 and gt.evaluated[0] and not gt.distractor[0]
    rest = ["0.25", "2", "-1", "-1"] + ["1"] * 15
    gt = read_pdestre_annotation(write(tmp_path, row(rest=rest)))
    assert gt.visibility[0] == 0.25 and not gt.evaluated[0] and gt.distractor[0]


def test_undecodable_and_missing_files(tmp_path: Path) -> None:
    path = tmp_path / "bin.txt"
    path.write_bytes(row().encode() + b"\n\xff\xfe,1\n")
    with pytest.raises(DatasetFormatError, match="not UTF-8") as info:
        read_pdestre_annotation(path)
    assert info.value.line == 2
    with pytest.raises(DatasetFormatError, match="cannot read"):
        read_pdestre_annotation(tmp_path / "missing.txt")


line_text = st.text(alphabet=st.sampled_from(list("0123456789,.-+eE xa_\t")), max_size=80)


@HYPO
@given(lines=st.lists(line_text, min_size=1, max_size=6))
def test_property_any_text_loads_or_raises_dataset_format_error(tmp_path: Path, lines: list[str]) -> None:
    path = write(tmp_path, "\n".join(lines))
    try:
        gt = read_pdestre_annotation(path)
    except DatasetFormatError as exc:
        assert exc.path == str(path)
        assert exc.line is not None and 1 <= exc.line <= len(lines)
        assert lines[exc.line - 1].strip()  # never blames a blank line
    else:
        assert len(gt) <= len(lines)


corruptions = st.sampled_from([
    lambda r: ",".join(r.split(",")[:24]),  # too few columns
    lambda r: r.replace(",", ",x", 1),  # a non-number
    lambda r: "0" + r[r.index(","):],  # frame 0
    lambda r: "2.5" + r[r.index(","):],  # non-integer frame
    lambda r: ",".join(r.split(",")[:4] + ["-1"] + r.split(",")[5:]),  # negative size
    lambda r: ",".join(r.split(",")[:1] + ["-7"] + r.split(",")[2:]),  # identity below -1
])


@HYPO
@given(n=st.integers(1, 8), where=st.integers(0, 7), corrupt=corruptions)
def test_property_a_corrupted_line_is_reported_exactly(tmp_path: Path, n: int, where: int, corrupt) -> None:
    lines = [row(frame=k + 1, pid=1, x=k, w=3 + k) for k in range(n)]
    k = where % n
    lines[k] = corrupt(lines[k])
    path = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(DatasetFormatError) as info:
        read_pdestre_annotation(path)
    assert info.value.path == str(path) and info.value.line == k + 1


def test_writer_refuses_what_the_reader_would_reject(tmp_path: Path) -> None:
    ok = dict(frames=[1], ids=[1], boxes=[[0, 0, 1, 1]])
    for bad, msg in (
        (dict(ok, boxes=[[0, 0, 0, 1]]), "width and height"), (dict(ok, frames=[0]), "frames"),
        (dict(ok, ids=[-3]), "identities"), (dict(ok, boxes=[[np.nan, 0, 1, 1]]), "finite"),
        (dict(frames=[1, 1], ids=[2, 2], boxes=[[0, 0, 1, 1]] * 2), "twice"),
    ):
        with pytest.raises(ValueError, match=msg):
            write_pdestre_annotation(tmp_path / "w.txt", GroundTruth(**bad))
    with pytest.raises(ValueError, match="without a P-DESTRE column"):
        write_pdestre_annotation(tmp_path / "w.txt", GroundTruth(**ok, attributes={"shoe_size": [42]}))
    assert not (tmp_path / "w.txt").exists()


def test_attribute_columns_and_codes(tmp_path: Path) -> None:
    rest = ["-1"] * 4 + [str(c) for c in range(10, 25)]
    gt = read_pdestre_annotation(write(tmp_path, row(rest=rest)))
    assert gt.attributes["gender"][0] == 10 and gt.attributes["attr_11"][0] == 11
    assert gt.attributes["hairstyle"][0] == 16 and gt.attributes["accessories"][0] == 24
    assert decode_attribute("gender", 1) == "female" and decode_attribute("hairstyle", 4) == "horse tail"
    assert decode_attribute("upper_body", 12) == "unknown" and decode_attribute("upper_body", 3) == "3"
    assert ATTRIBUTE_CODES["head_accessories"][3] == "cannot see"


# ----------------------------------------------------------------------------------------------- folders


def make_root(tmp_path: Path, names=("08-11-2019-1-1", "13-11-2019-4-2")) -> Path:
    root = tmp_path / "P-DESTRE"
    (root / "annotation").mkdir(parents=True)
    for k, name in enumerate(names):
        lines = [row(frame=f, pid=p, rest=["-1"] * 4 + [str(p % 2)] + ["3"] * 14) for f in range(1, 4) for p in (1, 2 + k)]
        (root / "annotation" / f"{name}.txt").write_text("\n".join(lines) + "\n")
    return root


def test_load_without_videos(tmp_path: Path) -> None:
    ds = load_pdestre(make_root(tmp_path))
    assert ds.kind == "pdestre" and ds.names() == ["08-11-2019-1-1", "13-11-2019-4-2"]
    seq = ds["08-11-2019-1-1"]
    assert seq.frames is None and (seq.info.width, seq.info.height, seq.info.fps, seq.info.length) == (0, 0, 30.0, 3)
    assert seq.meta["day"] == "08-11-2019" and seq.meta["video"] is None
    ident = ds.identities()
    assert ident[1].days == ("08-11-2019", "13-11-2019")  # identity 1 is in both videos
    assert ident[1].attributes["gender"] == 1 and ident[1].attributes["clothing@13-11-2019"]["upper_body"] == 3
    assert "official_splits" not in ds.meta


def test_bad_roots(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist"):
        load_pdestre(tmp_path / "nowhere")
    with pytest.raises(DatasetFormatError, match="no 'annotation' folder") as info:
        load_pdestre(tmp_path)
    assert info.value.path == str(tmp_path)
    (tmp_path / "annotation").mkdir()
    with pytest.raises(DatasetFormatError, match="no <seq>.txt files") as info:
        load_pdestre(tmp_path)
    assert info.value.path == str(tmp_path / "annotation")


def test_bad_annotation_raises_or_is_skipped(tmp_path: Path) -> None:
    root = make_root(tmp_path)
    (root / "annotation" / "22-10-2019-1-2.txt").write_text(row() + "\n1,2,3\n")
    with pytest.raises(DatasetFormatError, match=r"22-10-2019-1-2.txt:2:"):
        load_pdestre(root)
    ds = load_pdestre(root, skip_bad=True)
    assert "22-10-2019-1-2" in ds.skipped and "at least 25" in ds.skipped["22-10-2019-1-2"]
    assert len(ds) == 2


def test_unreadable_video_raises_or_is_skipped(tmp_path: Path) -> None:
    root = make_root(tmp_path)
    (root / "videos").mkdir()
    (root / "videos" / "13-11-2019-4-2.MP4").write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(DatasetFormatError) as info:
        load_pdestre(root)
    assert "13-11-2019-4-2.MP4" in str(info.value)
    ds = load_pdestre(root, skip_bad=True)
    assert list(ds.skipped) == ["13-11-2019-4-2"] and ds.names() == ["08-11-2019-1-1"]


def _write_video(path: Path, n: int, size: tuple[int, int]) -> bool:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, size)
    if not writer.isOpened():
        return False
    for k in range(n):
        writer.write(np.full((size[1], size[0], 3), 20 * k, np.uint8))
    writer.release()
    return path.exists() and path.stat().st_size > 0


def test_video_gives_size_and_frames_and_wh_check(tmp_path: Path) -> None:
    root = tmp_path / "root"
    (root / "annotation").mkdir(parents=True)
    (root / "videos").mkdir()
    # Size columns "30,8" at x=50 in a 64x48 frame: as (w, h) the boxes overrun the right edge, as (h, w)
    # they fit, so the loader should suggest wh_order="hw".
    lines = [row(frame=f, pid=1, x=50, y=10, w=30, h=8) for f in (1, 2)]
    (root / "annotation" / "01-01-2020-1-1.txt").write_text("\n".join(lines))
    if not _write_video(root / "videos" / "01-01-2020-1-1.mp4", 3, (64, 48)):
        pytest.skip("this OpenCV build cannot write mp4v video")
    ds = load_pdestre(root)
    seq = ds["01-01-2020-1-1"]
    assert (seq.info.width, seq.info.height, seq.info.length) == (64, 48, 3)
    assert seq.frame(1).shape == (48, 64, 3)
    assert any("likely in the other order" in w and "wh_order='hw'" in w for w in seq.meta["warnings"])
    fixed = load_pdestre(root, wh_order="hw")["01-01-2020-1-1"]
    assert fixed.meta["warnings"] == []


def test_check_wh_order_without_a_video() -> None:
    gt = GroundTruth(frames=[1] * 20, ids=range(20), boxes=[[5, 100, 20, 50]] * 20)
    seq = Sequence(SequenceInfo("s", 30, 1920, 1080, 1), gt=gt)
    assert check_wh_order(seq) == ""
    swapped = Sequence(SequenceInfo("s", 30, 1920, 120, 1), gt=gt, meta={"wh_order": "wh"})
    assert "wh_order='hw'" in check_wh_order(swapped)
    unknown = Sequence(SequenceInfo("s", 30, 0, 0, 1), gt=gt)
    assert check_wh_order(unknown) == ""


def test_official_splits(tmp_path: Path) -> None:
    root = make_root(tmp_path)
    for k in (0, 1):
        (root / f"Train_{k}.txt").write_text("08-11-2019-1-1.MP4\n\n")
        (root / f"val_{k}.txt").write_text("videos/13-11-2019-4-2.txt\n")
        (root / f"Test_{k}.txt").write_text(" 13-11-2019-4-2 \n")
    ds = load_pdestre(root)
    assert ds.meta["official_splits"] == {
        k: {"learning": ["08-11-2019-1-1"], "validation": ["13-11-2019-4-2"], "test": ["13-11-2019-4-2"]} for k in (0, 1)
    }
    (root / "splits").mkdir()  # splits/ wins over the root
    for name in ("train_0.txt", "VAL_0.txt", "test_0.txt"):
        (root / "splits" / name).write_text("x\n")
    assert read_official_splits(root) == {0: {"learning": ["x"], "validation": ["x"], "test": ["x"]}}
    (root / "splits" / "VAL_0.txt").unlink()
    with pytest.raises(DatasetFormatError, match="fold 0 has no val_0.txt"):
        load_pdestre(root)


def test_parse_day() -> None:
    assert parse_day("08-11-2019-1-1") == "08-11-2019"
    assert parse_day("13-11-2019-4-12") == "13-11-2019"
    assert parse_day("my-video") is None
