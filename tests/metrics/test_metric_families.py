"""The metric-family interface (mot_bench.metrics.family) and the key lists derived from it (families.py)."""
from __future__ import annotations

import subprocess
import sys
from typing import Any, Mapping

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.metrics import combine, evaluate_sequence
from mot_bench.metrics.families import (
    COUNT_KEYS, FAMILIES, LOWER_IS_BETTER, METRIC_KEYS, RATIO_KEYS, add_all, all_keys, display_keys, heading,
    summarize_all,
)
from mot_bench.metrics.family import Counts, MetricFamily, MetricKey
from mot_bench.metrics.openworld import FAMILY as OPEN_WORLD
from mot_bench.metrics.openworld import evaluate_open_world
from mot_bench.metrics.summary import summarize

# The tables as the project printed them before the lists were derived (mot_bench.run.keys.TABLE_KEYS + open-world,
# leaderboard.TASK_KEYS["tracking"], eval_cmd.TABLE_COLUMNS, report.build.TABLE_KEYS / FOLD_KEYS, plots.BAR_KEYS).
BEFORE = {
    "run": ("MOTA", "MOTP", "IDF1", "HOTA", "F1", "IDSW", "FP", "FN", "ReID-Acc", "OOD-AUC-PR", "UnknownAsKnown"),
    "leaderboard": ("MOTA", "MOTP", "IDF1", "HOTA", "DetA", "AssA", "F1", "IDSW", "FP", "FN", "ReID-Acc"),
    "eval": ("MOTA", "MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1", "HOTA", "DetA", "AssA",
             "GT", "MT", "PT", "ML", "FP", "FN", "IDSW", "Frag"),
    "report": ("MOTA", "IDF1", "HOTA", "DetA", "AssA", "MOTP", "F1", "Precision", "Recall",
               "IDSW", "FP", "FN", "MT", "ML", "Frag"),
    "report_folds": ("MOTA", "IDF1", "HOTA", "MOTP", "F1", "IDSW", "FP", "FN"),
    "report_bars": ("MOTA", "IDF1", "HOTA", "DetA", "AssA", "MOTP", "F1"),
}


@pytest.mark.parametrize("display", sorted(BEFORE))
def test_derived_display_lists_are_the_tables_the_project_prints(display: str) -> None:
    assert display_keys(display) == BEFORE[display]


def test_the_fixed_key_set_and_its_kinds() -> None:
    assert set(METRIC_KEYS) == {"MOTA", "MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1", "IDSW", "FP",
                                "FN", "MT", "PT", "ML", "Frag", "HOTA", "DetA", "AssA", "GT"}
    assert RATIO_KEYS == ("MOTA", "MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1", "HOTA", "DetA", "AssA")
    assert {"IDSW", "GT", "TP", "IDs", "frames", "UnknownAsKnown"} <= COUNT_KEYS and not COUNT_KEYS & set(RATIO_KEYS)
    assert LOWER_IS_BETTER >= {"IDSW", "FP", "FN", "ML", "Frag"} and not LOWER_IS_BETTER & {"MOTA", "MT", "GT"}
    names = [k.name for k in all_keys()]
    assert len(names) == len(set(names)), "a key is declared by two families"
    assert heading("Precision") == "Prcn" and heading("MOTA") == "MOTA"


