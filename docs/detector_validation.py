"""The tracking-learned board's four validation choices, measured on fold 0's validation split with the committed
fold-0 detector (mot_bench/models/detector/centernet/fold0).

The board's notes (leaderboards/methods.json) fix four numbers from fold 0's validation split: the boxes' score
threshold (the detector's best F1), V-IOU's sigma_h, ByteTrack's track_thresh (on all boxes) and Tracktor's sigma.
Each is the best MOTA of its grid (F1 for the threshold). This script measures those grids on the committed
checkpoint's boxes, at the best-F1 threshold and at 0.3 (the threshold the board used with the 24-epoch detector
that the 48-epoch one replaced), and writes detector-validation.md beside this file; re-run it after re-training
fold 0 and re-apply the rule to the notes.

Every number comes from the project's own commands (`mot-bench detect`, `mot-bench run`); runs already finished in
WORK are reused (`mot-bench run` resumes a run of the same configuration). About 25 min on 2 CPU cores. Usage::

    python docs/detector_validation.py [--work runs/detector-validation] [--no-tracktor]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from fold0_validation import CHECKPOINT, HERE, SPLIT, detect_boxes, mot_bench, track

PREVIOUS_THRESHOLD = 0.3  # the board's threshold on the 24-epoch detector's boxes
THRESHOLDS = [0.2, 0.25, 0.28, 0.3, 0.32, 0.35, 0.38, 0.4, 0.45, 0.5]  # the F1 grid
SIGMA_H = [0.4, 0.5, 0.6, 0.8]  # V-IOU: the grid and the default
TRACK_THRESH = [0.2, 0.25, 0.3, 0.35, 0.4, 0.5]  # ByteTrack on all boxes: the grid and the default
TRACKTOR_SIGMA = [0.2, 0.3, 0.4, 0.5]  # Tracktor sigma_active = sigma_new


def f1_rows(boxes: Path) -> list[tuple[float, float, float, float]]:
    rows = []
    for t in THRESHOLDS:
        d = json.loads(mot_bench("detect", "--detector", "file", "--detector-param", f"path={boxes}",
                                 "--detector-param", f"min_score={t}", *SPLIT, "--json", "--no-progress"))
        p, r = d["Precision"], d["Recall"]
        rows.append((t, p, r, 2 * p * r / (p + r)))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, default=Path("runs/detector-validation"), help="where runs are kept")
    parser.add_argument("--no-tracktor", action="store_true", help="skip Tracktor's sweep (live detector: slow)")
    opts = parser.parse_args()
    boxes = detect_boxes(opts.work)
    f1 = f1_rows(boxes)
    best_t = max(f1, key=lambda row: row[3])[0]
    replay = ["--detector", "file", "--detector-param", f"path={boxes}"]
    cases: list[tuple[str, str, list[str]]] = []
    for t in sorted({PREVIOUS_THRESHOLD, best_t}):
        at = [*replay, "--detector-param", f"min_score={t}"]
        cases += [(f"boxes >= {t}", "IOU", ["--tracker", "iou", *at]),
                  (f"boxes >= {t}", "SORT", ["--tracker", "sort", *at]),
                  (f"boxes >= {t}", "ByteTrack", ["--tracker", "bytetrack", *at])]
        cases += [(f"boxes >= {t}", f"V-IOU sigma_h={s}", ["--tracker", "viou", *at, "--param", f"sigma_h={s}"])
                  for s in SIGMA_H]
    cases += [("all boxes", f"ByteTrack track_thresh={th}", ["--tracker", "bytetrack", *replay,
                                                              "--param", f"track_thresh={th}"])
              for th in TRACK_THRESH]
    if not opts.no_tracktor:
        cases += [("live detector", f"Tracktor sigma={s}",
                   ["--tracker", "tracktor", "--detector", "centernet", "--detector-param", f"model={CHECKPOINT}",
                    "--param", f"sigma_active={s}", "--param", f"sigma_new={s}"]) for s in TRACKTOR_SIGMA]
    results = []
    for boxes_label, method, args in cases:
        name = f"{method}-{boxes_label}".replace(" ", "_").replace(">=", "ge").replace("=", "")
        m = track(opts.work, name, *args)
        results.append((boxes_label, method, m))
        print(f"{boxes_label:16s} {method:30s} MOTA {100 * m['MOTA']:.1f} IDF1 {100 * m['IDF1']:.1f} "
              f"HOTA {100 * m['HOTA']:.1f}", flush=True)
    lines = ["# The tracking-learned board's validation choices (fold 0 validation split, committed fold-0 detector)", "",
             "Written by `python docs/detector_validation.py`; the board's notes (leaderboards/methods.json) take the",
             "best MOTA of each grid (best F1 for the score threshold).", "",
             "| score threshold | Precision | Recall | F1 |", "|---|---|---|---|"]
    lines += [f"| {t} | {100 * p:.2f} | {100 * r:.2f} | {f:.4f}{' (best)' if t == best_t else ''} |"
              for t, p, r, f in f1]
    lines += ["", "| boxes | tracker | MOTA | IDF1 | HOTA |", "|---|---|---|---|---|"]
    lines += [f"| {b} | {meth} | {100 * m['MOTA']:.1f} | {100 * m['IDF1']:.1f} | {100 * m['HOTA']:.1f} |"
              for b, meth, m in results]
    if opts.no_tracktor:
        lines += ["", "Tracktor's sweep was not run (--no-tracktor)."]
    target = HERE / "detector-validation.md"
    tmp = target.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(target)
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
