"""``mot-bench data`` and ``mot-bench splits`` end to end on real loaders."""
from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from mot_bench.cli import _Parser, main
from mot_bench.cli import data_cmd, splits_cmd
from mot_bench.data.patches import load_patch_folder
from paths import SHARED_DATA

SHARED = SHARED_DATA
MOT15 = SHARED / "mot15"


def _run(argv: list[str]) -> int:
    """Only this file's two commands, parsed as the real CLI parses them."""
    parser = _Parser(prog="mot-bench")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    data_cmd.register(sub)
    splits_cmd.register(sub)
    args: argparse.Namespace = parser.parse_args(argv)
    return int(args.func(args))


def _visdrone(tmp_path: Path, n_seqs: int = 3) -> Path:
    root = tmp_path / "vd"
    (root / "annotations").mkdir(parents=True)
    for s in range(n_seqs):
        seq = root / "sequences" / f"uav{s:07d}_v"
        seq.mkdir(parents=True)
        for k in (1, 2, 3):
            img = np.zeros((90, 120, 3), np.uint8)
            img[:, :, 2] = 40 * k
            cv2.imwrite(str(seq / f"{k:07d}.jpg"), img)
        rows = [f"{k},{pid},{10 * pid},5,20,40,1,1,0,0" for k in (1, 2, 3) for pid in (1, 2)]
        (root / "annotations" / f"uav{s:07d}_v.txt").write_text("\n".join(rows) + "\n")
    return root


def _pdestre(tmp_path: Path) -> Path:
    """Annotation-only P-DESTRE folder: 8 identities over 4 days, each seen on 1..4 days."""
    root = tmp_path / "pd"
    (root / "annotation").mkdir(parents=True)
    days = ["08-11-2019", "10-11-2019", "13-11-2019", "18-07-2019"]
    for d, day in enumerate(days):
        for j in (1, 2):
            rows = []
            for pid in range(1, 9):
                if d < 1 + pid % 4 and pid % 2 == j - 1:
                    rows += [",".join([str(f), str(pid), "10", "20", "30", "60"] + ["-1"] * 19) for f in (1, 2, 3)]
            (root / "annotation" / f"{day}-{j}-1.txt").write_text("\n".join(rows) + "\n")
    return root


def test_data_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["data", "--dataset", f"visdrone:{_visdrone(tmp_path)}"]) == 0
    out = capsys.readouterr().out
    assert "3 sequences" in out and "uav0000001_v" in out and "120x90" in out
    total = [line for line in out.splitlines() if line.startswith("total")][0].split()
    assert total[1:4] == ["9", "18", "6"]  # frames, GT boxes, identities (per-sequence ids add up)


def test_data_json_and_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "patches"
    code = _run(["data", "--dataset", f"visdrone:{_visdrone(tmp_path)}", "--json",
                 "--export-patches", str(out_dir), "--every", "2"])
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kind"] == "visdrone" and report["totals"]["gt_boxes"] == 18
    assert [s["frames"] for s in report["sequences"]] == [3, 3, 3]
    assert report["patches"] == {"dir": str(out_dir), "count": 12, "identities": 6}  # frames 1 and 3
    loaded = load_patch_folder(out_dir)
    assert len(loaded) == 12 and sorted(set(loaded.cams.tolist())) == [0, 1, 2]
    assert all(p.name.endswith(".png") and "_c" in p.name for p in out_dir.iterdir())


