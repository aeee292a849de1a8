"""``mot-bench reid``: long-term re-identification scores of a trained encoder on re-ID folds.

Per fold: embed gallery and query (``reid_split``: different days), rank the gallery for each query the
standard way, report mAP, Rank-1, Rank-20 and the mean-direction accuracy (eq. 13; vMF only, "—" for
ArcFace as in the thesis), then the mean and std over folds.

``--model`` is a checkpoint folder (or its ``model.pt``), a folder holding ``fold<K>/`` checkpoints, or
``vmf`` / ``arcface`` / ``vmf_vos`` for the committed defaults under ``mot_bench/models/<name>/fold<K>/``. A checkpoint is
only scored on the fold it was trained on when the dataset is the same (any other fold's gallery/query
overlaps its training data).

A fold that fails stops the command; with ``--keep-going`` the other folds are scored, the means cover them
only, ``--json`` lists ``"failed": [{"fold": K, "reason": ...}]`` with ``"partial": true``, and the exit status
is 1.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from mot_bench.errors import ConfigError
from mot_bench.partial import ALLOW_PARTIAL_HELP, KEEP_GOING_HELP, exit_status, report
from mot_bench.reid.folds import evaluate_folds, parse_folds


from mot_bench.cli.options import add_executor_options, executor_of


def register(sub: argparse._SubParsersAction) -> None:
    from mot_bench.data.specs import DEFAULT_DATASET

    p = sub.add_parser(
        "reid",
        help="score a re-ID encoder on long-term re-ID folds (mAP, Rank-1, Rank-20, mean direction)",
        description="Evaluate a re-ID checkpoint on the gallery/query of re-ID folds; mean and std over folds.",
    )
    p.add_argument("--model", default="vmf", metavar="CHECKPOINT|vmf|arcface",
                   help="checkpoint folder, folder of fold<K>/ checkpoints, or a committed default (default vmf)")
    p.add_argument("--dataset", default=DEFAULT_DATASET, metavar="SPEC", help=f"dataset spec (default {DEFAULT_DATASET})")
    p.add_argument("--fold", default=None, metavar="K|all",
                   help="fold number(s), e.g. 2 or 0,2, or 'all' (default: the checkpoint's own fold, or all for per-fold checkpoints)")
    p.add_argument("--per-identity", type=int, default=None, metavar="N",
                   help="patches per identity and video (default: as in training)")
    p.add_argument("--device", default="cpu", help="cpu (default) or cuda")
    add_executor_options(p, "folds")
    p.add_argument("--json", action="store_true", help="print JSON (keys mAP, Rank-1, Rank-20, MeanDirection)")
    p.add_argument("--keep-going", action="store_true", help=KEEP_GOING_HELP.format(unit="fold"))
    p.add_argument("--allow-partial", action="store_true", help=ALLOW_PARTIAL_HELP.format(unit="fold"))
    p.add_argument("--plot", metavar="DIR", default=None,
                   help="also draw the embeddings of 7 query identities (3-D; PCA when D > 3) as DIR/embedding_fold<K>.png")
    p.add_argument("--figures", metavar="DIR", default=None,
                   help="instead of scoring: train 3-D vMF encoders on 7 identities of the fold's learning split and "
                   "draw thesis figure 11 (kappa 15) and figure 12 (kappa 1 vs 20) into DIR")
    p.add_argument("--figure-epochs", type=int, default=25, metavar="N", help="epochs of each figure model (default 25)")
    p.set_defaults(func=main)


def format_report(out: dict[str, Any]) -> str:
    from mot_bench.reid.evaluate import METRIC_KEYS, format_percent

    header = ["fold", "model", "mAP", "Rank-1", "Rank-20", "MeanDirection", "queries"]
    rows = [[str(r["fold"]), r["model"], *(format_percent(r[k]) for k in METRIC_KEYS), str(r["queries"])]
            for r in out["folds"]]
    if len(out["folds"]) > 1 or out.get("partial"):
        label = "partial mean" if out.get("partial") else "mean"  # a partial mean covers the folds that finished
        rows.append([label, "", *(format_percent(out[k]) for k in METRIC_KEYS), ""])
        rows.append(["std", "", *(format_percent(out["std"][k]) for k in METRIC_KEYS), ""])
    widths = [max(len(row[i]) for row in [header] + rows) for i in range(len(header))]
    lines = [f"long-term re-ID on {out['dataset']} with {out['model']} (gallery and query on different days)"]
    for j, row in enumerate([header] + rows):
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))).rstrip())
        if j == 0:
            lines.append("  ".join("-" * w for w in widths))
    same = [r["same_day"] for r in out["folds"] if r.get("same_day")]
    if same:
        lines.append("diagnostic, not the thesis protocol: same-day re-ID (query vs query, other videos): "
                     + ", ".join(f"fold {r['fold']} mAP {format_percent(r['same_day']['mAP'])} "
                                 f"Rank-1 {format_percent(r['same_day']['Rank-1'])}" for r in out["folds"]))
    return "\n".join(lines)


def figures(args: argparse.Namespace) -> int:
    from mot_bench.data.specs import load_dataset
    from mot_bench.reid.data import DEFAULT_PER_IDENTITY, fold_patches
    from mot_bench.reid.plots import make_figures

    if args.figure_epochs < 1:
        raise ConfigError(f"--figure-epochs must be >= 1, got {args.figure_epochs}")
    fold = 0 if args.fold in (None, "all") else parse_folds(args.fold, 5, [0])[0]
    parts = fold_patches(load_dataset(args.dataset), fold, per_identity=args.per_identity or DEFAULT_PER_IDENTITY)
    for path in make_figures(parts.learning, args.figures, epochs=args.figure_epochs):
        print(f"wrote {path}")
    return 0


def main(args: argparse.Namespace) -> int:
    if args.per_identity is not None and args.per_identity < 1:
        raise ConfigError(f"--per-identity must be >= 1, got {args.per_identity}")
    if args.figures:
        return figures(args)
    out = evaluate_folds(args.model, args.dataset, args.fold, args.per_identity, args.device, executor_of(args),
                         keep_going=args.keep_going or args.allow_partial)
    results = out.pop("_results")
    report(out["failed"], len(results) + len(out["failed"]), "fold")
    if args.plot:
        from mot_bench.reid.embed import load_encoder
        from mot_bench.reid.plots import plot_query_embeddings

        for r in results:
            q, pids = r["_embeddings"]
            encoder = load_encoder(Path(r["checkpoint"]), device=args.device)
            path = Path(args.plot) / f"embedding_fold{r['fold']}.png"
            plot_query_embeddings(q, pids, encoder, path, title=f"{r['model']} fold {r['fold']} on {out['dataset']}")
            if not args.json:
                print(f"wrote {path}")
    if args.json:
        print(json.dumps(out, indent=2, sort_keys=True))
    else:
        print(format_report(out))
    return exit_status(out["failed"], len(results) + len(out["failed"]), args.allow_partial)
