"""``mot-bench detect``: score a detection source on a protocol split (AP@0.5, AP by height and visibility,
Precision, Recall, fps), mean and std over folds; optionally write its det.txt files and the PR curve."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mot_bench.cli.options import add_executor_options, executor_of
from typing import Any

from mot_bench.errors import ConfigError

_PERCENT = ("AP", "AP_small", "AP_medium", "AP_large", "AP_occluded", "AP_visible", "Precision", "Recall")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "detect",
        help="score a detector on a dataset split: AP@0.5, AP by height / visibility, precision, recall, fps",
        description="Run a detection source over every frame of a protocol split and score its boxes as the PASCAL "
        "VOC devkit computes AP@0.5 (the thesis' detection metric), also by person height (< 32, 32-64, > 64 px) "
        "and by visibility (< 0.5, >= 0.5; data with visibility only), with Precision / Recall over all its boxes "
        "and its frames per second; mean and std over folds. --output DIR writes DIR/[foldK/]<seq>.txt "
        "(MOTChallenge det.txt, replayable with --detector file --detector-param path=DIR/foldK), metrics.json "
        "and pr_curve.png.",
    )
    p.add_argument("--detector", required=True, help="registered detector (see 'mot-bench list detectors') or module:Class")
    p.add_argument("--detector-param", action="append", default=[], metavar="NAME=VALUE", help="detector hyper-parameter")
    p.add_argument("--dataset", default="synthetic", metavar="SPEC", help="dataset spec (default synthetic)")
    p.add_argument("--split", default=None, help="learning | validation | test | all (default test; a dataset without "
                   "protocol folds plays every sequence: --split and --fold are refused there)")
    p.add_argument("--fold", default=None, help="fold number(s), e.g. 2 or 0,2, or 'all' (protocol datasets; default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of a seeded detector such as the oracle (default 0)")
    p.add_argument("--output", "-o", default=None, metavar="DIR", help="write det files, metrics.json and pr_curve.png here")
    p.add_argument("--json", action="store_true", help="print the combined scores as one JSON object")
    add_executor_options(p, "sequences (of every fold)")
    p.add_argument("--no-progress", "--quiet", "-q", action="store_true",
                   help="no progress on stderr (otherwise a bar on a terminal, a status line every 10 s elsewhere)")
    p.set_defaults(func=main)


def _fmt(key: str, value: Any, std: Any = None) -> str:
    if value is None:
        return "-"
    if key in _PERCENT:
        return f"{100 * value:.1f}" + (f" ± {100 * std:.1f}" if std is not None else "")
    return f"{value:.1f}" + (f" ± {std:.1f}" if std is not None else "")


def main(args: argparse.Namespace) -> int:
    from mot_bench import plugins
    from mot_bench.data.checks import warn
    from mot_bench.run.models import model_warnings
    from mot_bench.progress import Progress
    from mot_bench.data.specs import load_dataset
    from mot_bench.run.detect import (
        SUMMARY_KEYS, build_detector, detect_folds, score_fold, summarise, write_detections,
    )
    from mot_bench.io import write_bytes_atomic, write_json_atomic
    from mot_bench.progress import note
    from mot_bench.protocol import select, select_sequences

    plugins.resolve("detectors", args.detector)  # an unknown name fails before the dataset loads
    dataset = load_dataset(args.dataset)
    selection = select(dataset, args.split, args.fold)  # the one split/fold rule (mot_bench.protocol)
    if selection.note:
        note(selection.note)
    folds, split = selection.folds, selection.split
    names = {f: select_sequences(dataset, split, f) for f in folds}
    for seqs in names.values():
        missing = [n for n in seqs if dataset[n].gt is None]
        if missing:
            raise ConfigError(f"{args.dataset}: sequence {missing[0]!r} has no ground truth; detect scores boxes "
                              "against annotations")
    # every fold's detector first: a fold without a checkpoint fails before any work
    detectors = {f: build_detector(args.detector, list(args.detector_param), f) for f in folds}
    warnings = model_warnings([("detectors", args.detector, d) for d in detectors.values()], dataset)
    for line in warnings:
        warn(line)
    total = sum(dataset[n].info.length for seqs in names.values() for n in seqs)
    out = Path(args.output) if args.output else None
    per_fold: dict[str, dict[str, Any]] = {}
    # a bar on a terminal, a status line every $MOT_BENCH_PROGRESS_INTERVAL s elsewhere: as mot-bench run
    bar = Progress(total, sum(len(seqs) for seqs in names.values()), args.detector, enabled=not args.no_progress)
    try:
        results = detect_folds(dataset, args.detector, list(args.detector_param), list(folds), split, args.seed,
                               executor_of(args), bar, detectors)
    except BaseException:
        bar.close(final_line=False)
        raise
    bar.close()
    for result in results:
        per_fold["all" if result.fold is None else f"fold{result.fold}"] = score_fold(dataset, result)
    combined = summarise(per_fold)
    report = {
        "detector": args.detector, "detector_params": list(args.detector_param), "dataset": dataset.spec,
        "split": split, "folds": list(folds), "seed": args.seed, **combined,
        "per_fold": {k: {m: v for m, v in s.items() if m != "curve"} for k, s in per_fold.items()},
        "warnings": warnings,
    }
    if out is not None:
        from mot_bench.plotting import pr_curve_png

        for result in results:
            write_detections(out, result)
        write_json_atomic(out / "metrics.json", report)
        write_bytes_atomic(out / "pr_curve.png", pr_curve_png(args.detector, per_fold))
    if args.json:
        json.dump(report, sys.stdout, sort_keys=True)
        sys.stdout.write("\n")
    else:
        header = ["fold"] + list(SUMMARY_KEYS)
        rows = [[k] + [_fmt(m, s[m]) for m in SUMMARY_KEYS] for k, s in per_fold.items()]
        if len(per_fold) > 1:
            rows.append(["mean"] + [_fmt(m, combined[m], combined.get(f"{m}_std")) for m in SUMMARY_KEYS])
        widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
        for r in [header] + rows:
            print("  ".join(c.rjust(w) for c, w in zip(r, widths)))
        print("AP, Precision, Recall in percent (IoU 0.5); fps = the detector's own time per frame; boxes_per_frame = "
              "every box it gave (trackers apply their own score threshold)")
        if out is not None:
            print(f"detections written to {out}")
    return 0
