"""Issue #17: data that cannot give a meaningful number is refused (exit 2, one line naming the file), or scored
with a warning that gives the count, never silently (empty / all-ignored GT, result files of another sequence, rows
past seqLength, a missing seqinfo.ini, an empty det.txt); ``eval --keep-going`` reports partial results."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from mot_bench.cli import main
from mot_bench.data.mot import load_mot, load_sequence
from mot_bench.errors import DatasetFormatError

SEQINFO = "[Sequence]\nname={name}\nimDir=img1\nframeRate=10\nseqLength=4\nimWidth=100\nimHeight=80\nimExt=.jpg\n"
GT = "".join(f"{f},1,{10 + f},10,20,40,1,1,1\n{f},2,60,20,20,40,1,1,1\n" for f in range(1, 5))
RESULTS = "".join(f"{f},7,{10 + f},10,20,40,1,-1,-1,-1\n{f},8,60,20,20,40,1,-1,-1,-1\n" for f in range(1, 5))
DET = "".join(f"{f},-1,{10 + f},10,20,40,0.9\n" for f in range(1, 5))


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def sequence(root: Path, name: str = "S1", gt: str | None = GT, det: str | None = DET,
             seqinfo: str | None = SEQINFO) -> Path:
    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    if seqinfo is not None:
        write(folder / "seqinfo.ini", seqinfo.format(name=name))
    if gt is not None:
        write(folder / "gt" / "gt.txt", gt)
    if det is not None:
        write(folder / "det" / "det.txt", det)
    return folder


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# --- eval: ground truth -------------------------------------------------------------------------------------

@pytest.mark.parametrize("gt, problem", [
    ("", "ground truth has no rows"),
    ("\n\n", "ground truth has no rows"),
    (GT.replace(",1,1,1\n", ",0,1,1\n"), "none of the 8 ground-truth rows is evaluated"),  # every flag 0
    (GT.replace(",1,1,1\n", ",1,7,1\n"), "none of the 8 ground-truth rows is evaluated"),  # all static persons
])
def test_eval_refuses_ground_truth_with_nothing_to_score(tmp_path, capsys, gt, problem):
    seq = sequence(tmp_path, gt=gt)
    res = write(tmp_path / "res.txt", RESULTS)
    code, out, err = cli(capsys, "eval", "--gt", seq / "gt" / "gt.txt", "--results", res)
    assert code == 2 and out == ""
    assert err.startswith(f"mot-bench: error: {seq / 'gt' / 'gt.txt'}: {problem}") and err.count("\n") == 1


def test_eval_refuses_gt_rows_past_seqlength_naming_the_line(tmp_path, capsys):
    seq = sequence(tmp_path, gt=GT + "\n9,1,10,10,20,40,1,1,1\n")
    res = write(tmp_path / "res.txt", RESULTS)
    code, _, err = cli(capsys, "eval", "--gt", seq / "gt" / "gt.txt", "--results", res)
    assert code == 2
    assert f"{seq / 'gt' / 'gt.txt'}:10: 1 ground-truth row(s) lie past the sequence's last frame 4" in err
    assert "seqLength of" in err


# --- eval: results that do not fit ----------------------------------------------------------------------------

def test_eval_refuses_results_past_seqlength(tmp_path, capsys):
    seq = sequence(tmp_path)
    res = write(tmp_path / "res.txt", RESULTS + "5,7,10,10,20,40,1,-1,-1,-1\n")
    code, out, err = cli(capsys, "eval", "--gt", seq / "gt" / "gt.txt", "--results", res)
    assert code == 2 and out == ""
    assert f"{res}:9: 1 of 9 result rows lie past the sequence's last frame 4" in err


def test_eval_refuses_a_result_file_of_another_sequence_without_seqinfo(tmp_path, capsys):
    gt = write(tmp_path / "gt.txt", GT)  # no seqinfo.ini: the length is unknown
    other = "".join(f"{f},3,10,10,20,40,1\n" for f in range(1, 40))  # 39 frames against 4 annotated ones
    res = write(tmp_path / "other.txt", other)
    code, out, err = cli(capsys, "eval", "--gt", gt, "--results", res)
    assert code == 2 and out == ""
    assert f"{res}:5: 35 of 39 result rows lie past the last ground-truth frame 4" in err


def test_eval_warns_with_the_count_where_the_user_may_mean_it(tmp_path, capsys):
    gt = write(tmp_path / "gt.txt", GT)
    res = write(tmp_path / "res.txt", RESULTS + "5,7,14,10,20,40,1\n")  # one box after the last annotated frame
    code, out, err = cli(capsys, "eval", "--gt", gt, "--results", res, "--json")
    assert code == 0 and json.loads(out)["FP"] == 1
    assert "warning" in err and "1 of 9 result rows lie past the last ground-truth frame 4" in err
    empty = write(tmp_path / "empty.txt", "")
    code, out, err = cli(capsys, "eval", "--gt", gt, "--results", empty, "--json")
    assert code == 0 and json.loads(out)["MOTA"] == 0.0
    assert "the result file has no rows" in err


def test_eval_warns_about_boxes_outside_a_known_image(tmp_path, capsys):
    seq = sequence(tmp_path)
    res = write(tmp_path / "res.txt", RESULTS + "2,9,500,500,20,40,1\n")
    code, _, err = cli(capsys, "eval", "--gt", seq / "gt" / "gt.txt", "--results", res)
    assert code == 0 and "1 of 9 result boxes lie wholly outside the 100x80 image" in err


def test_eval_of_real_results_of_another_sequence_is_refused(mot15_root, capsys):
    """Today's main scores PETS09-S2L1's results against TUD-Campus as MOTA -1247.1 % with exit 0."""
    gt = mot15_root / "TUD-Campus" / "gt" / "gt.txt"
    res = next((mot15_root / "PETS09-S2L1" / "results").glob("*.txt"))
    code, out, err = cli(capsys, "eval", "--gt", gt, "--results", res)
    assert code == 2 and out == "" and "lie past the sequence's last frame 71" in err


# --- eval folders: partial results ------------------------------------------------------------------------------

def test_eval_folder_failure_stops_or_is_reported_as_partial(tmp_path, capsys):
    gt_root = tmp_path / "gt"
    for name in ("A", "B", "C"):
        sequence(gt_root, name)
    results = tmp_path / "res"
    write(results / "A.txt", RESULTS)
    write(results / "B.txt", RESULTS + "12,7,10,10,20,40,1\n")  # past seqLength
    # C has no result file
    code, out, err = cli(capsys, "eval", "--gt", gt_root, "--results", results, "--json")
    assert code == 2 and out == "" and "B.txt:9" in err
    code, out, err = cli(capsys, "eval", "--gt", gt_root, "--results", results, "--json", "--keep-going")
    assert code == 1
    data = json.loads(out)
    assert data["partial"] is True and list(data["sequences"]) == ["A"]
    assert [f["file"] for f in data["failed"]] == ["B", "C"]
    assert "past the sequence's last frame 4" in data["failed"][0]["reason"]
    assert "no result file for sequence C" in data["failed"][1]["reason"]
    assert data["combined"]["MOTA"] == data["sequences"]["A"]["MOTA"]
    assert "PARTIAL result: 2 of 3 sequences failed" in err
    code, out, err = cli(capsys, "eval", "--gt", gt_root, "--results", results, "--keep-going")
    assert code == 1 and "COMBINED (partial)" in out
    code, out, err = cli(capsys, "eval", "--gt", gt_root, "--results", results, "--json", "--allow-partial")
    assert code == 0 and json.loads(out)["partial"] is True  # accepted as run's --allow-partial does; still said
    assert "PARTIAL result" in err
    write(results / "B.txt", RESULTS)
    write(results / "C.txt", RESULTS)
    code, out, _ = cli(capsys, "eval", "--gt", gt_root, "--results", results, "--json", "--keep-going")
    assert code == 0 and json.loads(out)["failed"] == [] and json.loads(out)["partial"] is False


def test_eval_folder_where_every_sequence_fails(tmp_path, capsys):
    gt_root = tmp_path / "gt"
    sequence(gt_root, "A", gt="")
    write(tmp_path / "res" / "A.txt", RESULTS)
    code, out, _ = cli(capsys, "eval", "--gt", gt_root, "--results", tmp_path / "res", "--json", "--keep-going")
    data = json.loads(out)
    assert code == 1 and data["combined"] is None and data["partial"] is True and data["sequences"] == {}
    assert cli(capsys, "eval", "--gt", gt_root, "--results", tmp_path / "res", "--allow-partial")[0] == 1  # all failed


# --- loaders ---------------------------------------------------------------------------------------------------------

def test_missing_seqinfo_without_frames_names_the_file(tmp_path):
    seq = sequence(tmp_path, seqinfo=None)
    with pytest.raises(DatasetFormatError) as err:
        load_sequence(seq)
    assert err.value.path == str(seq / "seqinfo.ini") and "file does not exist" in str(err.value)
    assert "no img1/ images or video" in str(err.value)


def test_missing_seqinfo_in_run_is_one_line_naming_the_file(tmp_path, capsys):
    """Today's main: 'malformed tracks: box 0 [...] lies outside the allowed range [-1.0, -1.0, 0.0, 0.0]'."""
    sequence(tmp_path / "mot", seqinfo=None)
    code, _, err = cli(capsys, "run", "--tracker", "iou", "--dataset", f"mot:{tmp_path / 'mot'}",
                       "--detector", "file", "-o", tmp_path / "out")
    assert code == 2 and "S1/seqinfo.ini: file does not exist" in err and "allowed range" not in err