def _sequence(rng: np.random.Generator, frames: int) -> tuple[GroundTruth, Tracks]:
    gt_rows, tr_rows = [], []
    for f in range(1, frames + 1):
        for pid in range(1, 4):
            x = 10.0 * pid + f + rng.normal(0, 1)
            gt_rows.append([f, pid, x, 20.0, 10.0, 20.0])
            if rng.random() < 0.85:
                tid = pid if rng.random() < 0.9 else pid + 10
                tr_rows.append([f, tid, x + rng.normal(0, 2), 20.0 + rng.normal(0, 2), 10.0, 20.0])
        if rng.random() < 0.2:
            tr_rows.append([f, 99, 200.0, 200.0, 10.0, 20.0])
    g, t = np.array(gt_rows), np.array(tr_rows).reshape(-1, 6)
    return GroundTruth(g[:, 0], g[:, 1], g[:, 2:6]), Tracks(t[:, 0], t[:, 1], t[:, 2:6])


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 4))
def test_every_family_combines_by_adding_counts(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    results = []
    for _ in range(n):
        gt, tracks = _sequence(rng, int(rng.integers(1, 12)))
        result = evaluate_sequence(gt, tracks)
        identity = np.where(rng.random(len(tracks)) < 0.7, tracks.ids % 3, -1)
        ow = evaluate_open_world(gt, tracks, identity, rng.random(len(tracks)), known=[1, 2])
        results.append({**result, **ow, "counts": {**result["counts"], "openworld": ow["counts"]}})
    for family in FAMILIES:
        parts = [family.part(r["counts"]) for r in results]
        total = family.combine(parts)
        # combine is a fold of add from zero, and a family's values are exactly its declared keys
        assert total == family.add(family.zero(), family.combine(parts))
        assert list(family.summarize(total)) == list(family.key_names())
        if n == 1:
            assert family.summarize(total) == {k: results[0][k] for k in family.key_names()}
    combined = combine(results)
    assert {k: combined[k] for k in METRIC_KEYS} == {k: summarize(add_all(r["counts"] for r in results))[k]
                                                     for k in METRIC_KEYS}
    assert set(OPEN_WORLD.key_names()) <= set(combined)


def test_an_optional_family_pools_the_results_that_have_it_and_a_required_one_must_be_there() -> None:
    rng = np.random.default_rng(1)
    gt, tracks = _sequence(rng, 6)
    plain = evaluate_sequence(gt, tracks)
    ow = evaluate_open_world(gt, tracks, tracks.ids % 3, rng.random(len(tracks)), known=[1, 2])
    with_ow = {**plain, "counts": {**plain["counts"], "openworld": ow["counts"]}}
    both = add_all([plain["counts"], with_ow["counts"]])
    assert both["openworld"] == ow["counts"]  # only the second result had open-world counts
    assert not set(OPEN_WORLD.key_names()) & set(summarize_all(plain["counts"]))
    no_hota = {k: v for k, v in plain["counts"].items() if k != "hota"}
    with pytest.raises(KeyError, match="hota"):
        add_all([plain["counts"], no_hota])
    with pytest.raises(KeyError, match="hota"):
        summarize_all(no_hota)


class _Detections(MetricFamily):
    """A metric family written as a user would: the number of tracker boxes, per frame on average."""

    name = "boxes"
    counts_key = "boxes"
    keys = (MetricKey("BoxesPerFrame", "ratio", show={"run": 3.5}), MetricKey("Boxes", "count", published=False))

    def accumulator(self) -> Any:
        raise NotImplementedError

    def zero(self) -> Counts:
        return {"boxes": 0, "frames": 0}

    def add(self, a: Mapping[str, Any], b: Mapping[str, Any]) -> Counts:
        return {"boxes": a["boxes"] + b["boxes"], "frames": a["frames"] + b["frames"]}

    def summarize(self, counts: Mapping[str, Any]) -> dict[str, Any]:
        return {"BoxesPerFrame": counts["boxes"] / max(1, counts["frames"]), "Boxes": counts["boxes"]}


def test_a_new_family_is_one_declaration() -> None:
    family = _Detections()
    assert display_keys("run", (*FAMILIES, family)) == ("MOTA", "MOTP", "IDF1", "HOTA", "BoxesPerFrame", "F1", "IDSW",
                                                       "FP", "FN", "ReID-Acc", "OOD-AUC-PR", "UnknownAsKnown")
    assert family.summarize(family.combine([{"boxes": 3, "frames": 2}, {"boxes": 5, "frames": 2}])) == \
        {"BoxesPerFrame": 2.0, "Boxes": 8}
    with pytest.raises(ValueError, match="unknown display"):
        MetricKey("X", "ratio", show={"nowhere": 1})
    with pytest.raises(ValueError, match="unknown display"):
        display_keys("nowhere")


def test_importing_the_key_lists_does_not_load_scipy() -> None:
    code = ("import sys, mot_bench.metrics.families, mot_bench.metrics.summary; "
            "print(sorted(m for m in ('motmetrics', 'pandas', 'scipy.optimize') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
