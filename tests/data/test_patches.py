"""Re-ID patches: cropping, extraction from annotated sequences, Market-1501 folders, CUHK03-NP, npz cache."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from mot_bench.data.patches import (
    PATCH_SIZE,
    PatchSet,
    crop_patch,
    extract_patches,
    load_cuhk03_np,
    load_patch_folder,
    load_patchset_npz,
    save_patch_folder,
    save_patchset_npz,
)
from mot_bench.data.formats import traits_of
from mot_bench.data.sequence import Dataset, GroundTruth, Sequence, SequenceInfo
from mot_bench.data.video import ImageFolderFrames
from mot_bench.errors import ConfigError, DatasetFormatError

FW, FH = 160, 120


def _frame(k: int) -> np.ndarray:
    """An RGB frame whose pixels encode (frame, x, y), so every crop is identifiable."""
    yy, xx = np.mgrid[0:FH, 0:FW]
    return np.stack([np.full_like(xx, k * 10), xx, yy], axis=-1).astype(np.uint8)


class _Recording:
    """A real image-folder source that records which frames were decoded, in order."""

    def __init__(self, inner: ImageFolderFrames) -> None:
        self.inner, self.calls = inner, []

    def __len__(self) -> int:
        return len(self.inner)

    def __getitem__(self, k: int) -> np.ndarray:
        self.calls.append(int(k))
        return self.inner[k]


def _image_folder(folder: Path, n: int) -> ImageFolderFrames:
    folder.mkdir(parents=True)
    for k in range(1, n + 1):
        assert cv2.imwrite(str(folder / f"{k:06d}.png"), cv2.cvtColor(_frame(k), cv2.COLOR_RGB2BGR))
    return ImageFolderFrames(folder)


def _sequence(tmp_path: Path, name: str, day: str | None, n: int = 6, kind: str = "synthetic") -> Sequence:
    frames, ids, boxes, vis = [], [], [], []
    for k in range(1, n + 1):
        for pid, x in ((3, 10), (8, 90)):
            frames.append(k)
            ids.append(pid)
            boxes.append([x + k, 20, 24, 48])
            vis.append(0.2 if (pid == 8 and k == 3) else 1.0)
    frames += [2, 2]
    ids += [-1, 4]
    boxes += [[0, 0, 10, 10], [500, 500, 10, 10]]  # a distractor row and a box wholly outside the frame
    vis += [1.0, 1.0]
    gt = GroundTruth(frames=frames, ids=ids, boxes=boxes, visibility=vis)
    info = SequenceInfo(name=name, fps=30.0, width=FW, height=FH, length=n, dataset=kind)
    source = _Recording(_image_folder(tmp_path / name, n))
    return Sequence(info=info, frames=source, gt=gt, meta={"day": day} if day else {})


@pytest.fixture()
def dataset(tmp_path: Path) -> Dataset:
    seqs = [_sequence(tmp_path, "vid-b", "day2"), _sequence(tmp_path, "vid-a", "day1")]
    no_frames = Sequence(info=SequenceInfo("vid-c", 30.0, FW, FH, 6, "synthetic"), frames=None,
                         gt=GroundTruth(frames=[1], ids=[3], boxes=[[1, 1, 5, 5]]))
    seqs.append(no_frames)
    return Dataset(spec="test", kind="synthetic", sequences={s.name: s for s in seqs}, traits=traits_of("synthetic"))


# -- crop_patch --------------------------------------------------------------------------------------------------
def test_crop_exact_size_is_the_slice() -> None:
    frame = _frame(1)
    patch = crop_patch(frame, (30, 40, 48, 64))
    assert patch.shape == (64, 48, 3) and patch.dtype == np.uint8
    assert np.array_equal(patch, frame[40:104, 30:78])


def test_crop_resizes_and_rounds() -> None:
    frame = np.zeros((200, 200, 3), np.uint8)
    frame[10:138, 20:116] = (200, 100, 50)
    patch = crop_patch(frame, (20.2, 9.8, 95.7, 128.4))  # rounds to the 96x128 coloured block
    assert patch.shape == PATCH_SIZE + (3,)
    assert np.all(patch == (200, 100, 50))
    tiny = crop_patch(frame, (30, 30, 0.3, 0.3))  # sub-pixel box: at least one pixel, upscaled
    assert tiny.shape == (64, 48, 3) and np.all(tiny == (200, 100, 50))


def test_crop_outside_the_frame_replicates_the_border() -> None:
    frame = _frame(2)
    patch = crop_patch(frame, (-10, FH - 40, 48, 64))  # 10 px left of and 24 px below the frame
    inside = frame[FH - 40 :, 0:38]
    assert np.array_equal(patch[:40, 10:], inside)
    assert np.array_equal(patch[:40, :10], np.repeat(frame[FH - 40 :, :1], 10, axis=1))
    assert np.array_equal(patch[40:], np.repeat(patch[39:40], 24, axis=0))


@pytest.mark.parametrize("box, problem", [
    ((10, 10, 0, 20), "degenerate"), ((10, 10, 20, -1), "degenerate"), ((np.nan, 1, 5, 5), "degenerate"),
    ((FW + 5, 0, 20, 20), "outside"), ((-30, -30, 20, 20), "outside"),
])
def test_crop_bad_boxes(box: tuple, problem: str) -> None:
    with pytest.raises(DatasetFormatError, match=problem):
        crop_patch(_frame(1), box)


# -- extract_patches -------------------------------------------------------------------------------------------
def test_extract_every_frame(dataset: Dataset) -> None:
    ps = extract_patches(dataset)
    # 2 videos with frames x 6 frames x 2 people = 24; the -1 row and the off-frame box are dropped
    assert len(ps) == 24 and ps.patches.shape == (24, 64, 48, 3)
    assert sorted(set(ps.pids.tolist())) == [3, 8]
    assert ps.sequence.tolist()[:12] == ["vid-a"] * 12  # sorted sequence order
    assert set(zip(ps.sequence.tolist(), ps.cams.tolist(), ps.day.tolist())) == {
        ("vid-a", 0, "day1"), ("vid-b", 1, "day2")}
    i = int(np.flatnonzero((ps.sequence == "vid-b") & (ps.frame == 4) & (ps.pids == 8))[0])
    want = crop_patch(_frame(4), (94, 20, 24, 48))
    assert np.array_equal(ps.patches[i], want)


def test_extract_decodes_each_frame_once_in_order(dataset: Dataset) -> None:
    extract_patches(dataset, every=2)
    for name in ("vid-a", "vid-b"):
        assert dataset[name].frames.calls == [1, 3, 5]


def test_extract_filters_and_caps(dataset: Dataset) -> None:
    ps = extract_patches(dataset, every=2, min_visibility=0.5)
    assert sorted(set(ps.frame.tolist())) == [1, 3, 5]
    assert len(ps) == 2 * 3 * 2 - 2  # pid 8 at frame 3 is 20 % visible, in both videos
    capped = extract_patches(dataset, max_per_identity_per_sequence=2, sequences=["vid-b"])
    assert len(capped) == 4 and set(capped.cams.tolist()) == {1}  # camera stays the dataset index
    assert sorted(capped.frame[capped.pids == 3].tolist()) == [1, 4]  # evenly spaced over frames 1..6


def test_extract_is_deterministic(dataset: Dataset) -> None:
    assert extract_patches(dataset, every=3).equals(extract_patches(dataset, every=3))


def test_extract_renumbers_per_sequence_ids(tmp_path: Path) -> None:
    seqs = [_sequence(tmp_path, "MOT-02", None, n=2, kind="mot"), _sequence(tmp_path, "MOT-04", None, n=2, kind="mot")]
    ds = Dataset(spec="mot:x", kind="mot", sequences={s.name: s for s in seqs})
    ps = extract_patches(ds)
    assert sorted(set(ps.pids.tolist())) == [3, 8, 100003, 100008]
    assert set(ps.day.tolist()) == {"MOT-02", "MOT-04"}  # no meta["day"]: the sequence name


def test_extract_argument_errors(dataset: Dataset) -> None:
    with pytest.raises(ConfigError, match="every must be >= 1"):
        extract_patches(dataset, every=0)
    with pytest.raises(ConfigError, match="unknown sequence"):
        extract_patches(dataset, sequences=["nope"])


# -- folders -----------------------------------------------------------------------------------------------------
def _random_set(n: int = 7, seed: int = 0) -> PatchSet:
    rng = np.random.default_rng(seed)
    return PatchSet(rng.integers(0, 256, (n, 64, 48, 3), dtype=np.uint8), rng.integers(0, 300, n),
                    rng.integers(0, 15, n))


def test_patch_folder_round_trip(tmp_path: Path) -> None:
    ps = _random_set()
    paths = save_patch_folder(tmp_path / "out", ps)
    assert paths[0].name == f"{int(ps.pids[0]):04d}_c{int(ps.cams[0])}_000000.png"
    back = load_patch_folder(tmp_path / "out")
    order = np.argsort([p.name for p in paths])  # the loader reads files in name order
    assert np.array_equal(back.patches, ps.patches[order])  # PNG is lossless and colours stay RGB
    assert np.array_equal(back.pids, ps.pids[order]) and np.array_equal(back.cams, ps.cams[order])


def test_market_names_resize_and_junk(tmp_path: Path) -> None:
    folder = tmp_path / "market"
    folder.mkdir()
    img = np.zeros((128, 64, 3), np.uint8)
    img[..., 0] = 255  # BGR blue
    cv2.imwrite(str(folder / "0001_c1s1_001051_00.jpg"), img)
    cv2.imwrite(str(folder / "-1_c3s1_000001_00.jpg"), img)
    cv2.imwrite(str(folder / "0002_c6s2_000200_01.jpg"), img)
    ps = load_patch_folder(folder)
    assert ps.pids.tolist() == [1, 2] and ps.cams.tolist() == [1, 6]
    assert ps.patches.shape == (2, 64, 48, 3)
    assert ps.patches[0, ..., 2].min() > 240 and ps.patches[0, ..., 0].max() < 15  # RGB order


def test_patch_folder_errors(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist"):
        load_patch_folder(tmp_path / "none")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetFormatError, match="no images"):
        load_patch_folder(tmp_path / "empty")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "0001_c1_000000.png").write_bytes(b"not a png")
    with pytest.raises(DatasetFormatError, match="cannot read image") as err:
        load_patch_folder(bad)
    assert err.value.path.endswith("0001_c1_000000.png")
    named = tmp_path / "named"
    named.mkdir()
    cv2.imwrite(str(named / "person.png"), np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(DatasetFormatError, match="Market-1501 naming"):
        load_patch_folder(named)


def test_cuhk03_np_layout(tmp_path: Path) -> None:
    root = tmp_path / "cuhk03-np"
    img = np.full((160, 60, 3), 90, np.uint8)
    for part, names in {"bounding_box_train": ["0001_c1_1.png", "0001_c2_2.png"],
                        "bounding_box_test": ["0700_c1_1.png"], "query": ["0700_c2_1.png"]}.items():
        (root / "detected" / part).mkdir(parents=True)
        for name in names:
            cv2.imwrite(str(root / "detected" / part / name), img)
    sets = load_cuhk03_np(root)
    assert set(sets) == {"bounding_box_train", "bounding_box_test", "query"}
    assert sets["bounding_box_train"].cams.tolist() == [1, 2] and sets["query"].pids.tolist() == [700]
    assert load_cuhk03_np(root / "detected")["query"].cams.tolist() == [2]  # variant folder given directly
    with pytest.raises(DatasetFormatError, match="no CUHK03-NP 'labeled' folder"):
        load_cuhk03_np(root, variant="labeled")
    with pytest.raises(ConfigError, match="detected' or 'labeled"):
        load_cuhk03_np(root, variant="raw")


# -- npz -----------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("compress", [False, True])
def test_npz_round_trip(tmp_path: Path, dataset: Dataset, compress: bool) -> None:
    ps = extract_patches(dataset, every=2)
    save_patchset_npz(tmp_path / "p.npz", ps, compress=compress)
    back = load_patchset_npz(tmp_path / "p.npz")
    assert back.equals(ps) and back.sequence.tolist() == ps.sequence.tolist()
    bare = _random_set()
    save_patchset_npz(tmp_path / "bare.npz", bare)
    again = load_patchset_npz(tmp_path / "bare.npz")
    assert again.equals(bare) and again.day is None
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp files left


def test_npz_refuses_pickles_and_junk(tmp_path: Path) -> None:
    ps = _random_set(3)
    evil = tmp_path / "evil.npz"
    np.savez(evil, format=np.array(1), patches=ps.patches, pids=ps.pids, cams=ps.cams,
             sequence=np.array([{"x": 1}, None, 3], dtype=object))
    with pytest.raises(DatasetFormatError, match="cannot read patch cache"):
        load_patchset_npz(evil)
    other = tmp_path / "other.npz"
    np.savez(other, patches=ps.patches)
    with pytest.raises(DatasetFormatError, match="'format' is missing"):
        load_patchset_npz(other)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(DatasetFormatError, match="cannot read patch cache"):
        load_patchset_npz(junk)
    with pytest.raises(DatasetFormatError, match="does not exist"):
        load_patchset_npz(tmp_path / "none.npz")
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, format=np.array(1), patches=ps.patches, pids=ps.pids[:2], cams=ps.cams)
    with pytest.raises(DatasetFormatError, match="inconsistent patch cache: pids has 2 values for 3 patches"):
        load_patchset_npz(wrong)


def test_patchset_select_and_concat() -> None:
    a, b = _random_set(3, 1), _random_set(2, 2)
    both = PatchSet.concat([a, b])
    assert len(both) == 5 and both.select(np.arange(3, 5)).equals(b)
    assert both.select(both.pids == a.pids[0]).pids.tolist() == [p for p in both.pids.tolist() if p == a.pids[0]]
    with pytest.raises(ValueError, match="pids has 2 values for 3 patches"):
        PatchSet(a.patches, a.pids[:2], a.cams)
