"""Command-line options shared by the commands that have independent pieces of work (``--executor``, ``--address``,
``--workers``), parsed once into a :class:`mot_bench.parallel.Executor`."""
from __future__ import annotations

import argparse

from mot_bench.parallel import EXECUTORS, Executor


def add_executor_options(p: argparse.ArgumentParser, pieces: str) -> None:
    """``--workers N``, ``--executor local|ray``, ``--address`` for a command whose ``pieces`` (e.g. "folds") run in
    parallel; the results equal a sequential run's."""
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help=f"{pieces} at once: N local processes (default 1, this process); with --executor ray, the CPUs "
                        "of a local Ray. The numbers equal a sequential run's")
    p.add_argument("--executor", default="local", choices=list(EXECUTORS),
                   help=f"where {pieces} run: local processes (default) or Ray tasks (pip install 'mot-bench[ray]')")
    p.add_argument("--address", default=None, metavar="HOST:PORT",
                   help="Ray cluster address (HOST:PORT, ray://HOST:10001 or auto) for --executor ray; default: a "
                        "local Ray on this machine only (README: Run on a cluster)")


def executor_of(args: argparse.Namespace) -> Executor:
    """The executor the options ask for; a bad combination is one line (exit 2)."""
    return Executor(args.executor, args.workers, args.address)
