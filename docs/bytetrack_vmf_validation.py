"""How ``bytetrack_vmf``'s fusion rule and weight were chosen: every setting tried, on fold 0's validation split
only, on the oracle's boxes (the ``tracking`` board) and on the committed fold-0 detector's boxes (the
``tracking-learned`` board: all boxes, ``track_thresh`` 0.35 as its ByteTrack row), against ByteTrack itself.

The rule: the setting with the best mean IDF1 over the two box sources (the identity metric appearance is for;
MOTA breaks ties), the same setting for both boards. Writes bytetrack-vmf-validation.md beside this file. Every
number comes from ``mot-bench run``; the embeddings of the identical detections are kept in one embedding cache
(``embedding_cache=``), so only the first setting of each box source embeds. Usage::

    python docs/bytetrack_vmf_validation.py [--work runs/bytetrack-vmf-validation]
"""
from __future__ import annotations

import argparse
from pathlib import Path

from fold0_validation import HERE, detect_boxes, track

#: (label, parameters) of every setting tried
SETTINGS = [
    ("min, appearance_thresh 0.2", ["fusion=min", "appearance_thresh=0.2"]),
    ("min, appearance_thresh 0.25 (BoT-SORT)", ["fusion=min", "appearance_thresh=0.25"]),
    ("min, appearance_thresh 0.3", ["fusion=min", "appearance_thresh=0.3"]),
    ("weighted 0.25", ["fusion=weighted", "appearance_weight=0.25"]),
    ("weighted 0.5", ["fusion=weighted", "appearance_weight=0.5"]),
    ("weighted 0.75", ["fusion=weighted", "appearance_weight=0.75"]),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, default=Path("runs/bytetrack-vmf-validation"), help="where runs are kept")
    opts = parser.parse_args()
    sources = {"oracle": (["--detector", "oracle"], []),
               "learned": (["--detector", "file", "--detector-param", f"path={detect_boxes(opts.work)}"],
                           ["track_thresh=0.35"])}
    table: dict[str, dict[str, dict[str, float]]] = {}
    for source, (boxes, base) in sources.items():
        cache = opts.work / "embeddings" / source
        rows = {"ByteTrack": track(opts.work, f"{source}-bytetrack", "--tracker", "bytetrack", *boxes,
                                   *[a for p in base for a in ("--param", p)])}
        for k, (label, params) in enumerate(SETTINGS):
            args = [a for p in [*base, *params, f"embedding_cache={cache}"] for a in ("--param", p)]
            rows[label] = track(opts.work, f"{source}-{k}", "--tracker", "bytetrack_vmf", *boxes, *args)
        table[source] = rows
    score = {label: (sum(table[s][label]["IDF1"] for s in sources) / 2, sum(table[s][label]["MOTA"] for s in sources) / 2)
             for label, _ in SETTINGS}
    best = max(score, key=lambda label: score[label])
    lines = ["# bytetrack_vmf: the fusion rule and weight, chosen on fold 0's validation split", "",
             "Made by `python docs/bytetrack_vmf_validation.py` (every number from `mot-bench run`). Rule: the best mean "
             "IDF1 over the two box sources (MOTA breaks ties); the chosen setting is the tracker's default.", ""]
    for source in sources:
        lines += [f"## {source} boxes" + (" (committed fold-0 detector, all boxes, track_thresh 0.35)"
                                          if source == "learned" else " (oracle, seed 0)"), "",
                  "| setting | MOTA | IDF1 | HOTA | AssA | IDSW |", "|---|---|---|---|---|---|"]
        for label, m in table[source].items():
            mark = " **(chosen)**" if label == best else ""
            lines.append(f"| {label}{mark} | {100 * m['MOTA']:.1f} | {100 * m['IDF1']:.1f} | {100 * m['HOTA']:.1f} "
                         f"| {100 * m['AssA']:.1f} | {int(m['IDSW'])} |")
        lines.append("")
    lines += [f"Chosen: **{best}** (mean IDF1 {100 * score[best][0]:.1f}, mean MOTA {100 * score[best][1]:.1f})."]
    (HERE / "bytetrack-vmf-validation.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
