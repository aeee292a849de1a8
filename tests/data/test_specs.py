"""Dataset specs: parsing, dispatch to the real loaders, option pass-through, describe_dataset."""
from __future__ import annotations

import importlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from mot_bench.data.patches import extract_patches
from mot_bench.data.specs import DEFAULT_DATASET, dataset_totals, describe_dataset, load_dataset, parse_spec
from mot_bench.errors import ConfigError, DatasetFormatError
from paths import SHARED_DATA

SHARED = SHARED_DATA
MOT15 = SHARED / "mot15"


def _has_synthetic() -> bool:
    try:
        return hasattr(importlib.import_module("mot_bench.data.synthetic"), "load_synthetic")
    except ImportError:
        return False


def test_parse_spec() -> None:
    assert DEFAULT_DATASET == "synthetic"
    assert parse_spec("synthetic") == ("synthetic", "default")
    assert parse_spec("synthetic:tiny") == ("synthetic", "tiny")
    assert parse_spec("mot:/a/b:c") == ("mot", "/a/b:c")  # only the first colon separates
    assert parse_spec(" VisDrone:x ") == ("visdrone", "x")


@pytest.mark.parametrize("spec, problem", [
    ("kitti:/data", "unknown dataset kind 'kitti'"),
    ("/data/videos", "unknown dataset kind '/data/videos'"),
    ("", "empty dataset spec"),
    ("mot:", "needs a path"),
    ("video", "needs a path"),
    ("synthetic:huge", "unknown synthetic variant 'huge'"),
])
def test_bad_specs_list_the_valid_ones(spec: str, problem: str) -> None:
    with pytest.raises(ConfigError, match=problem) as err:
        load_dataset(spec)
    message = str(err.value)
    assert "\n" not in message
    if "variant" not in problem:
        assert "pdestre:PATH" in message and "synthetic:tiny" in message


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist") as err:
        load_dataset(f"visdrone:{tmp_path / 'nope'}")
    assert err.value.path == str(tmp_path / "nope")


def _video(tmp_path: Path) -> Path:
    path = tmp_path / "walk.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (32, 24))
    for k in range(6):
        writer.write(np.full((24, 32, 3), 20 * k, np.uint8))
    writer.release()
    return path


def test_video_spec_and_describe(tmp_path: Path) -> None:
    ds = load_dataset(f"video:{_video(tmp_path)}")
    assert ds.kind == "video" and ds.names() == ["walk"]
    rows = describe_dataset(ds)
    assert rows == [{"name": "walk", "frames": 6, "width": 32, "height": 24, "fps": 25.0, "day": "walk",
                     "gt_boxes": None, "identities": None, "has_frames": True, "has_detections": False,
                     "detections": None}]
    totals = dataset_totals(ds, rows)
    assert totals["sequences"] == 1 and totals["frames"] == 6 and totals["gt_boxes"] == 0


def test_unknown_option_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"option\(s\) wh_order not accepted by dataset kind 'video' \(accepted: fps, count\)"):
        load_dataset(f"video:{_video(tmp_path)}", wh_order="hw")
    assert load_dataset(f"video:{_video(tmp_path)}", fps=5)["walk"].info.fps == 5.0


def _pdestre_root(tmp_path: Path) -> Path:
    root = tmp_path / "P-DESTRE"
    (root / "annotation").mkdir(parents=True)
    for name, pid in (("08-11-2019-1-1", 3), ("10-11-2019-2-1", 3)):
        rows = [",".join([str(f), str(pid), "10", "20", "30", "60"] + ["-1"] * 19) for f in (1, 2, 3)]
        (root / "annotation" / f"{name}.txt").write_text("\n".join(rows) + "\n")
    return root


def test_pdestre_spec_passes_options(tmp_path: Path) -> None:
    root = _pdestre_root(tmp_path)
    ds = load_dataset(f"pdestre:{root}")
    assert ds.kind == "pdestre" and len(ds) == 2
    assert ds["08-11-2019-1-1"].gt.boxes[0].tolist() == [10, 20, 30, 60]
    swapped = load_dataset(f"pdestre:{root}", wh_order="hw")
    assert swapped["08-11-2019-1-1"].gt.boxes[0].tolist() == [10, 20, 60, 30]
    rows = describe_dataset(ds)
    assert [r["day"] for r in rows] == ["08-11-2019", "10-11-2019"]
    assert [r["has_frames"] for r in rows] == [False, False]
    assert dataset_totals(ds)["identities"] == 1  # P-DESTRE ids are global: one person on two days


def test_visdrone_spec(tmp_path: Path) -> None:
    seq = tmp_path / "vd" / "sequences" / "uav1"
    seq.mkdir(parents=True)
    for k in (1, 2):
        cv2.imwrite(str(seq / f"{k:07d}.jpg"), np.zeros((40, 60, 3), np.uint8))
    (tmp_path / "vd" / "annotations").mkdir()
    (tmp_path / "vd" / "annotations" / "uav1.txt").write_text("1,1,1,1,5,9,1,1,0,0\n2,1,2,1,5,9,1,1,0,0\n")
    ds = load_dataset(f"visdrone:{tmp_path / 'vd'}", skip_bad=True)
    assert ds.kind == "visdrone" and describe_dataset(ds)[0]["gt_boxes"] == 2


@pytest.mark.skipif(not MOT15.is_dir(), reason="shared MOT15 data not available")
def test_real_mot15() -> None:
    ds = load_dataset(f"mot:{MOT15}")
    rows = {r["name"]: r for r in describe_dataset(ds)}
    assert set(rows) == {"PETS09-S2L1", "TUD-Campus", "TUD-Stadtmitte"}
    assert rows["PETS09-S2L1"]["has_frames"] and not rows["TUD-Campus"]["has_frames"]
    assert (rows["PETS09-S2L1"]["frames"], rows["PETS09-S2L1"]["width"]) == (795, 768)
    assert rows["TUD-Campus"]["has_detections"]
    totals = dataset_totals(ds)
    assert totals["identities"] == sum(r["identities"] for r in rows.values())  # per-sequence ids: no merging
    patches = extract_patches(ds, every=100, max_per_identity_per_sequence=2)
    assert len(patches) > 10 and set(patches.sequence.tolist()) == {"PETS09-S2L1"}
    assert patches.patches.shape[1:] == (64, 48, 3) and patches.patches.std() > 10  # real image content


@pytest.mark.skipif(not _has_synthetic(), reason="synthetic loader not available yet")
def test_synthetic_tiny_spec(tmp_path: Path) -> None:
    ds = load_dataset("synthetic:tiny", cache_dir=tmp_path)
    assert ds.kind == "synthetic" and len(ds) >= 1
    rows = describe_dataset(ds)
    assert all(r["gt_boxes"] and r["gt_boxes"] > 0 for r in rows)
    with pytest.raises(ConfigError, match="not accepted by dataset kind 'synthetic'"):
        load_dataset("synthetic:tiny", wh_order="hw")
