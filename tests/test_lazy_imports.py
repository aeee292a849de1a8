"""Commands import only what they use; environments register without mot_bench importing Gymnasium.

Measured in fresh interpreters (``python -X importtime`` lists every module a process imported), so a module
imported by an earlier test in this process cannot hide or fake anything.
"""
from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys

import pytest

from mot_bench import cli
from paths import FIXTURES

HEAVY = ("gymnasium", "scipy", "pandas", "torch", "motmetrics", "cv2", "matplotlib")
#: what a command that plays nothing and scores nothing must not load; and what scoring must not load
NOT_FOR_SCORING = ("gymnasium", "torch", "cv2", "matplotlib", "scipy.optimize")
MOTMETRICS_DATA = FIXTURES / "motmetrics" / "TUD-Campus"


def imported_modules(*args: str, code: str | None = None, full: bool = False) -> set[str]:
    """Top-level names (``full``: dotted names) of every module a fresh ``python -X importtime`` process imported."""
    cmd = [sys.executable, "-X", "importtime"] + (["-c", code] if code is not None else ["-m", "mot_bench", *args])
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode in (0, 2), proc.stderr[-2000:]
    names = set()
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            name = line.rsplit("|", 1)[1].strip()
            if name != "imported package":
                names.add(name if full else name.split(".")[0])
    assert "mot_bench" in names  # the parse found the import lines at all
    return names


def loaded(names: set[str], unwanted: tuple[str, ...]) -> set[str]:
    """The ``unwanted`` packages (or their submodules) among dotted module ``names``."""
    return {u for u in unwanted for n in names if n == u or n.startswith(u + ".")}


@pytest.mark.parametrize("args", [["--version"], ["--help"], []], ids=["version", "help", "no-args"])
def test_version_and_help_import_no_heavy_module(args: list[str]) -> None:
    assert not imported_modules(*args) & set(HEAVY)


@pytest.mark.parametrize("command", cli.COMMANDS)
def test_every_commands_help_imports_no_heavy_module(command: str) -> None:
    """``mot-bench X --help`` builds X's parser only: its defaults must not pull in torch, OpenCV, Gymnasium,
    pandas, py-motmetrics, SciPy (or matplotlib)."""
    assert not imported_modules(command, "--help") & set(HEAVY)


@pytest.mark.parametrize("kind", [None, "envs"])
def test_list_imports_no_heavy_module(kind: str | None) -> None:
    """Listing describes every plug-in and environment from their classes and the id table: nothing of OpenCV,
    torch, Gymnasium or SciPy is needed to do so (they load when a plug-in is built or an environment made)."""
    assert not imported_modules("list", *([kind] if kind else [])) & set(HEAVY)


def test_eval_imports_only_what_scoring_needs() -> None:
    """``mot-bench eval`` of a file: no environment (Gymnasium), no torch or OpenCV, no py-motmetrics or pandas
    (scoring is mot-bench's own, TrackEval's algorithm), and SciPy's assignment solver without ``scipy.optimize``
    (mot_bench.lsap)."""
    names = imported_modules("eval", "--gt", str(MOTMETRICS_DATA / "gt.txt"), "--results",
                             str(MOTMETRICS_DATA / "test.txt"), full=True)
    assert "mot_bench.metrics.clear" in names  # it did score
    assert not loaded(names, (*NOT_FOR_SCORING, "motmetrics", "pandas"))