def test_data_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "--dataset", "nonsense:/x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown dataset kind 'nonsense'" in err and "video:PATH" in err
    video = tmp_path / "v.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (32, 24))
    writer.write(np.zeros((24, 32, 3), np.uint8))
    writer.release()
    assert main(["data", "--dataset", f"video:{video}", "--export-patches", str(tmp_path / "p")]) == 2
    assert "no annotated sequence with frames" in capsys.readouterr().err
    assert main(["data", "--dataset", f"mot:{tmp_path / 'missing'}"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_splits_tracking(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = f"pdestre:{_pdestre(tmp_path)}"
    assert _run(["splits", "--dataset", spec, "--fold", "3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    (fold,) = report["folds"]
    assert fold["fold"] == 3 and not fold["official"] and report["has_folds"] is True
    assert sorted(fold["learning"] + fold["validation"] + fold["test"]) == sorted(
        p.stem for p in (tmp_path / "pd" / "annotation").glob("*.txt"))
    assert _run(["splits", "--dataset", spec]) == 0
    out = capsys.readouterr().out
    assert out.count("fold ") == 10 and "learning (" in out


def test_splits_of_a_dataset_without_folds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """VisDrone has no protocol folds: splits says what run plays (every sequence), as run does (issue #17)."""
    spec = f"visdrone:{_visdrone(tmp_path, n_seqs=5)}"
    assert _run(["splits", "--dataset", spec, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["has_folds"] is False and report["folds"] == [] and len(report["sequences"]) == 5
    assert "all 5 sequences are played" in report["note"]
    assert main(["splits", "--dataset", spec, "--fold", "3"]) == 2
    assert "has no protocol folds" in capsys.readouterr().err


def test_splits_bad_fold_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = f"pdestre:{_pdestre(tmp_path)}"
    assert main(["splits", "--dataset", spec, "--fold", "12"]) == 2
    assert "valid folds are 0..9" in capsys.readouterr().err
    assert main(["splits", "--dataset", spec, "--fold", "x"]) == 2
    assert "or 'all'" in capsys.readouterr().err
    vd = f"visdrone:{_visdrone(tmp_path)}"
    assert main(["splits", "--dataset", vd, "--task", "reid"]) == 2  # per-sequence ids
    assert "ids are per sequence" in capsys.readouterr().err


def test_splits_reid_and_ood(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = f"pdestre:{_pdestre(tmp_path)}"
    assert _run(["splits", "--dataset", spec, "--task", "reid", "--fold", "0", "--json"]) == 0
    (fold,) = json.loads(capsys.readouterr().out)["folds"]
    units = [(u["identity"], u["day"]) for part in ("learning", "gallery", "query") for u in fold[part]]
    assert len(units) == len(set(units)) == sum(1 + pid % 4 for pid in range(1, 9))
    assert {u["identity"] for u in fold["query"]} <= {u["identity"] for u in fold["learning"]}
    assert _run(["splits", "--dataset", spec, "--task", "ood", "--fold", "all"]) == 0
    out = capsys.readouterr().out
    assert out.count("in-distribution") == 5 and "OOD identities:" in out
    assert _run(["splits", "--dataset", spec, "--task", "reid"]) == 0
    assert "rows learning" in capsys.readouterr().out


@pytest.mark.skipif(not MOT15.is_dir(), reason="shared MOT15 data not available")
def test_data_on_real_mot15(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["data", "--dataset", f"mot:{MOT15}", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    names = [s["name"] for s in report["sequences"]]
    assert names == ["PETS09-S2L1", "TUD-Campus", "TUD-Stadtmitte"]
    assert report["totals"]["with_frames"] == 1


def _has_synthetic() -> bool:
    try:
        return hasattr(importlib.import_module("mot_bench.data.synthetic"), "load_synthetic")
    except ImportError:
        return False


@pytest.mark.skipif(not _has_synthetic(), reason="synthetic loader not available yet")
def test_synthetic_tiny_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path / "cache"))
    assert _run(["data", "--dataset", "synthetic:tiny", "--json", "--export-patches", str(tmp_path / "p"),
                 "--max-per-identity", "2"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kind"] == "synthetic" and report["totals"]["gt_boxes"] > 0
    assert report["patches"]["count"] == len(load_patch_folder(tmp_path / "p"))
    assert _run(["splits", "--dataset", "synthetic:tiny", "--fold", "0", "--json"]) == 0
    (fold,) = json.loads(capsys.readouterr().out)["folds"]
    assert len(fold["learning"]) >= 1 and len(fold["test"]) >= 1
    assert _run(["splits", "--dataset", "synthetic:tiny", "--task", "ood", "--fold", "0"]) == 0
