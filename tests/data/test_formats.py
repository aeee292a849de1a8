"""A dataset format is one registry entry (mot_bench.data.formats): a toy format registered from this test module runs
through ``run``, ``eval`` and ``splits`` without a change to any library file, and every bundled format's traits
are what the commands used to infer from the kind's name."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mot_bench.cli import main
from mot_bench.data.formats import DatasetFormat, DatasetTraits, dataset_traits, formats, register_format
from mot_bench.data.sequence import Dataset, GroundTruth, Sequence, SequenceInfo
from mot_bench.errors import DatasetFormatError


def read_toy_gt(path: str | Path) -> GroundTruth:
    """``frame id x y w h`` per line, spaces between: the toy format's annotation file."""
    rows = np.loadtxt(path, ndmin=2)
    if rows.shape[1] != 6:
        raise DatasetFormatError("expected 6 columns (frame id x y w h)", path)
    return GroundTruth(rows[:, 0].astype(int), rows[:, 1].astype(int), rows[:, 2:6])


def load_toy(root: Path) -> Dataset:
    """A folder of ``<seq>.toy`` annotation files, 100x80 frames, the length being the last annotated frame."""
    sequences = {}
    for path in sorted(Path(root).glob("*.toy")):
        gt = read_toy_gt(path)
        info = SequenceInfo(path.stem, 10.0, 100, 80, int(gt.frames.max()), "toy")
        sequences[path.stem] = Sequence(info, gt=gt, sources={"gt": str(path)})
    if not sequences:
        raise DatasetFormatError("no <seq>.toy files", root)
    return Dataset(spec=f"toy:{root}", kind="toy", sequences=sequences, root=str(root))


TOY = DatasetFormat("toy", "toy:PATH", f"{__name__}:load_toy", DatasetTraits(),
                    read_gt=f"{__name__}:read_toy_gt", read_results="mot_bench.data.mot:read_mot_results")


@pytest.fixture
def toy_folder(tmp_path):
    register_format(TOY)
    root = tmp_path / "toy"
    root.mkdir()
    for name, dx in (("A", 2.0), ("B", 3.0)):
        rows = [(t, p, 5 + 30 * p + dx * t, 10 + 5 * p, 12, 30) for t in range(1, 13) for p in (1, 2)]
        (root / f"{name}.toy").write_text("\n".join(" ".join(str(v) for v in r) for r in rows) + "\n")
    return root


def test_a_registered_format_runs_evaluates_and_splits(toy_folder, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--tracker", "sort", "--dataset", f"toy:{toy_folder}", "--detector", "oracle",
                 "--detector-param", "miss_rate=0", "-o", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    combined = json.loads(captured.out)
    assert combined["scored"] and combined["MOTA"] > 0.5 and "has no protocol folds" in captured.err  # its traits
    assert sorted(p.name for p in out.glob("*.txt")) == ["A.txt", "B.txt"]
    assert main(["eval", "--format", "toy", "--gt", str(toy_folder / "A.toy"), "--results", str(out / "A.txt"),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["MOTA"] == pytest.approx(
        json.loads((out / "metrics.json").read_text())["sequences"]["A"]["MOTA"])
    assert main(["splits", "--dataset", f"toy:{toy_folder}", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["sequences"] == ["A", "B"]
    assert main(["run", "--tracker", "sort", "--dataset", f"toy:{toy_folder}", "--fold", "0", "-o", str(tmp_path / "x")]) == 2
    assert "toy" in capsys.readouterr().err  # refused by its traits (no folds), naming it


def test_bundled_formats_have_the_traits_the_commands_rely_on():
    traits = {kind: f.traits for kind, f in formats().items()}
    assert traits["synthetic"].protocol_folds and traits["pdestre"].protocol_folds
    assert not any(traits[k].protocol_folds for k in ("mot", "visdrone", "video"))
    assert traits["synthetic"].identities_global and traits["pdestre"].identities_global
    assert not any(traits[k].identities_global for k in ("mot", "visdrone", "video"))
    assert traits["mot"].detection_files and not traits["video"].ground_truth
    plain = Dataset("x", "unheard-of", {})  # a kind nobody registered: the conservative defaults
    assert dataset_traits(plain) == DatasetTraits() and not DatasetTraits().identities_global