def modules_at_exit(argv: list[str]) -> set[str]:
    """``sys.modules`` at the exit of a fresh process that ran ``mot-bench ARGV`` (its return code must be 0)."""
    code = ("import atexit, json, sys\n"
            "atexit.register(lambda: print('MODULES ' + json.dumps(sorted(sys.modules))))\n"
            "from mot_bench.cli import main\n"
            f"sys.exit(main({argv!r}))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (line,) = [x for x in proc.stdout.splitlines() if x.startswith("MODULES ")]
    return set(json.loads(line[len("MODULES "):]))


@pytest.mark.parametrize("tracker", ["iou", "sort"])
def test_an_iou_or_sort_run_imports_no_torch_and_no_scipy_optimize(tmp_path, tracker: str) -> None:
    """A run of a tracker without a network loads no torch; its assignment solver (SORT) and the scoring's come
    without scipy.optimize (mot_bench.lsap)."""
    names = modules_at_exit(["run", "--tracker", tracker, "--dataset", "synthetic:tiny", "--quiet",
                             "--output", str(tmp_path / tracker)])
    assert f"baselines.{tracker}" in names and "mot_bench.metrics.clear" in names  # it tracked and it scored
    assert not loaded(names, ("torch", "scipy.optimize", "matplotlib", "motmetrics", "pandas"))


def test_import_mot_bench_does_not_import_gymnasium() -> None:
    assert "gymnasium" not in imported_modules(code="import mot_bench")


def test_one_command_imports_only_its_module() -> None:
    code = ("import atexit, contextlib, io, sys\n"
            "atexit.register(lambda: print(sorted(m for m in sys.modules if m.startswith('mot_bench.cli.'))))\n"
            "from mot_bench.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main(['splits', '--help'])\n")  # --help leaves through SystemExit: atexit reports
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.stdout.strip().splitlines()[-1] == "['mot_bench.cli.splits_cmd']"


def test_summaries_match_each_command_module() -> None:
    """The lazy table lists every command with the help line its own module registers."""
    assert set(cli.SUMMARIES) == set(cli.COMMANDS)
    for name in cli.COMMANDS:
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(f"mot_bench.cli.{name}_cmd").register(sub)
        (action,) = sub._choices_actions
        assert (action.dest, action.help) == (name, cli.SUMMARIES[name])


def test_lazy_parser_lists_the_same_commands_as_the_full_one() -> None:
    assert cli.build_parser(only=None).format_help() == cli.build_parser().format_help()


def test_command_of() -> None:
    assert cli._command_of(["--version"]) is None
    assert cli._command_of(["run", "--tracker", "iou"]) == "run"
    assert cli._command_of(["-h", "eval"]) == "eval"
    assert cli._command_of(["--", "run"]) is None


ENV_CHECK = ("import gymnasium as gym\n"
             "env = gym.make({env_id!r}, dataset='synthetic:tiny', split='test', fold=0)\n"
             "obs, info = env.reset(seed=0)\n"
             "print(type(env.unwrapped).__name__, 'frame' in obs)\n")


@pytest.mark.parametrize("prelude, env_id, frames", [
    ("import mot_bench\n", "mot_bench/Tracking-v0", True),                      # mot_bench first
    ("import gymnasium, mot_bench\n", "mot_bench/TrackingNoFrames-v0", False),  # Gymnasium already imported
    ("", "mot_bench:mot_bench/Tracking-v0", True),                              # Gymnasium's module:id form
    ("import mot_bench.envs\n", "mot_bench/Tracking-v0", True),                 # the envs package directly
])
def test_environments_register_in_every_import_order(prelude: str, env_id: str, frames: bool) -> None:
    proc = subprocess.run([sys.executable, "-c", prelude + ENV_CHECK.format(env_id=env_id)],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["TrackingEnv", str(frames)]


def test_tracker_modules_import_no_solver_opencv_or_torch() -> None:
    """Importing the tracker modules (as listing them does) loads no scipy, OpenCV or torch: they load when used."""
    code = ("import baselines.iou, baselines.sort, baselines.bytetrack, baselines.viou, baselines.vmf, mot_bench.threads, "
            "baselines.tracktor, baselines.cmc")
    assert not imported_modules(code=code + "\nimport mot_bench") & {"scipy", "cv2", "torch", "gymnasium", "pandas"}


def test_the_action_check_and_the_scorer_import_no_gymnasium() -> None:
    """``mot-bench eval`` scores through metrics.scorer, which shares data.actions: neither needs Gymnasium."""
    assert "gymnasium" not in imported_modules(code="import mot_bench.data.actions, mot_bench.metrics.scorer")


def test_one_table_of_environment_ids() -> None:
    import mot_bench
    from mot_bench import envs

    assert set(envs.ENV_IDS) == set(mot_bench._ENVS)
