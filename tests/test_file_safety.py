"""Security of files (issue #9): loading a checkpoint never runs code, what the commands write is data, and
names read from annotation or config files cannot make a command write outside its output folder."""
from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch

from mot_bench.cli import main
from mot_bench.reid.checkpoint import load_model
from mot_bench.training.checkpoint import CheckpointError
from paths import REPO

ROOT = REPO
COMMITTED = ROOT / "mot_bench" / "models" / "vmf" / "fold0"


class WritesMarker:
    """A pickle payload: unpickling it calls ``open(marker, "w")``, creating the marker file."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _checkpoint_with(tmp_path: Path, weights: bytes) -> Path:
    if not (COMMITTED / "model.pt").is_file():
        pytest.skip("committed vMF checkpoint not available")
    folder = tmp_path / "ckpt"
    folder.mkdir()
    (folder / "config.json").write_text((COMMITTED / "config.json").read_text())
    (folder / "model.pt").write_bytes(weights)
    return folder


@pytest.mark.parametrize("container", ["raw-pickle", "torch-save"])
def test_malicious_checkpoint_is_refused_and_runs_nothing(tmp_path: Path, container: str) -> None:
    marker = tmp_path / "pwned"
    payload = {"encoder.weight": WritesMarker(marker)}
    if container == "raw-pickle":
        weights = pickle.dumps(payload)
        pickle.loads(weights)  # the payload is live: plain unpickling does create the marker...
    else:
        path = tmp_path / "evil.pt"
        torch.save(payload, path)
        weights = path.read_bytes()
        torch.load(path, weights_only=False)  # ...and so does torch.load without weights_only
    assert marker.exists()
    marker.unlink()
    folder = _checkpoint_with(tmp_path, weights)
    with pytest.raises(CheckpointError, match="unreadable torch file") as err:
        load_model(folder)
    assert str(folder / "model.pt") in str(err.value) and "\n" not in str(err.value)
    assert not marker.exists()  # ...but load_model (weights_only=True) never executed it


# --- what commands write is data ----------------------------------------------------------------------------

PICKLE_MAGIC = (b"\x80\x02", b"\x80\x03", b"\x80\x04", b"\x80\x05")


def check_data_file(path: Path) -> str:
    """Open ``path`` as the data format its extension says; return that format (fails on anything else)."""
    raw = path.read_bytes()
    assert not raw.startswith(PICKLE_MAGIC), f"{path} is a pickle"
    suffix = path.suffix.lower()
    if suffix == ".json":
        json.loads(raw.decode("utf-8"))
        return "json"
    if suffix in (".txt", ".md", ".html", ".csv"):
        raw.decode("utf-8")
        return "text"
    if suffix == ".png":
        assert raw.startswith(b"\x89PNG\r\n\x1a\n"), path
        return "png"
    if suffix == ".gif":
        assert raw[:6] in (b"GIF87a", b"GIF89a"), path
        return "gif"
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            for key in data.files:
                assert data[key].dtype != object, f"{path}:{key} is an object array"
        return "npz"
    raise AssertionError(f"{path}: a command wrote a file of unexpected type")


def scan(folder: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            kind = check_data_file(path)
            counts[kind] = counts.get(kind, 0) + 1
    return counts


def test_run_report_data_and_leaderboard_write_only_data(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    run = tmp_path / "run"
    assert main(["run", "--tracker", "iou", "--dataset", "synthetic:tiny", "--output", str(run), "--json"]) == 0
    assert main(["report", str(run), "--format", "md", "--no-gif", "--out", str(tmp_path / "report")]) == 0
    assert main(["data", "--dataset", "synthetic:tiny", "--export-patches", str(tmp_path / "patches"),
                 "--every", "30", "--max-per-identity", "1"]) == 0
    board = tmp_path / "board"
    board.mkdir()
    (board / "methods.json").write_text(json.dumps({"benchmark": "synthetic:tiny", "tasks": {"tracking": [
        {"method": "IOU", "tracker": "iou", "detector": "oracle", "folds": 0, "check_folds": [0]}]}}))
    assert main(["leaderboard", "--update", "--leaderboard", str(board), "--readme", str(tmp_path / "none.md")]) == 0
    capsys.readouterr()
    found = {name: scan(tmp_path / name) for name in ("run", "report", "patches", "board")}
    assert found["run"]["json"] >= 3 and found["run"]["text"] >= 1
    assert found["report"].get("png", 0) >= 1 and found["patches"]["png"] >= 1
    assert found["board"]["json"] == 2 and found["board"]["text"] == 1  # methods + rows, rendered table


def test_committed_weights_load_weights_only() -> None:
    """Every .pt the package ships loads with ``weights_only=True``; each model.pt is a plain state dict."""
    files = sorted((ROOT / "mot_bench" / "models").rglob("*.pt"))
    if not files:
        pytest.skip("no committed weights")
    for path in files:
        state = torch.load(path, map_location="cpu", weights_only=True)  # raises on anything but plain data
        assert isinstance(state, dict), path
        if path.name == "model.pt":
            assert all(isinstance(v, torch.Tensor) for v in state.values()), path


# --- names from files cannot escape the output folder ----------------------------------------------------------

def _mot_split(root: Path, names: list[str], seqinfo_name: str | None = None) -> Path:
    for folder in names:
        seq = root / folder
        (seq / "gt").mkdir(parents=True)
        (seq / "det").mkdir()
        name = seqinfo_name if seqinfo_name is not None else folder
        (seq / "seqinfo.ini").write_text(
            f"[Sequence]\nname={name}\nframeRate=10\nseqLength=2\nimWidth=64\nimHeight=48\n")
        (seq / "gt" / "gt.txt").write_text("1,1,1,1,10,10,1,1,1\n2,1,2,1,10,10,1,1,1\n")
        (seq / "det" / "det.txt").write_text("1,-1,1,1,10,10,0.9\n2,-1,2,1,10,10,0.9\n")
    return root


@pytest.mark.parametrize("name", ["../../evil", "sub/evil", "..", "/tmp/evil", "a\\..\\evil"])
def test_seqinfo_name_with_a_path_is_refused(tmp_path: Path, capsys, name: str) -> None:
    root = _mot_split(tmp_path / "mot", ["S1"], seqinfo_name=name)
    out = tmp_path / "deep" / "er" / "out"
    assert main(["run", "--tracker", "iou", "--dataset", f"mot:{root}", "--output", str(out)]) == 2
    assert "[Sequence] name must be a plain file name" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.rglob("*evil*")) == []


def test_odd_but_plain_names_stay_inside_the_output(tmp_path: Path, capsys) -> None:
    names = ["..x", "a b", "-rf", ".hidden"]
    root = _mot_split(tmp_path / "mot", names)
    out = tmp_path / "out"
    assert main(["run", "--tracker", "iou", "--dataset", f"mot:{root}", "--output", str(out), "--json"]) == 0
    capsys.readouterr()
    outside = {p for p in tmp_path.rglob("*") if p.is_file()} - {p for p in out.rglob("*")} - set(root.rglob("*"))
    assert outside == set()
    assert sorted(p.stem for p in out.glob("*.txt")) == sorted(names)


def test_run_never_writes_outside_output_whatever_the_loader_names(tmp_path: Path, capsys, monkeypatch) -> None:
    from mot_bench.data import specs
    from mot_bench.data.mot import load_mot

    root = _mot_split(tmp_path / "mot", ["S1"])
    dataset = load_mot(root)
    seq = dataset.sequences.pop("S1")
    import dataclasses

    seq.info = dataclasses.replace(seq.info, name="../escaped")
    dataset.sequences["../escaped"] = seq
    monkeypatch.setattr(specs, "load_dataset", lambda *a, **k: dataset)
    out = tmp_path / "a" / "out"
    assert main(["run", "--tracker", "iou", "--dataset", f"mot:{root}", "--output", str(out), "--json"]) == 2
    assert "'../escaped' cannot be a file name" in capsys.readouterr().err
    assert not (tmp_path / "a" / "escaped.txt").exists()  # result_path: out / "../escaped.txt"
    assert not (out / "escaped.json").exists()  # cell_path: out / "cells" / "../escaped.json"


def test_leaderboard_files_stay_inside_the_board(tmp_path: Path) -> None:
    from mot_bench.leaderboard import board_file

    board = tmp_path / "b" / "board"
    path = board_file(board, "mot:../../../elsewhere", "pdestre-v1", "tracking")
    assert path.resolve().is_relative_to(board.resolve())
