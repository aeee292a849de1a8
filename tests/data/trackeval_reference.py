"""Recompute the TrackEval reference values pinned in tests/test_metrics_hota.py (not part of the test run).

TrackEval is not a mot-bench dependency (its PyPI package requires opencv-python). To rerun:

    python -m venv --system-site-packages /tmp/te
    /tmp/te/bin/pip install --no-deps trackeval==1.3.0
    /tmp/te/bin/python tests/data/trackeval_reference.py

It lays the files out as TrackEval's MotChallenge2DBox expects (in a temporary folder) and prints, per
sequence and combined, TrackEval's HOTA family (means over alpha, and HOTA_TP per alpha), CLEAR and Identity.
"""
from __future__ import annotations

import contextlib
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

with contextlib.redirect_stdout(sys.stderr):  # TrackEval prints notes on import
    import trackeval

HERE = Path(__file__).resolve().parent
SHARED = HERE.parents[2] / "shared" / "data" / "mot15"
CASES = {
    "MOT15": {
        "TUD-Campus": (HERE / "motmetrics/TUD-Campus/gt.txt", HERE / "motmetrics/TUD-Campus/test.txt", 71),
        "TUD-Stadtmitte": (HERE / "motmetrics/TUD-Stadtmitte/gt.txt", HERE / "motmetrics/TUD-Stadtmitte/test.txt", 179),
        "PETS09-S2L1": (SHARED / "PETS09-S2L1/gt/gt.txt", SHARED / "PETS09-S2L1/results/cem.txt", 795),
    },
    "MOT17": {"synth": (HERE / "mot17_synth/gt.txt", HERE / "mot17_synth/result.txt", 40)},
}


def evaluate(benchmark: str, seqs: dict, root: Path) -> dict:
    for seq, (gt, res, _) in seqs.items():
        (root / "gt" / seq / "gt").mkdir(parents=True)
        shutil.copy(gt, root / "gt" / seq / "gt" / "gt.txt")
        (root / "trk" / "T" / "data").mkdir(parents=True, exist_ok=True)
        shutil.copy(res, root / "trk" / "T" / "data" / f"{seq}.txt")
    quiet = {"PRINT_RESULTS": False, "PRINT_CONFIG": False, "TIME_PROGRESS": False, "OUTPUT_SUMMARY": False,
             "OUTPUT_DETAILED": False, "PLOT_CURVES": False, "USE_PARALLEL": False}
    dataset = trackeval.datasets.MotChallenge2DBox({
        "GT_FOLDER": str(root / "gt"), "TRACKERS_FOLDER": str(root / "trk"), "BENCHMARK": benchmark,
        "SKIP_SPLIT_FOL": True, "SEQ_INFO": {s: v[2] for s, v in seqs.items()}, "TRACKERS_TO_EVAL": ["T"],
        "PRINT_CONFIG": False})
    metrics = [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR({"PRINT_CONFIG": False}),
               trackeval.metrics.Identity({"PRINT_CONFIG": False})]
    res, _ = trackeval.Evaluator(quiet).evaluate([dataset], metrics)
    out = {}
    for seq, by_class in res["MotChallenge2DBox"]["T"].items():
        h, c, i = (by_class["pedestrian"][k] for k in ("HOTA", "CLEAR", "Identity"))
        out[f"{benchmark}/{seq}"] = {
            **{k: float(np.mean(h[k])) for k in ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA")},
            "HOTA_TP": [int(v) for v in h["HOTA_TP"]],
            **{k: float(c[k]) for k in ("MOTA", "MOTP", "CLR_FN", "CLR_FP", "IDSW", "MT", "PT", "ML", "Frag")},
            **{k: float(i[k]) for k in ("IDF1", "IDP", "IDR", "IDTP", "IDFN", "IDFP")},
        }
    return out


def main() -> None:
    results = {}
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(sys.stderr):  # TrackEval's chatter
        for benchmark, seqs in CASES.items():
            results.update(evaluate(benchmark, seqs, Path(tmp) / benchmark))
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
