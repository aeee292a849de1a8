"""``mot-bench report``: one self-contained HTML (or Markdown + pictures) report from one or more run folders.

Entry point: :func:`build_report` (``mot_bench.report.build``). Modules: ``runs`` reads and checks the
folders, ``plots`` draws the figures, ``gif`` the tracking overlay, ``document`` / ``html`` / ``markdown``
describe and write the page.

What a run folder may hold
--------------------------
Written by ``mot-bench run`` (see :mod:`mot_bench.run`):

- ``config.json`` (required): ``{"run": {"tracker", "tracker_params", "detector", "detector_params",
  "dataset", "protocol", "split", "folds", "seed", ...}, "code_version", "libraries"}``.
- ``metrics.json``: ``{"sequences": {"fold<K>/<seq>": metrics}, "folds": {"<K>": metrics},
  "combined": metrics, "combined_std": metrics, "fold_count", "failed": {"fold<K>/<seq>": reason}}``;
  result files ``fold<K>/<seq>.txt`` (or ``<seq>.txt`` without folds) feed the overlay GIF.

Re-identification results, ``reid.json`` (optional; a folder with ``config.json`` + ``reid.json`` and no
``metrics.json`` is a valid re-ID-only run)::

    {
      "method": "vmf",                      # optional: the label used when there is no tracking run
      "folds": {                            # required, non-empty; keys are fold numbers as strings
        "0": {
          "mAP": 0.3785, "Rank-1": 0.5381, "Rank-20": 0.7461,   # ratios in [0, 1] or null
          "MeanDirection": 0.6445,          # null for models without mean directions (ArcFace)
          "cmc": [0.5381, 0.59, ..., 0.7461]   # optional: CMC at ranks 1..R (R >= 1, usually 20),
        },                                  #   ratios in [0, 1], non-decreasing; index k-1 is rank k
        "1": {...}
      }
    }

OOD detection results, ``ood.json`` (optional; in-distribution is the POSITIVE class, as in the thesis)::

    {
      "method": "vos",                      # optional, as above
      "setting": "one-dataset",             # optional: "one-dataset" | "two-dataset", shown in the table
      "folds": {
        "0": {
          "AUC-PR": 0.5519,                 # area under the precision/recall curve, ID positive
          "AUROC": 0.71, "AUPR-OUT": 0.4, "FPR95": 0.6,   # optional further scalars, shown when present
          "precision": [1.0, 0.98, ...],    # optional, with "recall" of the same length: the PR curve's
          "recall":    [0.0, 0.01, ...],    #   points in drawing order, ratios in [0, 1]
          "confusion": [[tn, fp], [fn, tp]],   # optional: counts at "threshold"; rows are the truth
                                            #   (0 = OOD, 1 = ID), columns the decision (score >= threshold: ID)
          "threshold": 0.42                 # optional: the score threshold of "confusion"
        }
      }
    }

The report sums confusion matrices over folds and averages scalars over folds (mean ± sample std). A file
that exists but breaks these rules stops the report with one line naming the file and key.

Comparing runs
--------------
Tracking runs are ranked (best value per column in bold, a table of per-metric differences against the first
run) only when they scored the same sequences of the same dataset; otherwise a banner names the difference (the
sequences each run lacks) and nothing is ranked. Re-ID and OOD tables follow the same rule over their folds.
Counts (IDSW, FP, FN, ...) are whole numbers per fold; each run says how many sequences it scored. The HTML page
embeds its pictures and links the runs' config, metrics and result files relative to itself.
"""
from __future__ import annotations

from mot_bench.report.build import FORMATS, Report, build_report

__all__ = ["FORMATS", "Report", "build_report"]
