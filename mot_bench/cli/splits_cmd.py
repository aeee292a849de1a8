"""``mot-bench splits``: the memberships of the protocol's tracking, re-ID or OOD folds for a dataset."""
from __future__ import annotations

import argparse
import json
from typing import Any



def register(sub: argparse._SubParsersAction) -> None:
    from mot_bench.data.specs import DEFAULT_DATASET
    from mot_bench.data.splits import DEFAULT_PROTOCOL, PROTOCOLS, TASKS

    p = sub.add_parser(
        "splits",
        help="list the split memberships of a dataset's folds",
        description="List which videos (tracking) or (identity, day) tracklets (re-ID, OOD) each fold puts where.",
    )
    p.add_argument("--dataset", default=DEFAULT_DATASET, metavar="SPEC", help=f"dataset spec (default {DEFAULT_DATASET})")
    p.add_argument("--task", choices=TASKS, default="tracking", help="which folds (default tracking)")
    p.add_argument("--fold", default="all", metavar="K|all", help="fold number(s), e.g. 2 or 0,2, or 'all' (default)")
    p.add_argument("--protocol", choices=sorted(PROTOCOLS), default=DEFAULT_PROTOCOL, help="split protocol version")
    p.add_argument("--skip-bad", action="store_true", help="skip unreadable sequences instead of failing")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=main)


def _folds(text: str, count: int) -> list[int]:
    from mot_bench.protocol import fold_list

    return fold_list(text, count)


def _units(units: list[dict[str, Any]]) -> str:
    return ", ".join(f"{u['identity']}@{u['day']}" for u in units) or "-"


def main(args: argparse.Namespace) -> int:
    from mot_bench.data.specs import load_dataset
    from mot_bench.data.splits import fold_count, ood_split, reid_split, tracking_split

    dataset = load_dataset(args.dataset, skip_bad=args.skip_bad)
    folds = _folds(args.fold, fold_count(args.task, args.protocol, dataset))
    build = {"tracking": tracking_split, "reid": reid_split, "ood": ood_split}[args.task]
    splits = [build(dataset, k, args.protocol).as_dict() for k in folds]
    if args.json:
        print(json.dumps({"spec": dataset.spec, "task": args.task, "protocol": args.protocol, "folds": splits},
                         indent=2, sort_keys=True))
        return 0
    print(f"{args.task} splits of {dataset.spec} ({args.protocol}):")
    for split in splits:
        if args.task == "tracking":
            origin = " (official)" if split["official"] else ""
            print(f"fold {split['fold']}{origin}:")
            for part in ("learning", "validation", "test"):
                print(f"  {part} ({len(split[part])}): {', '.join(split[part])}")
        elif args.task == "reid":
            frac = split["fractions_rows"]
            print(f"fold {split['fold']}: rows learning {frac['learning']:.1%} / gallery {frac['gallery']:.1%} "
                  f"/ query {frac['query']:.1%}")
            for part in ("learning", "gallery", "query"):
                print(f"  {part} ({len(split[part])} tracklets): {_units(split[part])}")
        else:
            print(f"fold {split['fold']}: {len(split['id_identities'])} in-distribution, "
                  f"{len(split['ood_identities'])} OOD identities")
            print(f"  OOD identities: {', '.join(str(i) for i in split['ood_identities'])}")
            for part in ("learning", "gallery", "query", "ood"):
                print(f"  {part} ({len(split[part])} tracklets): {_units(split[part])}")
    return 0
