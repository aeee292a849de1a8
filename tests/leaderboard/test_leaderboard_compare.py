"""Paired comparisons of board rows (``mot-bench leaderboard --compare``) and the board's marks, on constructed rows
whose answer is known, checked against scipy's paired t test."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import stats

from mot_bench.cli import main
from mot_bench.leaderboard import BOARD_FORMAT, render_markdown
from mot_bench.leaderboard.compare import paired


def row(method: str, values: dict[str, list[float]], tracker: str = "", protocol: str = "pdestre-v1") -> dict:
    n = len(next(iter(values.values())))
    folds = {str(k): {key: v[k] for key, v in values.items()} for k in range(n)}
    mean = {key: sum(v) / n for key, v in values.items()}
    std = {key: float(np.std(v, ddof=1)) if n > 1 else 0.0 for key, v in values.items()}
    return {"method": method, "folds": folds, "metrics": mean, "std": std, "protocol": protocol,
            "config": {"tracker": tracker or method.lower()}}


def test_the_interval_of_a_known_case():
    """Differences 1..5 points: mean 3, sd sqrt(2.5), t(0.975, 4) = 2.7764 -> [1.037, 4.963] points."""
    a = row("A", {"MOTA": [0.51, 0.52, 0.53, 0.54, 0.55]})
    b = row("B", {"MOTA": [0.50, 0.50, 0.50, 0.50, 0.50]})
    c = paired("tracking", a, b, "MOTA")
    low, high = c.interval
    assert c.n == 5 and c.wins == 5 and c.losses == 0 and c.significant
    assert c.mean == pytest.approx(0.03) and low == pytest.approx(0.010368, abs=1e-6)
    assert high == pytest.approx(0.049632, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=2, max_size=12))
def test_the_interval_is_scipys_paired_t_interval(pairs):
    xa, xb = [p[0] for p in pairs], [p[1] for p in pairs]
    c = paired("tracking", row("A", {"IDF1": xa}), row("B", {"IDF1": xb}), "IDF1")
    diffs = np.subtract(xa, xb)
    if np.std(diffs) == 0:
        return  # scipy's interval is NaN for constant differences; ours is the point itself
    ref = stats.ttest_rel(xa, xb).confidence_interval(0.95)
    assert c.interval == pytest.approx((ref.low, ref.high), rel=1e-9, abs=1e-12)
    assert c.significant == (stats.ttest_rel(xa, xb).pvalue < 0.05)
    assert c.wins + c.losses == int(np.count_nonzero(diffs))


def test_lower_is_better_counts_wins_the_other_way_and_common_folds_only():
    a = row("A", {"IDSW": [10, 12, 9]})
    b = row("B", {"IDSW": [20, 11, 30]})
    del b["folds"]["2"]  # B lacks fold 2: compared over folds 0 and 1
    c = paired("tracking", a, b, "IDSW")
    assert c.folds == ("0", "1") and c.diffs == (-10.0, 1.0) and (c.wins, c.losses) == (1, 1) and not c.significant
    one = paired("tracking", row("A", {"MOTA": [0.9]}), row("B", {"MOTA": [0.1]}), "MOTA")
    assert one.n == 1 and all(math.isnan(v) for v in one.interval) and not one.significant


def board(tmp_path: Path, rows: list[dict]) -> Path:
    folder = tmp_path / "board"
    (folder / "synthetic" / "pdestre-v1").mkdir(parents=True)
    (folder / "methods.json").write_text(json.dumps({"benchmark": "synthetic", "tasks": {"tracking": []}}))
    data = {"format": BOARD_FORMAT, "benchmark": "synthetic", "protocol": "pdestre-v1", "task": "tracking",
            "rows": rows}
    (folder / "synthetic" / "pdestre-v1" / "tracking.json").write_text(json.dumps(data))
    return folder


def test_compare_cli_text_json_and_errors(tmp_path, capsys):
    top = row("Top", {"MOTA": [0.80, 0.82, 0.81, 0.79, 0.80], "IDF1": [0.7] * 5}, tracker="top")
    near = row("Near", {"MOTA": [0.81, 0.80, 0.80, 0.80, 0.79], "IDF1": [0.6] * 5}, tracker="near")
    far = row("Far", {"MOTA": [0.60, 0.61, 0.62, 0.60, 0.59], "IDF1": [0.5] * 5}, tracker="dup")
    twin = row("Far twin", {"MOTA": [0.5] * 5, "IDF1": [0.5] * 5}, tracker="dup")
    folder = board(tmp_path, [top, near, far, twin])
    assert main(["leaderboard", "--leaderboard", str(folder), "--compare", "near", "Top"]) == 0
    out = capsys.readouterr().out
    assert "Near - Top on MOTA" in out and "better on 2 of 5 folds, worse on 3" in out and "not significant" in out
    assert main(["leaderboard", "--leaderboard", str(folder), "--compare", "top", "far", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)[0]
    assert result["significant"] and result["wins"] == 5 and result["method"] == "paired t"
    assert main(["leaderboard", "--leaderboard", str(folder), "--compare", "top", "near", "--metric", "IDF1"]) == 0
    assert "+10.00 points" in capsys.readouterr().out
    for argv, message in [(["--compare", "top", "dup"], "'dup' names 2 rows ('Far'; 'Far twin')"),
                          (["--compare", "top", "nobody"], "no board has both as rows"),
                          (["--metric", "MOTA"], "--metric: only with --compare"),
                          (["--compare", "top", "near", "--metric", "HOTA"], "no fold of 'top' and 'near' has it")]:
        assert main(["leaderboard", "--leaderboard", str(folder), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err


def test_the_board_marks_rows_level_with_the_top_row():
    top = row("Top", {"MOTA": [0.80, 0.82, 0.81, 0.79, 0.80]})
    near = row("Near", {"MOTA": [0.81, 0.80, 0.80, 0.80, 0.79]})
    far = row("Far", {"MOTA": [0.60, 0.61, 0.62, 0.60, 0.59]})
    single = row("Single", {"MOTA": [0.805]})
    text = render_markdown({"task": "tracking", "benchmark": "synthetic", "protocol": "pdestre-v1",
                            "rows": [far, single, near, top]})
    lines = {ln.split(" |")[0].strip("| "): ln for ln in text.splitlines() if ln.startswith("| ")}
    assert "Near ≈" in lines and "Far" in lines and "Single" in lines and "Top" in lines  # 1 fold: not tested
    assert "≈: not significantly different from Top (the top row over at least two folds) on MOTA" in text


def test_the_board_shows_tracker_fps_and_says_what_it_is():
    fast = {**row("Fast", {"MOTA": [0.80, 0.82]}), "speed": {"tracker_fps": 1590.6, "detector_fps": 3900.0}}
    old = row("Old", {"MOTA": [0.70, 0.71]})  # made before speeds were recorded
    text = render_markdown({"task": "tracking", "benchmark": "synthetic", "protocol": "pdestre-v1", "rows": [old, fast]})
    head = next(ln for ln in text.splitlines() if ln.startswith("| method"))
    assert head.endswith("| fps |")
    assert any(ln.startswith("| Fast |") and ln.endswith("| 1591 |") for ln in text.splitlines())
    assert any(ln.startswith("| Old |") and ln.endswith("| - |") for ln in text.splitlines())
    assert "fps: the tracker's own `update()` frames per second" in text and "never part of `--check`" in text
    assert '"-": a row made before speeds were recorded' in text
    bare = render_markdown({"task": "tracking", "benchmark": "synthetic", "protocol": "pdestre-v1", "rows": [old]})
    assert "fps" not in bare
