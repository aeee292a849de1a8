"""``mot-bench report``: real runs on synthetic:tiny, the HTML / Markdown output, the GIF, re-ID / OOD hooks, bad input."""
from __future__ import annotations

import base64
import io
import json
import os
import re
import shutil
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image as PILImage

from mot_bench.cli import main as cli_main
from mot_bench.data.mot import read_mot_results
from mot_bench.data.specs import load_dataset
from mot_bench.errors import ConfigError, DatasetFormatError, MotBenchError
from mot_bench.run import RunRequest, execute_run
from mot_bench.report import build_report
from mot_bench.report.gif import CHANGE_THRESHOLD, Panel, render_overlay_gif
from mot_bench.report.runs import _check_reid, load_run

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _reid_json(base: float, folds: int = 3) -> dict:
    out = {}
    for f in range(folds):
        r1 = base + 0.01 * f
        cmc = [min(1.0, r1 + (0.9 - r1) * (1 - np.exp(-k / 6))) for k in range(20)]
        out[str(f)] = {"mAP": r1 - 0.15, "Rank-1": cmc[0], "Rank-20": cmc[-1], "MeanDirection": None, "cmc": cmc}
    return {"method": "vmf", "folds": out}


def _ood_json() -> dict:
    # fold 0: 10 ID (positive), 5 OOD; precision/recall from a fixed ranking
    labels = np.array([1, 1, 0, 1, 1, 1, 0, 1, 1, 0, 1, 1, 0, 1, 0])
    tp = np.cumsum(labels)
    precision = (tp / np.arange(1, 16)).tolist()
    recall = (tp / labels.sum()).tolist()
    return {"setting": "one-dataset", "folds": {
        "0": {"AUC-PR": 0.81, "AUROC": 0.7, "precision": precision, "recall": recall,
              "confusion": [[3, 2], [1, 9]], "threshold": 0.4},
        "1": {"AUC-PR": 0.77, "precision": precision, "recall": recall, "confusion": [[4, 1], [2, 8]],
              "threshold": 0.5},
    }}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Real runs: iou over all folds (with re-ID and OOD results beside), sort on fold 0, a failed run."""
    root = tmp_path_factory.mktemp("report_runs")
    out = {}
    for name, tracker, fold, budget in (("iou", "iou", "all", None), ("sort", "sort", 0, None),
                                        ("fail", "iou", 0, 1e-9)):
        out[name] = root / name
        execute_run(RunRequest(tracker=tracker, dataset="synthetic:tiny", fold=fold, frame_budget=budget,
                               output=str(out[name])), progress=False)
    (out["iou"] / "reid.json").write_text(json.dumps(_reid_json(0.5)))
    (out["iou"] / "ood.json").write_text(json.dumps(_ood_json()))
    out["reid_only"] = root / "reid_only"
    out["reid_only"].mkdir()
    (out["reid_only"] / "config.json").write_text(json.dumps({"run": {"dataset": "synthetic:tiny"}}))
    (out["reid_only"] / "reid.json").write_text(json.dumps({**_reid_json(0.6), "method": "arcface"}))
    return out


def _embedded(html: str, mime: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(rf'src="data:{mime};base64,([A-Za-z0-9+/=]+)"', html)]


def _gif_frames(data: bytes) -> list[np.ndarray]:
    gif = PILImage.open(io.BytesIO(data))
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB")))
    return frames


# --- the HTML report ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def html_report(runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("html")
    report = build_report([runs["iou"], runs["sort"], runs["fail"]], out=out, gif_frames=12)
    return report, report.path.read_text(encoding="utf-8")


def test_html_is_self_contained_with_methods_and_pictures(html_report) -> None:
    report, html = html_report
    assert report.path.name == "report.html" and report.files == [report.path]
    assert "<th>method</th>" in html
    for label in ("iou (iou)", "sort", "iou (fail)"):  # iou twice: the folder names tell them apart
        assert f"<td>{label}</td>" in html
    pngs = _embedded(html, "image/png")
    assert len(pngs) >= 5  # metric bars, per-sequence dots, CMC, PR curves, confusion matrices
    for png in pngs:
        assert png.startswith(PNG_MAGIC)
        assert PILImage.open(io.BytesIO(png)).size[0] >= 300
    assert len(_embedded(html, "image/gif")) == 1
    assert not re.search(r'src="(?!data:)', html)  # pictures embedded: nothing the page needs lies outside it
    assert "<style>" in html and "<script" not in html
    hrefs = re.findall(r'href="([^"]+)"', html)  # links to the runs' files, relative to the report
    assert hrefs and all(not h.startswith(("/", "http", "file:")) for h in hrefs)
    assert all((report.path.parent / unquote(h)).exists() for h in hrefs)


def test_html_tables_hold_the_run_numbers(html_report, runs: dict[str, Path]) -> None:
    _, html = html_report
    metrics = json.loads((runs["iou"] / "metrics.json").read_text())
    mota, std = 100 * metrics["combined"]["MOTA"], 100 * metrics["combined_std"]["MOTA"]
    assert f"{mota:.1f} ± {std:.1f}" in html
    sort_mota = json.loads((runs["sort"] / "metrics.json").read_text())["combined"]["MOTA"]
    assert f"<td>{100 * sort_mota:.1f}</td>" in html or f"<strong>{100 * sort_mota:.1f}</strong>" in html
    config = json.loads((runs["iou"] / "config.json").read_text())
    assert config["code_version"] in html and "pdestre-v1" in html and "synthetic:tiny" in html


def test_failed_cells_are_listed_and_warned(html_report, runs: dict[str, Path]) -> None:
    report, html = html_report
    failed = json.loads((runs["fail"] / "metrics.json").read_text())["failed"]
    (cell, reason), = failed.items()
    assert "per-frame budget" in reason
    plain = re.sub(r'<wbr>|<span class="word">|</span>', "", html)  # wrap hints: after '/', never in a word
    assert f'<td class="text">{cell}</td>' in plain and reason in plain
    assert any("1 cell(s) failed" in w for w in report.warnings)
    assert any("runs differ in folds" in w for w in report.warnings)  # all folds vs fold 0


def test_reid_and_ood_sections_from_their_files(html_report) -> None:
    report, html = html_report
    assert "<h2>Re-identification</h2>" in html and "<h2>OOD detection</h2>" in html
    assert {"reid_cmc.png", "ood_pr.png", "ood_confusion.png"} <= set(report.figures)
    assert "79.0 ± 2.8" in html  # AUC-PR mean ± sample std of 0.81 and 0.77
    assert "one-dataset" in html
    mean_r1 = 100 * np.mean([0.5, 0.51, 0.52])
    assert f"{mean_r1:.1f} ± 1.0" in html


# --- the GIF --------------------------------------------------------------------------------------------

def test_report_gif_has_the_requested_frames(html_report) -> None:
    report, html = html_report
    frames = _gif_frames(_embedded(html, "image/gif")[0])
    assert len(frames) == report.gif.frames == 12
    assert frames[0].shape[:2] == report.gif.size[::-1]


def test_gif_decodes_to_the_drawn_frames_within_budget(runs: dict[str, Path]) -> None:
    dataset = load_dataset("synthetic:tiny")
    metrics = json.loads((runs["sort"] / "metrics.json").read_text())
    key = next(iter(metrics["sequences"]))
    seq = dataset[key.split("/")[1]]
    tracks = read_mot_results(runs["sort"] / f"{key}.txt")
    gif = render_overlay_gif([Panel("sort", seq, tracks)], frames=9, first_frame=5)
    frames = _gif_frames(gif.data)
    assert len(frames) == gif.frames == 9 and gif.first_frame == 5
    # delta encoding with a shared palette: what a viewer shows stays close to what was drawn
    error = np.abs(frames[4].astype(int) - gif.still.astype(int)).max(axis=2)
    assert np.median(error) <= CHANGE_THRESHOLD and np.mean(error) < 8
    budget = len(gif.data) // 2
    small = render_overlay_gif([Panel("sort", seq, tracks)], frames=9, first_frame=5, max_bytes=budget)
    assert len(small.data) <= budget and small.size[0] < gif.size[0]
    assert len(_gif_frames(small.data)) == 9


def test_gif_frames_are_clipped_to_the_sequence(runs: dict[str, Path]) -> None:
    dataset = load_dataset("synthetic:tiny")
    key = next(iter(json.loads((runs["sort"] / "metrics.json").read_text())["sequences"]))
    seq = dataset[key.split("/")[1]]
    gif = render_overlay_gif([Panel("sort", seq, read_mot_results(runs["sort"] / f"{key}.txt"))],
                             frames=500, first_frame=seq.info.length - 2)
    assert gif.frames == 3 == len(_gif_frames(gif.data))
    with pytest.raises(ConfigError, match="outside the sequence"):
        render_overlay_gif([Panel("sort", seq, read_mot_results(runs["sort"] / f"{key}.txt"))], first_frame=999)


# --- Markdown -------------------------------------------------------------------------------------------

def test_markdown_writes_pictures_beside_it(runs: dict[str, Path], tmp_path: Path) -> None:
    report = build_report([runs["iou"], runs["sort"]], out=tmp_path, fmt="md", gif_frames=5,
                          gif_sequence=next(iter(json.loads((runs["sort"] / "metrics.json").read_text())
                                                 ["sequences"])))
    text = (tmp_path / "report.md").read_text()
    for name in ("metrics.png", "hota_idsw.png", "sequences.png", "reid_cmc.png", "ood_pr.png", "ood_confusion.png"):
        assert (tmp_path / name).read_bytes().startswith(PNG_MAGIC)
        assert f"]({name})" in text
    assert (tmp_path / "overlay.gif").read_bytes()[:6] == b"GIF89a" and "](overlay.gif)" in text
    assert len(_gif_frames((tmp_path / "overlay.gif").read_bytes())) == 5
    assert set(report.files) == {tmp_path / n for n in ("metrics.png", "hota_idsw.png", "sequences.png", "overlay.gif",
                                                        "reid_cmc.png", "ood_pr.png", "ood_confusion.png",
                                                        "report.md")}
    assert "| method | folds | MOTA |" in text and "| sort | 1 |" in text


def test_default_output_folder_and_cli(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    copy = tmp_path / "sort_copy"
    shutil.copytree(runs["sort"], copy)
    assert cli_main(["report", str(copy), "--no-gif"]) == 0
    assert (copy / "report" / "report.html").is_file()
    assert f"wrote {copy / 'report' / 'report.html'}" in capsys.readouterr().out


def test_reid_only_folder_is_a_run(runs: dict[str, Path], tmp_path: Path) -> None:
    report = build_report([runs["reid_only"], runs["iou"]], out=tmp_path, gif=False)
    html = report.path.read_text()
    assert "<td>arcface</td>" in html and "reid_cmc.png" in report.figures
    assert "Difference against the first run, arcface" in html and "Δ mAP" in html  # same folds: deltas


def test_different_datasets_are_warned_not_refused(runs: dict[str, Path], tmp_path: Path) -> None:
    other = tmp_path / "other"
    shutil.copytree(runs["sort"], other)
    config = json.loads((other / "config.json").read_text())
    config["run"]["dataset"] = "synthetic"
    (other / "config.json").write_text(json.dumps(config))
    report = build_report([runs["sort"], other], out=tmp_path / "r", gif=False)
    assert any("runs differ in dataset" in w and "synthetic:tiny" in w for w in report.warnings)
    assert "runs differ in dataset" in report.path.read_text()


# --- bad input ------------------------------------------------------------------------------------------

def _one_line_error(argv: list[str], capsys) -> str:
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("mot-bench: error:")
    return err


def test_missing_folder_and_files(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    assert "not a folder" in _one_line_error(["report", str(tmp_path / "nope")], capsys)
    (tmp_path / "empty").mkdir()
    assert "no config.json" in _one_line_error(["report", str(tmp_path / "empty")], capsys)
    half = tmp_path / "half"
    half.mkdir()
    shutil.copy(runs["sort"] / "config.json", half / "config.json")
    err = _one_line_error(["report", str(half)], capsys)
    assert "no metrics.json" in err and str(half) in err


def test_corrupt_json_names_file_and_line(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad"
    shutil.copytree(runs["sort"], bad)
    (bad / "metrics.json").write_text('{\n  "sequences": {,\n}')
    err = _one_line_error(["report", str(bad), "--no-gif"], capsys)
    assert f"{bad / 'metrics.json'}:2" in err and "corrupt JSON" in err
    (bad / "metrics.json").write_text("[1, 2]")
    with pytest.raises(DatasetFormatError, match="must be a JSON object"):
        load_run(bad)


@pytest.mark.parametrize("name, content, message", [
    ("reid.json", {"folds": {}}, "non-empty object"),
    ("reid.json", {"folds": {"0": {"mAP": "high"}}}, "folds.0.mAP"),
    ("reid.json", {"folds": {"0": {"cmc": [0.5, 1.2]}}}, "lie in \\[0, 1\\]"),
    ("ood.json", {"folds": {"0": {"precision": [1.0, 0.5], "recall": [0.1]}}}, "precision has 2 points"),
    ("ood.json", {"folds": {"0": {"precision": [1.0]}}}, "both 'precision' and 'recall'"),
    ("ood.json", {"folds": {"0": {"confusion": [[1, 2, 3], [4, 5, 6]]}}}, "\\[\\[tn, fp\\], \\[fn, tp\\]\\]"),
    ("ood.json", {"folds": {"0": {"confusion": [[1, -2], [3, 4]]}}}, "non-negative"),
])
def test_bad_reid_and_ood_files(runs: dict[str, Path], tmp_path: Path, name: str, content: dict,
                                message: str) -> None:
    folder = tmp_path / "run"
    shutil.copytree(runs["sort"], folder)
    (folder / name).write_text(json.dumps(content))
    with pytest.raises(DatasetFormatError, match=message) as info:
        build_report([folder], out=tmp_path / "r", gif=False)
    assert str(folder / name) in str(info.value)


def test_unknown_gif_sequence_and_bad_options(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    err = _one_line_error(["report", str(runs["sort"]), "--out", str(tmp_path), "--gif-sequence", "no-such-seq"],
                          capsys)
    assert "--gif-sequence 'no-such-seq'" in err and "played:" in err and "fold0/" in err
    assert not (tmp_path / "report.html").exists()
    assert "--gif-frames 0" in _one_line_error(["report", str(runs["sort"]), "--gif-frames", "0"], capsys)
    with pytest.raises(ConfigError, match="--format 'pdf'"):
        build_report([runs["sort"]], fmt="pdf")
    with pytest.raises(MotBenchError, match="no run folders"):
        build_report([])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=1, max_size=25))
def test_cmc_must_be_cumulative(values: list[float]) -> None:
    """A real drop is refused; float noise below 1e-9 (a JSON round trip of a cumulative sum) is not a drop."""
    data = {"folds": {"0": {"cmc": values}}}
    if all(b >= a - 1e-9 for a, b in zip(values, values[1:])):
        assert _check_reid(data, Path("reid.json")) is data
    else:
        with pytest.raises(DatasetFormatError, match="non-decreasing"):
            _check_reid(data, Path("reid.json"))


def test_run_without_ground_truth_still_gets_an_overlay(tmp_path: Path) -> None:
    """A video: dataset has nothing to score; the GIF comes from the cells that finished."""
    import cv2

    seq = load_dataset("synthetic:tiny")[load_dataset("synthetic:tiny").names()[0]]
    frames = tmp_path / "clip"
    frames.mkdir()
    for k in range(1, 16):
        cv2.imwrite(str(frames / f"{k:06d}.png"), cv2.cvtColor(seq.frame(k), cv2.COLOR_RGB2BGR))
    run = tmp_path / "run"
    execute_run(RunRequest(tracker="iou", dataset=f"video:{frames}", detector="hog", output=str(run)),
                progress=False)
    assert json.loads((run / "metrics.json").read_text())["sequences"] == {}
    report = build_report([run], out=tmp_path / "r", fmt="md")
    text = report.path.read_text()
    assert "no ground truth" in text and "](overlay.gif)" in text
    assert report.gif is not None and len(_gif_frames((tmp_path / "r" / "overlay.gif").read_bytes())) == 15


def test_draw_frame_trails_use_the_track_colour() -> None:
    from mot_bench.overlay import draw_frame, track_colour

    image = np.zeros((60, 80, 3), dtype=np.uint8)
    plain = draw_frame(image, {7: np.array([50.0, 5, 10, 10])})
    trailed = draw_frame(image, {7: np.array([50.0, 5, 10, 10])}, trails={7: np.array([[5.0, 40], [40, 40]])})
    assert not plain[40, 10:35].any()
    colour = np.array(track_colour(7), dtype=float)
    line = trailed[40, 10:35].astype(float)  # anti-aliased: the track's colour at >= 80 % intensity
    assert (line @ colour / (colour @ colour) > 0.8).all()
    assert np.abs(line / np.linalg.norm(line, axis=1, keepdims=True) - colour / np.linalg.norm(colour)).max() < 0.05
    one_point = draw_frame(image, {}, trails={3: np.array([[5.0, 5]])})
    assert not one_point.any()


# --- what a reader compares: integer counts, parameters once, sequences scored, ranking, deltas, links ----

def _section(html: str, start: str, end: str) -> str:
    return html[html.index(start):html.index(end, html.index(start))]


def test_counts_are_whole_numbers_per_fold(html_report, runs: dict[str, Path]) -> None:
    from mot_bench.report.build import fmt_value

    assert fmt_value("IDSW", 2360.3, 118.1, folds=10) == "2360 ± 118"
    assert fmt_value("FN", 83.0) == "83" and fmt_value("MOTA", 0.8531, 0.027, folds=10) == "85.3 ± 2.7"
    _, html = html_report
    metrics = json.loads((runs["iou"] / "metrics.json").read_text())
    for key in ("IDSW", "FP", "FN"):
        mean, std = metrics["combined"][key], metrics["combined_std"][key]
        assert f"{round(mean)} ± {round(std)}" in html
    tracking = _section(html, "<h2>Tracking</h2>", "<figure>")
    assert not re.search(r"<td>\d+\.\d ± \d+\.\d</td>", tracking.split("IDSW")[-1])  # the counts table


def test_detector_parameters_are_shown_once(html_report, runs: dict[str, Path]) -> None:
    _, html = html_report
    params = json.loads((runs["iou"] / "config.json").read_text())["run"]["detector_params"]
    shown = ", ".join(f"{k}={v}" for k, v in sorted(params.items()))
    assert html.count(shown) == 1  # three runs with the same detector: one line, not one per row
    assert "Detector for every run: oracle" in html


def test_each_run_says_which_sequences_it_scored(html_report, runs: dict[str, Path]) -> None:
    _, html = html_report
    iou = len(json.loads((runs["iou"] / "metrics.json").read_text())["sequences"])
    assert f"Sequences scored — iou (iou): {iou} sequence(s) scored, fold(s) 0-9 (10)" in html
    assert "Sequences scored — sort: 1 sequence(s) scored, fold(s) 0 of the test split of synthetic:tiny" in html
    assert "Sequences scored — iou (fail): 0 sequence(s) scored" in html and "1 failed (left out)" in html


def test_runs_over_different_sequences_are_not_ranked(html_report) -> None:
    report, html = html_report
    tracking = _section(html, "<h2>Tracking</h2>", "<figure>")
    banner = re.search(r'<div class="warning block">⚠ (Not ranked: [^<]*)</div>', tracking)
    assert banner, "no banner naming the difference"
    assert "sequences scored: iou (iou) 10, sort 1" in banner.group(1) and "by every run: 1" in banner.group(1)
    assert "sort lacks 9 (fold1/" in banner.group(1)
    assert "<strong>" not in tracking and "Δ MOTA" not in tracking  # no best values, no deltas


@pytest.fixture(scope="module")
def comparable(runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory):
    """iou and sort on the same fold: ranked, with deltas against iou."""
    root = tmp_path_factory.mktemp("comparable")
    execute_run(RunRequest(tracker="iou", dataset="synthetic:tiny", fold=0, output=str(root / "iou")),
                progress=False)
    report = build_report([root / "iou", runs["sort"]], out=root / "report", gif=False)
    return root / "iou", report, report.path.read_text(encoding="utf-8")


def test_same_sequences_are_ranked_with_deltas_against_the_first(comparable, runs: dict[str, Path]) -> None:
    first, report, html = comparable
    tracking = _section(html, "<h2>Tracking</h2>", "<figure>")
    assert "Not ranked" not in tracking and "<strong>" in tracking
    base = json.loads((first / "metrics.json").read_text())["combined"]
    other = json.loads((runs["sort"] / "metrics.json").read_text())["combined"]
    assert "Difference against the first run, iou" in tracking
    mota = 100 * (other["MOTA"] - base["MOTA"])
    idsw = int(round(other["IDSW"] - base["IDSW"]))
    delta_rows = re.findall(r"<tr><td>sort</td>(.*?)</tr>", tracking)
    cells = re.findall(r'<td(?: class="(\w+)")?>([^<]*)</td>', delta_rows[1])  # row 0: values, row 1: deltas
    assert cells[0] == ("better" if mota > 0 else "worse", f"{mota:+.1f}")
    count_cells = re.findall(r'<td(?: class="(\w+)")?>([^<]*)</td>', delta_rows[3])
    assert count_cells[0][1] == (f"{idsw:+d}" if idsw else "0")
    if idsw:
        assert count_cells[0][0] == ("better" if idsw < 0 else "worse")  # fewer identity switches are better


def test_result_files_are_linked_and_hota_idsw_drawn(comparable, runs: dict[str, Path]) -> None:
    first, report, html = comparable
    key = next(iter(json.loads((runs["sort"] / "metrics.json").read_text())["sequences"]))
    for run in (first, runs["sort"]):
        href = Path(os.path.relpath(run / f"{key}.txt", report.path.parent)).as_posix()
        assert f'href="{href}"' in html
        assert f'href="{Path(os.path.relpath(run / "metrics.json", report.path.parent)).as_posix()}"' in html
    assert {"hota_idsw.png", "sequences.png"} <= set(report.figures)
    assert 'alt="HOTA and identity switches per method"' in html
    width = PILImage.open(io.BytesIO(report.figures["sequences.png"])).size[0]
    assert width > 1100  # four panels: MOTA, IDF1, HOTA, IDSW


def test_markdown_links_result_files(comparable, runs: dict[str, Path], tmp_path: Path) -> None:
    first, _, _ = comparable
    report = build_report([first, runs["sort"]], out=tmp_path, fmt="md", gif=False)
    text = report.path.read_text()
    key = next(iter(json.loads((runs["sort"] / "metrics.json").read_text())["sequences"]))
    href = Path(os.path.relpath(runs["sort"] / f"{key}.txt", tmp_path)).as_posix()
    assert f"]({href})" in text and "| method | Δ MOTA | Δ IDF1 |" in text
