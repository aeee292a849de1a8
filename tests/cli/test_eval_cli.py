"""``mot-bench eval``: devkit agreement, folders, JSON/table output and bad input."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mot_bench.cli import main
from mot_bench.metrics import METRIC_KEYS
from paths import FIXTURES, SHARED_DATA

DATA = FIXTURES
MM = DATA / "motmetrics"
SHARED = SHARED_DATA / "mot15"

# MOTChallenge devkit values for the CEM results in tests/fixtures/motmetrics, as pinned by py-motmetrics 1.4.0
# (motmetrics/tests/test_metrics.py::test_motchallenge_files; the same figures, rounded, are the per-sequence
# output printed in the MOTChallenge devkit readme). MOTP there is the distance 1 - IoU.
DEVKIT = {
    "TUD-Campus": dict(IDF1=0.557659, IDP=0.729730, IDR=0.451253, Recall=0.582173, Precision=0.941441,
                       IDs=8, MT=1, PT=6, ML=1, FP=13, FN=150, IDSW=7, Frag=7, MOTA=0.526462, motp_dist=0.277201),
    "TUD-Stadtmitte": dict(IDF1=0.644619, IDP=0.819760, IDR=0.531142, Recall=0.608997, Precision=0.939920,
                           IDs=10, MT=5, PT=4, ML=1, FP=45, FN=452, IDSW=7, Frag=6, MOTA=0.564014,
                           motp_dist=0.345904),
    "OVERALL": dict(IDF1=0.624296, IDP=0.799176, IDR=0.512211, Recall=0.602640, Precision=0.940268,
                    IDs=18, MT=6, PT=10, ML=2, FP=58, FN=602, IDSW=14, Frag=13, MOTA=0.555116, motp_dist=0.330177),
}
RATIO_KEYS = ("MOTA", "MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1", "HOTA", "DetA", "AssA")
COUNT_KEYS = ("IDSW", "FP", "FN", "MT", "PT", "ML", "Frag", "GT")


def _check_devkit(result: dict, name: str) -> None:
    ref = DEVKIT[name]
    for key, value in ref.items():
        if key == "motp_dist":
            assert result["MOTP"] == pytest.approx(1.0 - value, abs=1e-6)
        elif isinstance(value, int):
            assert result[key] == value, key
        else:
            assert result[key] == pytest.approx(value, abs=1e-6), key


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["eval", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name", ["TUD-Campus", "TUD-Stadtmitte"])
def test_single_file_json_matches_devkit(capsys, name: str) -> None:
    code, out, err = _run(capsys, "--gt", str(MM / name / "gt.txt"), "--results", str(MM / name / "test.txt"),
                          "--json")
    assert code == 0 and err == ""
    result = json.loads(out)
    _check_devkit(result, name)
    assert set(METRIC_KEYS) <= set(result) and "counts" not in result
    assert result["metrics_version"] == "2"
    assert all(isinstance(result[k], int) and not isinstance(result[k], bool) for k in COUNT_KEYS)
    assert all(isinstance(result[k], float) and 0.0 <= result[k] <= 1.0 for k in RATIO_KEYS)


def _split(tmp_path: Path) -> tuple[Path, Path]:
    """The two TUD sequences as a MOTChallenge split folder and a results folder."""
    gt_root, res_root = tmp_path / "train", tmp_path / "res"
    res_root.mkdir()
    for name in ("TUD-Campus", "TUD-Stadtmitte"):
        (gt_root / name / "gt").mkdir(parents=True)
        shutil.copy(MM / name / "gt.txt", gt_root / name / "gt" / "gt.txt")
        shutil.copy(MM / name / "test.txt", res_root / f"{name}.txt")
    return gt_root, res_root


def test_folders_per_sequence_and_combined(tmp_path: Path, capsys) -> None:
    gt_root, res_root = _split(tmp_path)
    code, out, _ = _run(capsys, "--gt", str(gt_root), "--results", str(res_root), "--json")
    assert code == 0
    result = json.loads(out)
    assert sorted(result) == ["combined", "failed", "partial", "sequences", "warnings"] and result["partial"] is False
    assert sorted(result["sequences"]) == ["TUD-Campus", "TUD-Stadtmitte"]
    for name, row in result["sequences"].items():
        _check_devkit(row, name)
    _check_devkit(result["combined"], "OVERALL")


def test_folder_of_annotation_files(tmp_path: Path, capsys) -> None:
    gt_dir, res_dir = tmp_path / "annotations", tmp_path / "res"
    gt_dir.mkdir()
    res_dir.mkdir()
    shutil.copy(MM / "TUD-Campus" / "gt.txt", gt_dir / "TUD-Campus.txt")
    shutil.copy(MM / "TUD-Campus" / "test.txt", res_dir / "TUD-Campus.txt")
    shutil.copy(MM / "TUD-Stadtmitte" / "test.txt", res_dir / "extra.txt")  # no GT: not evaluated
    # A root holding annotations/ (VisDrone / P-DESTRE layout) means that folder.
    code, out, _ = _run(capsys, "--gt", str(tmp_path), "--results", str(res_dir), "--json")
    assert code == 0
    assert list(json.loads(out)["sequences"]) == ["TUD-Campus"]
    _check_devkit(json.loads(out)["combined"], "TUD-Campus")


def test_table_output(tmp_path: Path, capsys) -> None:
    gt_root, res_root = _split(tmp_path)
    code, out, _ = _run(capsys, "--gt", str(gt_root), "--results", str(res_root))
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split()[:4] == ["sequence", "MOTA", "MOTP", "IDF1"]
    rows = {line.split()[0]: line.split() for line in lines[1:4]}
    assert set(rows) == {"TUD-Campus", "TUD-Stadtmitte", "COMBINED"}
    assert rows["TUD-Campus"][1:4] == ["52.6", "72.3", "55.8"]  # percentages, as the devkit prints them
    header = lines[0].split()
    assert rows["COMBINED"][header.index("GT")] == "1515" and rows["COMBINED"][header.index("IDSW")] == "14"
    assert "metrics version 2" in out


def test_pets09_cem(capsys) -> None:
    if not SHARED.is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    seq = SHARED / "PETS09-S2L1"
    code, out, _ = _run(capsys, "--gt", str(seq / "gt" / "gt.txt"), "--results", str(seq / "results" / "cem.txt"),
                        "--json")
    r = json.loads(out)
    assert code == 0 and r["GT"] == 4476  # 174 rows "not considered" dropped
    assert r["MOTA"] == pytest.approx(0.828865, abs=1e-6) and r["IDF1"] == pytest.approx(0.666145, abs=1e-6)
    assert r["HOTA"] == pytest.approx(0.516297, abs=1e-6)


def test_visdrone_format_applies_distractors_and_ignore_regions(tmp_path: Path, capsys) -> None:
    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,0,0,10,20,1,1,0,0\n"       # pedestrian: evaluated
                  "1,2,100,0,10,20,1,2,0,0\n"     # people: distractor
                  "1,0,300,0,50,50,0,0,0,0\n"     # ignored region
                  "2,1,1,0,10,20,1,1,0,0\n")
    res = tmp_path / "res.txt"
    res.write_text("1,5,0,0,10,20,0.9,1,-1,-1\n"     # TP
                   "1,6,100,0,10,20,0.8,1,-1,-1\n"   # on the distractor: removed
                   "1,7,310,10,10,10,0.7,1,-1,-1\n"  # inside the ignored region: removed
                   "1,8,500,0,10,10,0.5,4,-1,-1\n"   # a car: not part of the pedestrian result
                   "2,5,1,0,10,20,0.9,-1,-1,-1\n")   # TP (category unspecified)
    code, out, _ = _run(capsys, "--gt", str(gt), "--results", str(res), "--format", "visdrone", "--json")
    r = json.loads(out)
    assert code == 0 and (r["GT"], r["TP"], r["FP"], r["FN"], r["MOTA"]) == (2, 2, 0, 0, 1.0)
    # A MOTChallenge gt.txt read as VisDrone is rejected with the offending line.
    mot_gt = MM / "TUD-Campus" / "gt.txt"
    assert f"{mot_gt}:1: " in _error(capsys, "--gt", str(mot_gt), "--results", str(res), "--format", "visdrone")


# --- bad input -----------------------------------------------------------------------------------------------

def _error(capsys, *argv: str) -> str:
    code, out, err = _run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("mot-bench: error: ")
    return err


def test_missing_file(tmp_path: Path, capsys) -> None:
    err = _error(capsys, "--gt", str(tmp_path / "nope.txt"), "--results", str(MM / "TUD-Campus" / "test.txt"))
    assert "nope.txt" in err and "does not exist" in err


def test_malformed_line_names_file_and_line(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "res.txt"
    bad.write_text("1,1,10,10,20,40,1\n2,1,10,ten,20,40,1\n")
    err = _error(capsys, "--gt", str(MM / "TUD-Campus" / "gt.txt"), "--results", str(bad))
    assert f"{bad}:2: " in err and "column 4 (y) is not a number" in err


def test_detection_file_given_as_results(capsys) -> None:
    if not SHARED.is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    det = SHARED / "TUD-Campus" / "det" / "det.txt"
    err = _error(capsys, "--gt", str(MM / "TUD-Campus" / "gt.txt"), "--results", str(det))
    assert f"{det}:1: " in err and "negative" in err


def test_file_versus_folder_and_missing_sequence(tmp_path: Path, capsys) -> None:
    err = _error(capsys, "--gt", str(MM / "TUD-Campus" / "gt.txt"), "--results", str(tmp_path))
    assert "--gt is a file but --results is a folder" in err
    gt_root, res_root = _split(tmp_path)
    (res_root / "TUD-Stadtmitte.txt").unlink()
    err = _error(capsys, "--gt", str(gt_root), "--results", str(res_root))
    assert "TUD-Stadtmitte.txt" in err and "no result file for sequence TUD-Stadtmitte" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no ground truth found" in _error(capsys, "--gt", str(empty), "--results", str(res_root))


def test_unknown_format_is_an_argument_error(capsys) -> None:
    """An unregistered format is refused first, in one line naming the scorable ones (exit 2)."""
    assert main(["eval", "--gt", "a", "--results", "b", "--format", "kitti"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--format 'kitti': must be one of pdestre, mot, visdrone" in err


def test_console_script_end_to_end() -> None:
    exe = shutil.which("mot-bench") or str(Path(sys.executable).parent / "mot-bench")
    if not Path(exe).exists():
        pytest.skip("the mot-bench console script is not installed")
    name = "TUD-Campus"
    proc = subprocess.run([exe, "eval", "--gt", str(MM / name / "gt.txt"), "--results", str(MM / name / "test.txt"),
                           "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    _check_devkit(json.loads(proc.stdout), name)
    proc = subprocess.run([exe, "eval", "--gt", str(MM / name / "missing.txt"), "--results",
                           str(MM / name / "test.txt")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "missing.txt" in proc.stderr and proc.stdout == ""
