"""``mot-bench data``: load a dataset (building the synthetic cache when needed) and describe it per sequence.

``--export-patches DIR`` also crops the GT boxes into a Market-1501-style folder (``<pid>_c<cam>_<n>.png``).
"""
from __future__ import annotations

import argparse
import json
from typing import Any

from mot_bench.errors import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    from mot_bench.data.specs import DEFAULT_DATASET, spec_forms

    p = sub.add_parser(
        "data",
        help="load a dataset and describe its sequences",
        description="Load a dataset spec and print one row per sequence with totals. "
        f"Specs: {', '.join(spec_forms())}.",
    )
    p.add_argument("--dataset", default=DEFAULT_DATASET, metavar="SPEC", help=f"dataset spec (default {DEFAULT_DATASET})")
    p.add_argument("--skip-bad", action="store_true", help="skip unreadable sequences instead of failing")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--export-patches", metavar="DIR", help="write the GT boxes as a Market-1501-style patch folder")
    p.add_argument("--every", type=int, default=1, metavar="K", help="with --export-patches: every K-th frame (default 1)")
    p.add_argument("--max-per-identity", type=int, default=None, metavar="N",
                   help="with --export-patches: at most N patches per identity and sequence")
    p.set_defaults(func=main)


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def format_table(rows: list[dict[str, Any]], totals: dict[str, Any]) -> str:
    """The text table ``mot-bench data`` prints."""
    header = ["sequence", "frames", "size", "fps", "day", "gt boxes", "ids", "frames?", "dets"]
    body = [
        [r["name"], _cell(r["frames"]), f"{r['width']}x{r['height']}", _cell(r["fps"]), r["day"],
         _cell(r["gt_boxes"]), _cell(r["identities"]), _cell(r["has_frames"]), _cell(r["detections"])]
        for r in rows
    ]
    body.append(["total", _cell(totals["frames"]), "", "", "", _cell(totals["gt_boxes"]),
                 _cell(totals["identities"]), f"{totals['with_frames']}/{totals['sequences']}",
                 f"{totals['with_detections']}/{totals['sequences']}"])
    widths = [max(len(row[i]) for row in [header] + body) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) if i == 0 or i == 4 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths)))
             for row in [header] + body]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.insert(len(lines) - 1, "  ".join("-" * w for w in widths))
    return "\n".join(line.rstrip() for line in lines)


def main(args: argparse.Namespace) -> int:
    from mot_bench.data.specs import dataset_totals, describe_dataset, load_dataset

    if args.every < 1:
        raise ConfigError(f"--every must be >= 1, not {args.every}")
    if args.max_per_identity is not None and args.max_per_identity < 1:
        raise ConfigError(f"--max-per-identity must be >= 1, not {args.max_per_identity}")
    dataset = load_dataset(args.dataset, skip_bad=args.skip_bad)
    rows = describe_dataset(dataset)
    totals = dataset_totals(dataset, rows)
    report: dict[str, Any] = {"spec": dataset.spec, "kind": dataset.kind, "root": dataset.root,
                              "sequences": rows, "totals": totals, "skipped": dict(dataset.skipped)}
    if args.export_patches:
        from mot_bench.data.patches import extract_patches, save_patch_folder

        patches = extract_patches(dataset, every=args.every, max_per_identity_per_sequence=args.max_per_identity)
        if len(patches) == 0:
            raise ConfigError(f"dataset {dataset.spec!r} has no annotated sequence with frames: no patch to export")
        save_patch_folder(args.export_patches, patches)
        report["patches"] = {"dir": str(args.export_patches), "count": len(patches),
                             "identities": int(len(set(patches.pids.tolist())))}
    if args.json:
        print(json.dumps(report, indent=2, sort_keys=True))
        return 0
    print(f"dataset {dataset.spec} ({dataset.kind}): {totals['sequences']} sequences")
    print(format_table(rows, totals))
    for name, reason in dataset.skipped.items():
        print(f"skipped {name}: {reason}")
    if "patches" in report:
        p = report["patches"]
        print(f"wrote {p['count']} patches of {p['identities']} identities to {p['dir']}")
    return 0
