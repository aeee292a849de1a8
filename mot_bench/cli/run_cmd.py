"""``mot-bench run``: play a tracker through the protocol split and report the fixed metrics."""
from __future__ import annotations

import argparse
import json
import sys

from mot_bench.errors import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run a tracker over a dataset's protocol split and score it",
        description=(
            "Play a tracker through the environments of a dataset split, write MOTChallenge result files "
            "DIR/[foldK/]<seq>.txt, per-cell results, metrics.json and config.json (everything needed to "
            "reproduce the run), and print a metrics table per sequence and combined (mean and std over folds). "
            "Finished cells of an interrupted run in the same DIR with the same configuration are reused; a DIR "
            "holding a run of another configuration is refused unless --overwrite. A sequence whose tracker "
            "fails is reported (table row, stderr, --json 'failed') and the run goes on; the exit code is then 1 "
            "unless --allow-partial. Progress goes to stderr: a bar on a terminal, a status line every 10 s "
            "elsewhere ($MOT_BENCH_PROGRESS_INTERVAL seconds), none with --quiet."
        ),
    )
    p.add_argument("--tracker", required=True,
                   help="registered tracker name (see 'mot-bench list') or module:Class (a module in the current "
                        "folder is found as with python -m)")
    p.add_argument("--dataset", default="synthetic", help="dataset spec (default: synthetic, the embedded benchmark)")
    p.add_argument("--split", default=None,
                   help="learning | validation | test | all (protocol datasets; default: test). A dataset without "
                        "protocol folds plays every sequence: --split and --fold are refused there")
    p.add_argument("--fold", default=None, help="fold number(s), e.g. 2 or 0,2, or 'all' (protocol datasets; default 0)")
    p.add_argument("--detector", default=None,
                   help="detection source (default: file when every sequence has its detection file; oracle for "
                        "synthetic, P-DESTRE and VisDrone data, which have none; a MOT folder lacking det/det.txt "
                        "must ask for --detector oracle)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="tracker hyper-parameter")
    p.add_argument("--detector-param", action="append", default=[], metavar="NAME=VALUE",
                   help="detector hyper-parameter")
    p.add_argument("--seed", type=int, default=0, help="seed of the detector noise (default 0)")
    p.add_argument("--frame-budget", type=float, default=None, metavar="SECONDS",
                   help="fail a sequence whose tracker spends longer than this on one frame (default: no limit)")
    p.add_argument("--workers", type=int, default=1,
                   help="parallel worker processes (default 1); with --executor ray, the CPUs of a local Ray")
    p.add_argument("--executor", default="local", choices=["local", "ray"],
                   help="where cells run: local processes (default) or a Ray cluster (pip install 'mot-bench[ray]')")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (e.g. ray://head:10001 or auto); default: start a local Ray")
    p.add_argument("--output", "-o", default=None, metavar="DIR", help="output folder (default: runs/<tracker>)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the run in DIR, of this or another configuration (its cells and result files are "
                        "removed first; without it a run of the same configuration resumes)")
    p.add_argument("--allow-partial", action="store_true",
                   help="exit 0 when some (not all) sequences failed; the means are then over the others")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    p.add_argument("--skip-bad", action="store_true", help="skip unreadable videos instead of stopping")
    p.add_argument("--json", action="store_true",
                   help="print the combined metrics as one JSON object, with 'failed' (cell and reason each) and "
                        "'partial' (true when any cell failed)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from mot_bench.run import RunRequest, execute_run, format_run_table
    from mot_bench.progress import note

    if args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: must be >= 1")
    request = RunRequest(
        tracker=args.tracker,
        tracker_params=list(args.param),
        detector=args.detector,
        detector_params=list(args.detector_param),
        dataset=args.dataset,
        split=args.split,
        fold=args.fold,
        seed=args.seed,
        frame_budget=args.frame_budget,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        output=args.output,
        skip_bad=args.skip_bad,
        overwrite=args.overwrite,
    )
    outcome = execute_run(request, progress=not args.quiet)
    if args.json:
        json.dump(outcome.report_json(), sys.stdout, sort_keys=True)
        sys.stdout.write("\n")
    elif outcome.scored or not outcome.ok_cells():
        print(format_run_table(outcome))
        print(f"results written to {outcome.output}")
    else:  # a video without ground truth: what was made, never an empty table
        print(outcome.unscored_line())
    failed, total = outcome.failed_cells(), len(outcome.results)
    for res in failed:
        note(f"{res.cell.key} failed: {res.error}")
    if not failed:
        return 0
    if len(failed) == total:
        note(f"all {total} sequence(s) failed; nothing was scored")
        return 1
    accepted = "accepted by --allow-partial" if args.allow_partial else "exit 1; --allow-partial accepts this"
    note(f"{len(failed)} of {total} sequence(s) failed; the combined metrics are over the other "
         f"{total - len(failed)} only (partial, {accepted})")
    return 0 if args.allow_partial else 1
