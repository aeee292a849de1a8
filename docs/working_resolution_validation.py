"""The learned detector's working resolution on fold 0's validation split, with the committed fold-0 detector
(mot_bench/models/detector/centernet/fold0), and nothing else.

The frames of the embedded benchmark are 640x360 and the detector learned at that size; the working size scales
every frame, aspect kept, to fit it (mot_bench/centernet/resolution.py), so on these frames a larger size makes
people larger than the detector learned them and a smaller one smaller. The default is the size the checkpoint
learned at (train and test at one scale, as a YOLO pipeline's ``imgsz``); the sweep measures what another test-time
size would give, and whether a rule "best validation AP" would pick another one. Real footage (PETS09) is an
evaluation, never a choice: it is not read here.

Every number comes from `mot-bench detect`. About 1 min per size on 2 CPU cores. Usage::

    python docs/working_resolution_validation.py
"""
from __future__ import annotations

import json

from fold0_validation import CHECKPOINT, HERE, SPLIT, mot_bench

SIZES = ["512x288", "576x324", "640x360", "704x396", "768x432", "native"]
LEARNED = "640x360"


def main() -> None:
    rows = []
    for size in SIZES:
        d = json.loads(mot_bench("detect", "--detector", "centernet", "--detector-param", f"model={CHECKPOINT}",
                                 "--detector-param", f"input_size={size}", *SPLIT, "--json", "--no-progress"))
        rows.append((size, d["AP"], d["AP_small"], d["AP_large"], d["fps"]))
        print(size, d["AP"], flush=True)
    best = max(rows, key=lambda r: r[1])
    learned = next(r for r in rows if r[0] == LEARNED)
    lines = ["# The learned detector's working resolution (fold 0 validation split, committed fold-0 detector)", "",
             "Written by `python docs/working_resolution_validation.py`. The frames are 640x360; each size scales them,",
             "aspect kept, to fit it (`native`: never scaled, the same as 640x360 on these frames). The default is the",
             "size the checkpoint learned at.", "",
             "| working size | AP@0.5 | AP_small | AP_large | fps |", "|---|---|---|---|---|"]
    for size, ap, small, large, fps in rows:
        mark = " (default: learned at)" if size == LEARNED else ""
        mark += " (best AP)" if size == best[0] else ""
        lines.append(f"| {size}{mark} | {100 * ap:.2f} | {100 * small:.2f} | {100 * large:.2f} | {fps:.1f} |")
    lines += ["", f"Best: {best[0]}, {100 * (best[1] - learned[1]):+.2f} AP points over the learned size."]
    (HERE / "working-resolution-validation.md").write_text("\n".join(lines) + "\n")
    print(f"best: {best[0]}")


if __name__ == "__main__":
    main()