@pytest.mark.parametrize("gt, problem", [("", "ground truth has no rows"),
                                         (GT.replace(",1,1,1\n", ",0,1,1\n"), "is evaluated"),
                                         (GT + "5,1,10,10,20,40,1,1,1\n", "past the sequence's last frame 4")])
def test_loader_refuses_unscorable_ground_truth(tmp_path, capsys, gt, problem):
    sequence(tmp_path / "mot", gt=gt)
    with pytest.raises(DatasetFormatError, match="gt.txt"):
        load_mot(tmp_path / "mot")
    code, _, err = cli(capsys, "run", "--tracker", "iou", "--dataset", f"mot:{tmp_path / 'mot'}",
                       "--detector", "file", "-o", tmp_path / "out")
    assert code == 2 and problem in err


def test_detections_past_the_last_frame_are_dropped_with_a_warning(tmp_path, capsys):
    seq = sequence(tmp_path, det=DET + "5,-1,10,10,20,40,0.9\n6,-1,10,10,20,40,0.9\n")
    loaded = load_sequence(seq)
    assert len(loaded.detections) == 4
    assert "2 of 6 detections lie past the last frame 4" in capsys.readouterr().err


def test_an_empty_det_file_is_said(tmp_path, capsys):
    """Today's main: MOTA 0.0 without a word."""
    sequence(tmp_path / "mot", det="")
    code, _, err = cli(capsys, "run", "--tracker", "iou", "--dataset", f"mot:{tmp_path / 'mot'}",
                       "--detector", "file", "-o", tmp_path / "out")
    assert "det.txt: the detection file has no rows: the tracker sees no detections" in err


