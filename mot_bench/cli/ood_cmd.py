"""``mot-bench ood``: out-of-distribution detection scores of a scorer + model on OOD folds (thesis tables 6, 7).

In-distribution is the POSITIVE class. Metrics: AUC-PR (the thesis metric; average precision as
scikit-learn defines it), AUROC, AUPR-OUT (OOD positive) and FPR95 (share of OOD samples accepted as ID at
the threshold that accepts 95 % of the ID samples; lower is better). ``--out DIR`` writes ``config.json`` +
``ood.json`` for ``mot-bench report``; ``--plot DIR`` draws the PR curves and the confusion matrix.
A failing fold stops the command; with ``--keep-going`` the others are scored, the means cover them only,
the JSON lists ``"failed": [{"fold": K, "reason": ...}]`` with ``"partial": true`` and the exit status is 1.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from mot_bench.errors import ConfigError
from mot_bench.partial import ALLOW_PARTIAL_HELP, KEEP_GOING_HELP, exit_status, report


from mot_bench.cli.options import add_executor_options, executor_of


def register(sub: argparse._SubParsersAction) -> None:
    from mot_bench.data.specs import DEFAULT_DATASET
    from mot_bench.ood.evaluate import DEFAULT_MODEL

    p = sub.add_parser(
        "ood",
        help="score an OOD scorer on OOD folds (AUC-PR with ID positive, AUROC, AUPR-OUT, FPR95)",
        description="Fit an OOD scorer on a fold's learning embeddings and score the fold's in-distribution test "
        "patches against OOD patches. ID is the positive class; FPR95 is the fraction of OOD samples accepted "
        "when 95% of the ID samples are accepted.",
    )
    p.add_argument("--scorer", required=True, metavar="NAME",
                   help="OOD scorer: vos, msp, energy, maxcos, mahalanobis, knn (see 'mot-bench list ood_scorers') "
                   "or module:Class")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="scorer parameter (repeatable)")
    p.add_argument("--model", default=DEFAULT_MODEL, metavar="CHECKPOINT|vmf|vmf_vos|arcface",
                   help=f"checkpoint folder, folder of fold<K>/ checkpoints, or a committed default (default "
                   f"{DEFAULT_MODEL}; one-dataset defaults are the OOD-protocol models mot_bench/models/ood/<name>)")
    p.add_argument("--setting", default="two-dataset", choices=("two-dataset", "one-dataset"),
                   help="two-dataset: OOD = a second acquisition; one-dataset: 30%% of the identities held out "
                   "(default two-dataset)")
    p.add_argument("--dataset", default=DEFAULT_DATASET, metavar="SPEC", help=f"dataset spec (default {DEFAULT_DATASET})")
    p.add_argument("--fold", default=None, metavar="K|all", help="fold number(s), e.g. 2 or 0,2, or 'all' (default 0)")
    p.add_argument("--ood-data", default=None, metavar="DIR",
                   help="two-dataset OOD patches: a CUHK03-NP folder (default: the dataset's second acquisition)")
    p.add_argument("--threshold", type=float, default=None, metavar="T",
                   help="confusion-matrix threshold (score >= T: ID; default: the score accepting 95%% of ID)")
    p.add_argument("--per-identity", type=int, default=None, metavar="N",
                   help="patches per identity and video (default: as in training)")
    p.add_argument("--device", default="cpu", help="cpu (default) or cuda")
    p.add_argument("--plot", metavar="DIR", default=None, help="write DIR/ood_pr.png and DIR/ood_confusion.png")
    p.add_argument("--out", metavar="DIR", default=None, help="write DIR/config.json + DIR/ood.json (for mot-bench report)")
    add_executor_options(p, "folds")
    p.add_argument("--json", action="store_true", help="print the ood.json dict (keys AUC-PR, AUROC, AUPR-OUT, FPR95)")
    p.add_argument("--keep-going", action="store_true", help=KEEP_GOING_HELP.format(unit="fold"))
    p.add_argument("--allow-partial", action="store_true", help=ALLOW_PARTIAL_HELP.format(unit="fold"))
    p.set_defaults(func=main)


def _config(args: argparse.Namespace, out: dict[str, Any]) -> dict[str, Any]:
    from mot_bench.protocol import DEFAULT_PROTOCOL
    from mot_bench.provenance import code_version, library_versions

    return {
        "run": {"task": "ood", "scorer": out["scorer"], "scorer_params": out["params"], "model": out["model"],
                "setting": out["setting"], "dataset": out["dataset"], "protocol": DEFAULT_PROTOCOL,
                "folds": sorted(int(k) for k in out["folds"]), "ood_data": args.ood_data,
                "threshold": args.threshold, "per_identity": args.per_identity},
        "code_version": code_version(),
        "libraries": library_versions(),
    }


def main(args: argparse.Namespace) -> int:
    from mot_bench.io import write_json_atomic
    from mot_bench.ood.evaluate import evaluate, format_report, ood_json

    if args.per_identity is not None and args.per_identity < 1:
        raise ConfigError(f"--per-identity must be >= 1, got {args.per_identity}")
    out = evaluate(args.scorer, args.dataset, args.model, args.setting, args.fold, args.param, args.ood_data,
                   args.threshold, args.per_identity, args.device, executor_of(args), keep_going=args.keep_going or args.allow_partial)
    report(out["failed"], len(out["folds"]) + len(out["failed"]), "fold")
    result = ood_json(out)
    written: list[Path] = []
    if args.out:
        folder = Path(args.out)
        write_json_atomic(folder / "config.json", _config(args, out))
        write_json_atomic(folder / "ood.json", result)
        written += [folder / "config.json", folder / "ood.json"]
    if args.plot and out["folds"]:
        from mot_bench.ood.plots import write_plots

        written += write_plots(out, args.plot)
    if args.json:
        print(json.dumps(result, indent=2, sort_keys=True))
    else:
        print(format_report(out))
        for path in written:
            print(f"wrote {path}")
    return exit_status(out["failed"], len(out["folds"]) + len(out["failed"]), args.allow_partial)
