"""``mot-bench leaderboard``: show, update (re-run) or check (regression test) the committed leaderboard."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mot_bench.cli.options import add_executor_options, executor_of


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "leaderboard",
        help="show, update or check the leaderboard",
        description=(
            "Without options, print the leaderboard tables. --update re-runs the methods declared in "
            "DIR/methods.json and rewrites their rows (the only way rows change). --check re-runs each method's "
            "check folds and fails with a per-metric diff when a result moved beyond its tolerance. --compare A B "
            "prints, per task holding both, A - B per fold, A's wins out of the folds and the mean difference with "
            "its 95 % paired t interval (mot_bench.leaderboard.compare says why t and not a bootstrap)."
        ),
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--update", action="store_true", help="re-run methods and rewrite their rows")
    mode.add_argument("--check", action="store_true", help="re-run the check folds and compare with the rows")
    mode.add_argument("--compare", nargs=2, metavar=("A", "B"), default=None,
                      help="paired comparison of two rows per task (a method name, TASK/NAME, or the plug-in of "
                           "exactly one row)")
    p.add_argument("--metric", default=None, help="--compare: the metric (default: each task's first column)")
    p.add_argument("--json", action="store_true", help="print all rows (or, with --compare, the comparisons) as JSON")
    mode.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    p.add_argument("--method", default=None, help="only this declared method (NAME, or TASK/NAME when several tasks declare NAME), or a whole TASK")
    p.add_argument("--leaderboard", type=Path, default=None, metavar="DIR",
                   help="board folder holding methods.json (default: the committed board installed with the "
                        "package, i.e. the checkout's leaderboards/; --update into an installed copy is refused)")
    p.add_argument("--readme", type=Path, default=None,
                   help="README whose generated section --update refreshes (default: the checkout's README.md "
                        "when updating the committed board, if it has markers)")
    add_executor_options(p, "each method's cells or folds (--update and --check)")
    p.add_argument("--keep-going", action="store_true",
                   help="--update/--check: go on when a method fails (its committed row is kept), list the failures, "
                   "exit 1; default: stop at the first failure")
    p.add_argument("--allow-partial", action="store_true",
                   help="--update: go on as --keep-going does, and exit 0 when some (not all) methods failed")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from mot_bench import leaderboard as lb

    from mot_bench.partial import exit_status, report

    from mot_bench.errors import ConfigError

    if args.metric is not None and args.compare is None:
        raise ConfigError("--metric: only with --compare A B")
    if args.json and (args.update or args.check or args.markdown):
        raise ConfigError("--json: shows the rows, or --compare's comparisons; not with --update, --check or --markdown")
    board = lb.resolve_board(args.leaderboard, writing=args.update)
    if args.compare is not None:
        return _compare(board, *args.compare, args.metric, args.json)
    log = lambda msg: print(msg, file=sys.stderr)  # noqa: E731
    allow = getattr(args, "allow_partial", False)
    failed: list[dict] | None = [] if getattr(args, "keep_going", False) or allow else None
    if args.update:
        rows = lb.update(board, args.method, executor_of(args), log=log, failed=failed)
        readme = lb.readme_for(board, args.readme)
        refreshed = lb.update_readme(board, readme) if readme is not None else False
        for data in lb.all_boards(board):
            print(lb.render_terminal(data))
            print()
        print(f"updated {len(rows)} row(s) in {board}" + (f"; refreshed {readme}" if refreshed else ""))
        if failed:
            report(failed, len(rows) + len(failed), "method")
        return exit_status(failed or [], len(rows) + len(failed or []), allow)
    if args.check:
        problems = lb.check(board, args.method, executor_of(args), log=log, failed=failed)
        if problems:
            print(f"leaderboard check FAILED ({len(problems)} difference(s)):")
            for line in problems:
                print(f"  {line}")
            print("if the change is intended, run 'mot-bench leaderboard --update' and say why in the commit")
            return 1
        print("leaderboard check passed: every checked result matches its committed row")
        return 0
    if args.json:
        json.dump(lb.json_rows(board), sys.stdout, indent=1, sort_keys=True)
        sys.stdout.write("\n")
        return 0
    boards = lb.all_boards(board)
    if not boards:
        print(f"no leaderboard rows in {board}")
        return 0
    for data in boards:
        print(lb.render_markdown(data) if args.markdown else lb.render_terminal(data))
        print()
    return 0


def _compare(board: Path, a: str, b: str, metric: str | None, as_json: bool) -> int:
    from mot_bench import leaderboard as lb
    from mot_bench.errors import ConfigError
    from mot_bench.leaderboard import compare

    comparisons = compare.compare(lb.all_boards(board), a, b, metric)
    unscored = [c for c in comparisons if c.n == 0]
    if len(unscored) == len(comparisons):
        raise ConfigError(f"--metric {comparisons[0].metric!r}: no fold of {a!r} and {b!r} has it in common")
    if as_json:
        json.dump([compare.as_json(c) for c in comparisons], sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    print("\n\n".join(compare.render(c) for c in comparisons))
    return 0