def test_one_short_row_does_not_switch_the_gt_rules(tmp_path):
    """Today's main reads a 9-column gt with one 8-column row by MOT15's rules (classes and visibility ignored)."""
    from mot_bench.data.mot import read_mot_gt

    lines = GT.splitlines()
    lines[3] = ",".join(lines[3].split(",")[:8])
    path = write(tmp_path / "gt.txt", "\n".join(lines) + "\n")
    with pytest.raises(DatasetFormatError, match="row has 8 columns but line 1 has 9") as err:
        read_mot_gt(path)
    assert err.value.line == 4
    assert len(read_mot_gt(path, "MOT15")) == 8  # forcing a layout still works


def test_a_file_cut_short_is_read_with_a_warning(tmp_path, capsys):
    from mot_bench.data.mot import read_mot_detections

    path = write(tmp_path / "det.txt", DET[:-3])  # the last score lost a digit and the line end
    assert len(read_mot_detections(path)) == 4
    assert f"{path}:4: the last line has no line end" in capsys.readouterr().err
    read_mot_detections(write(tmp_path / "ok.txt", DET))
    assert capsys.readouterr().err == ""


def test_sequences_left_out_of_a_score_are_named(tmp_path, capsys):
    sequence(tmp_path / "mot", "A")
    sequence(tmp_path / "mot", "B", gt=None)
    load_mot(tmp_path / "mot")
    assert "1 of 2 sequences have no gt/gt.txt: they are played but not scored" in capsys.readouterr().err
    write(tmp_path / "res" / "A.txt", RESULTS)
    write(tmp_path / "res" / "Z.txt", RESULTS)
    code, _, err = cli(capsys, "eval", "--gt", tmp_path / "mot", "--results", tmp_path / "res")
    assert code == 0
    assert "1 sequence folder(s) have no gt/gt.txt and are not scored: B" in err
    assert "1 result file(s) match no ground-truth sequence and are not scored: Z" in err


