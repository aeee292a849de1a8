"""``mot-bench list``: every tracker, detector, OOD scorer and environment, one line each."""
from __future__ import annotations

import argparse

from mot_bench import plugins


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "list",
        help="list trackers, detectors, OOD scorers and environments",
        description="List the registered plug-ins (bundled and installed through entry points) and environments.",
    )
    p.add_argument("kind", nargs="?", choices=["trackers", "detectors", "ood_scorers", "envs"],
                   help="only this kind")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from mot_bench.envs import ENV_IDS

    kinds = [args.kind] if args.kind else ["trackers", "detectors", "ood_scorers", "envs"]
    for kind in kinds:
        print(f"{kind.replace('_', ' ')}:")
        if kind == "envs":
            rows = list(ENV_IDS.items())
        else:
            rows = [(name, f"{spec.summary()}  [{spec.origin}]") for name, spec in plugins.available(kind).items()]
        if not rows:
            print("  (none)")
        width = max((len(n) for n, _ in rows), default=0)
        for name, text in rows:
            print(f"  {name:<{width}}  {text}")
    return 0
