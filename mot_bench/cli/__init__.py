"""``mot-bench`` command line: one module per sub-command, each exposing ``register(subparsers)``.

Every user error (:class:`~mot_bench.errors.MotBenchError`) is printed as one line on stderr with a
non-zero exit code, and so is an OSError of the environment (disk full, read-only output folder: exit 1);
Ctrl-C prints "interrupted" and exits 130. Tracebacks are kept for real bugs.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from mot_bench import __version__
from mot_bench.errors import MotBenchError

# Sub-command modules, in the order ``--help`` lists them.
COMMANDS = ("run", "eval", "list", "data", "splits", "train", "detect", "export", "reid", "ood", "leaderboard", "report")

# Each command's one-line help, as its module's ``register`` gives it (tests/test_lazy_imports.py checks they
# agree): ``mot-bench --help`` lists every command and ``mot-bench X`` imports only X's module, so no command
# pays for the imports of the others. A command missing here is imported eagerly (correct, only slower).
SUMMARIES = {
    "run": "run a tracker over a dataset's protocol split and score it",
    "eval": "score result files against ground truth (MOTA, IDF1, HOTA, ...)",
    "list": "list trackers, detectors, OOD scorers and environments",
    "data": "load a dataset and describe its sequences",
    "splits": "list the split memberships of a dataset's folds",
    "train": "train a re-ID encoder (vMF, ArcFace, SimCLR) or the learned pedestrian detector on a protocol fold",
    "detect": "score a detector on a dataset split: AP@0.5, AP by height / visibility, precision, recall, fps",
    "export": "export a fold's learned detector to ONNX (for --detector onnx)",
    "reid": "score a re-ID encoder on long-term re-ID folds (mAP, Rank-1, Rank-20, mean direction)",
    "ood": "score an OOD scorer on OOD folds (AUC-PR with ID positive, AUROC, AUPR-OUT, FPR95)",
    "leaderboard": "show, update or check the leaderboard",
    "report": "an HTML or Markdown report (tables, plots, overlay GIF) of one or more run folders",
}
_ALL = object()


class _Parser(argparse.ArgumentParser):
    """argparse exits with 2 and a usage line on bad arguments; keep that, but one line of error only."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _command_of(argv: Sequence[str]) -> str | None:
    """The sub-command named on the command line: the first argument that is not an option (the top-level
    parser has only ``-h`` and ``--version``, which take no value)."""
    for arg in argv:
        if arg == "--":
            return None
        if not arg.startswith("-"):
            return arg
    return None


def build_parser(only: object = _ALL) -> argparse.ArgumentParser:
    """The full parser, or with ``only=NAME`` (``None``: no command) just that command's module imported and
    the others listed by their :data:`SUMMARIES` line."""
    parser = _Parser(
        prog="mot-bench",
        description="Benchmark harness for pedestrian tracking, re-identification and OOD detection from drones.",
    )
    parser.add_argument("--version", action="version", version=f"mot-bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        if only is not _ALL and name != only and name in SUMMARIES:
            sub.add_parser(name, help=SUMMARIES[name])
            continue
        module = importlib.import_module(f"mot_bench.cli.{name}_cmd")
        module.register(sub)
    return parser


def _run_local_ray_privately(argv: list[str], entry: bool) -> None:
    """A command that starts its own Ray runs again in a network namespace with only the loopback interface, so its
    unauthenticated services cannot be reached from outside (:func:`mot_bench.parallel.private_network_command`);
    where none can be made, one line says the local Ray listens on every interface while the command runs."""
    import os

    from mot_bench.parallel import PRIVATE_NETWORK_ENV, private_network_command

    if os.environ.get(PRIVATE_NETWORK_ENV):
        return
    command = private_network_command(argv) if entry else None  # a caller's own process cannot be moved
    if command is None:
        print("mot-bench: note: no private network namespace can be made here (unshare --net): the local Ray's "
              "services listen on every interface of this machine while the command runs", file=sys.stderr)
        return
    sys.stdout.flush()
    sys.stderr.flush()
    # Ray's own note that it found no external address to advertise is expected there: kept off the one-line output
    os.execvpe(command[0], command, {"RAY_BACKEND_LOG_LEVEL": "error", **os.environ, PRIVATE_NETWORK_ENV: "1"})


def main(argv: Sequence[str] | None = None) -> int:
    entry = argv is None  # the process's own command (the console script, python -m): it may be run again privately
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_command_of(argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if getattr(args, "executor", None) == "ray" and getattr(args, "address", None) is None:
        _run_local_ray_privately(argv, entry)  # returns only where no private network is made (said)
    try:
        return int(args.func(args) or 0)
    except MotBenchError as exc:
        print(f"mot-bench: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("mot-bench: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # disk full, read-only or missing output folder: the environment, not a bug
        where = f"{exc.filename}: " if exc.filename is not None else ""
        print(f"mot-bench: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    finally:
        from mot_bench.parallel import release_ray

        release_ray()  # the local Ray a command started lives as long as the command, not its process