@pytest.mark.parametrize("row, message", [
    ("1,1,1,1,-121,10,1,1,1", "box width must be positive (column 5), got -121"),
    ("1,1,1,1,12,-0.5,1,1,1", "box height must be positive (column 6), got -0.5"),
    ("1.5,1,1,1,12,10,1,1,1", "frame must be an integer (below 2**53), got 1.5"),
    ("1,1,1,1,12,10,1,1,1.5", "visibility must lie in [0, 1] (column 9), got 1.5"),
])
def test_messages_show_numbers_as_written(tmp_path, capsys, row, message):
    """Today's main: 'box width must be positive, got np.float64(-121.0)'."""
    gt = write(tmp_path / "gt.txt", row + "\n")
    code, _, err = cli(capsys, "eval", "--gt", gt, "--results", write(tmp_path / "r.txt", RESULTS), "--benchmark", "MOT17")
    assert code == 2 and f"{gt}:1: {message}" in err and "np.float64" not in err


def test_pdestre_video_with_nobody_annotated_is_said(tmp_path, capsys):
    """P-DESTRE: an empty annotation is valid data (nobody walked by), so it loads, but with a warning."""
    from mot_bench.data.pdestre import load_pdestre

    write(tmp_path / "annotation" / "08-11-2019-1-1.txt", "")
    write(tmp_path / "annotation" / "08-11-2019-1-2.txt",
          "".join(f"{f},1,10,10,20,40" + ",-1" * 4 + ",0" * 15 + "\n" for f in (1, 2)))
    ds = load_pdestre(tmp_path)
    assert len(ds) == 2 and ds["08-11-2019-1-1"].meta["unscorable"]
    err = capsys.readouterr().err
    assert err.count("no evaluated ground-truth rows") == 1 and "08-11-2019-1-1.txt" in err


def test_boxes_outside_the_image_of_seqinfo_are_said(tmp_path, capsys):
    seq = sequence(tmp_path, seqinfo=SEQINFO.replace("imWidth=100", "imWidth=50"))  # id 2's boxes start at x=60
    loaded = load_sequence(seq)
    err = capsys.readouterr().err
    assert "gt.txt: 4 of 8 boxes lie wholly outside the 50x80 image (imWidth/imHeight of" in err
    assert loaded.meta["warnings"]
