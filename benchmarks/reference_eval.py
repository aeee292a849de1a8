"""The reference evaluators' own whole pipelines, as scripts: what ``mot-bench eval`` is timed against.

``python benchmarks/reference_eval.py trackeval GT_FOLDER TRACKERS_FOLDER TRACKER SEQ``
    TrackEval 1.3.0 the way its ``scripts/run_mot_challenge.py`` runs (the MOTChallenge evaluator): the default
    evaluator config with ``DISPLAY_LESS_PROGRESS`` off, ``MotChallenge2DBox`` reading
    ``GT_FOLDER/SEQ/gt/gt.txt`` + ``seqinfo.ini`` and ``TRACKERS_FOLDER/TRACKER/data/SEQ.txt``, the metrics
    HOTA, CLEAR and Identity at threshold 0.5, results printed. Changed from the defaults, because
    ``mot-bench eval`` does neither: no plots (``PLOT_CURVES``) and no summary / detailed files written
    (``OUTPUT_SUMMARY``, ``OUTPUT_DETAILED``); and ``SKIP_SPLIT_FOL`` (the folders hold the sequence directly).
``python benchmarks/reference_eval.py motmetrics GT_FOLDER RESULTS_FOLDER``
    py-motmetrics 1.4 the way its ``motmetrics/apps/eval_motchallenge.py`` runs: ``mm.io.loadtxt`` of every
    ``GT_FOLDER/*/gt/gt.txt`` (``min_confidence=1``) and ``RESULTS_FOLDER/*.txt``, ``compare_to_groundtruth``
    (IoU, ``distth=0.5``), ``compute_many`` of ``motchallenge_metrics`` with the overall row, ``render_summary``
    printed. One addition: ``np.asfarray`` (removed in NumPy 2, called by ``motmetrics.distances.iou_matrix``) is
    defined again as ``np.asarray(..., dtype=float)``, without which the app fails on NumPy 2.

Each branch imports only its own evaluator (nothing of mot-bench), as the real scripts do.
"""
from __future__ import annotations

import sys


def trackeval_main(gt_folder: str, trackers_folder: str, tracker: str, seq: str) -> None:
    from multiprocessing import freeze_support

    import trackeval

    freeze_support()
    default_eval_config = trackeval.Evaluator.get_default_eval_config()
    default_eval_config["DISPLAY_LESS_PROGRESS"] = False
    default_dataset_config = trackeval.datasets.MotChallenge2DBox.get_default_dataset_config()
    default_metrics_config = {"METRICS": ["HOTA", "CLEAR", "Identity"], "THRESHOLD": 0.5}
    config = {**default_eval_config, **default_dataset_config, **default_metrics_config}
    config.update({"GT_FOLDER": gt_folder, "TRACKERS_FOLDER": trackers_folder, "TRACKERS_TO_EVAL": [tracker],
                   "BENCHMARK": "MOT15", "SKIP_SPLIT_FOL": True, "SEQ_INFO": {seq: None},
                   "PLOT_CURVES": False, "OUTPUT_SUMMARY": False, "OUTPUT_DETAILED": False})
    eval_config = {k: v for k, v in config.items() if k in default_eval_config}
    dataset_config = {k: v for k, v in config.items() if k in default_dataset_config}
    metrics_config = {k: v for k, v in config.items() if k in default_metrics_config}

    evaluator = trackeval.Evaluator(eval_config)
    dataset_list = [trackeval.datasets.MotChallenge2DBox(dataset_config)]
    metrics_list = []
    for metric in [trackeval.metrics.HOTA, trackeval.metrics.CLEAR, trackeval.metrics.Identity,
                   trackeval.metrics.VACE]:
        if metric.get_name() in metrics_config["METRICS"]:
            metrics_list.append(metric(metrics_config))
    _, messages = evaluator.evaluate(dataset_list, metrics_list)
    status = messages["MotChallenge2DBox"][tracker]
    if status != "Success":
        raise SystemExit(f"TrackEval failed: {status}")


def motmetrics_main(groundtruths: str, tests: str) -> None:
    import glob
    import os
    from collections import OrderedDict
    from pathlib import Path

    import numpy as np

    if not hasattr(np, "asfarray"):  # NumPy 2 removed it; motmetrics.distances.iou_matrix calls it
        np.asfarray = lambda a, dtype=np.float64: np.asarray(a, dtype=dtype)  # type: ignore[attr-defined]
    import motmetrics as mm

    gtfiles = glob.glob(os.path.join(groundtruths, "*/gt/gt.txt"))
    tsfiles = [f for f in glob.glob(os.path.join(tests, "*.txt")) if not os.path.basename(f).startswith("eval")]
    gt = OrderedDict([(Path(f).parts[-3], mm.io.loadtxt(f, fmt="mot15-2D", min_confidence=1)) for f in gtfiles])
    ts = OrderedDict([(os.path.splitext(Path(f).parts[-1])[0], mm.io.loadtxt(f, fmt="mot15-2D")) for f in tsfiles])
    mh = mm.metrics.create()
    accs, names = [], []
    for k, tsacc in ts.items():
        if k in gt:
            accs.append(mm.utils.compare_to_groundtruth(gt[k], tsacc, "iou", distth=0.5))
            names.append(k)
    if not accs:
        raise SystemExit("motmetrics: no result file matches a ground-truth sequence")
    metrics = list(mm.metrics.motchallenge_metrics)
    summary = mh.compute_many(accs, names=names, metrics=metrics, generate_overall=True)
    print(mm.io.render_summary(summary, formatters=mh.formatters, namemap=mm.io.motchallenge_metric_names))


if __name__ == "__main__":
    which, *rest = sys.argv[1:] or [""]
    if which == "trackeval" and len(rest) == 4:
        trackeval_main(*rest)
    elif which == "motmetrics" and len(rest) == 2:
        motmetrics_main(*rest)
    else:
        raise SystemExit(__doc__)
