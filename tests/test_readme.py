"""Every code block of README.md is executed, so the snippets cannot rot.

How each block runs; the substitutions listed here are the only differences from the README's text:

- ``python`` blocks run as written in a fresh folder (the environment block plays ``synthetic:tiny`` itself). A
  block defining a tracker is also saved as the module its ``toml`` block names (``my_package.py``) and played by
  ``mot-bench run --tracker my_package:MyTracker --param threshold=0.3``, as the README's text says (a tracker that
  declares ``detector_methods`` with ``--detector centernet``, the detector the README names for it).
- ``toml`` blocks: their entry points become an installed distribution's ``entry_points.txt`` beside that module,
  and ``mot-bench list`` (a fresh process) must list every name.
- ``bash`` blocks: each line is a command (``#`` comments dropped, ``&&`` chains run in order). ``mot-bench ...``
  runs through the CLI in a fresh folder and must exit 0, with:
    * ``--dataset synthetic:tiny`` added where the command takes ``--dataset`` and names none (the README's main
      job on the full benchmark takes minutes; the "Set-up" section gives the measured time);
    * ``ood`` / ``reid`` with a committed model name (``vmf``, ``vmf_vos``, ``arcface``) or no ``--model``: vMF+VOS
      encoders trained 1 epoch on synthetic:tiny for every fold (the committed ones are trained on ``synthetic``'s
      identities, which tiny does not have); one-dataset runs get an OOD-protocol encoder, as the README says.
      The committed checkpoint of every fold the command names must exist, or the test fails;
    * ``/data/cuhk03-np`` (a user's data folder): synthetic:tiny's street patch set, a CUHK03-NP folder.
    * ``train`` without ``--epochs``: ``--epochs 1`` (one epoch of the README's schedule on synthetic:tiny; the
      detector's 24 take minutes, and ~12x longer on a CPU that only emulates bfloat16);
    * ``video:flight.mp4`` (a user's video): ``flight.mp4`` is written first from synthetic:tiny's first video
      (its first 30 frames, MPEG-4); ``model=my_yolo.onnx`` (a user's ONNX detector): the committed fold-0
      detector exported to that file by ``mot-bench export`` (YOLO layouts are tested in test_onnx_detector.py).
  ``pip install ...``, ``python -m pytest``, ``ray start`` and commands naming a user's cluster (``HEAD_IP``) are not
  run here (tests/test_cluster.py runs the cluster's commands on a real two-node cluster): ``.ci/run`` installs the project on a clean clone
  and runs the README's test command verbatim (and running the suite inside itself would recurse).

A block or command this file cannot run fails its test with the README line: add its handling here.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

from mot_bench.cli import main
from paths import REPO

README = REPO / "README.md"
TINY = "synthetic:tiny"
COMMITTED_MODELS = {"vmf", "vmf_vos", "arcface"}
DEFAULT_MODEL = {"ood": "vmf_vos", "reid": "vmf"}  # the commands' --model defaults
TRAIN = ["--epochs", "1", "--per-identity", "3", "--batch-size", "16", "--threads", "1", "--no-progress",
         "--no-validation", "--dataset", TINY]
NOT_RUN = {
    "pip": "installing is what .ci/run does on a clean clone before anything else",
    "python -m pytest": ".ci/run runs the README's test command verbatim; inside the suite it would recurse",
    "ray start": "a node of a user's cluster; tests/test_cluster.py makes a real two-node cluster with these commands",
}
#: a command naming one of these runs against a user's cluster: tests/test_cluster.py runs such commands on its own
NOT_RUN_IF_NAMING = {"HEAD_IP": "the cluster of the block's ray start lines; tests/test_cluster.py runs run, detect, train, "
                                "reid and leaderboard against a real two-node cluster"}


@dataclass
class Block:
    line: int  # 1-based line of the opening fence
    lang: str
    text: str
    marker: str  # the <!-- ... --> comment just above the fence, if any

    @property
    def name(self) -> str:
        return f"README.md:{self.line}-{self.lang}" + (f"-{self.marker}" if self.marker else "")


def readme_blocks() -> list[Block]:
    lines = README.read_text(encoding="utf-8").splitlines()
    blocks, k = [], 0
    while k < len(lines):
        fence = re.match(r"^```(\w*)\s*$", lines[k])
        if fence and fence.group(1):
            end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
            above = lines[k - 1].strip() if k else ""
            marker = above[4:-3].strip() if above.startswith("<!--") and above.endswith("-->") else ""
            blocks.append(Block(k + 1, fence.group(1), "\n".join(lines[k + 1:end]) + "\n", marker))
            k = end
        k += 1
    return blocks


BLOCKS = readme_blocks()


def test_the_readme_has_the_blocks_this_file_runs() -> None:
    langs = [b.lang for b in BLOCKS]
    assert langs.count("bash") >= 3 and langs.count("python") >= 2 and "toml" in langs
    assert {b.marker for b in BLOCKS} >= {"main-command", "test-command"}
    unknown = [b.name for b in BLOCKS if b.lang not in ("bash", "python", "toml")]
    assert not unknown, f"README blocks in a language tests/test_readme.py does not run: {unknown}"


# --- what the commands need on synthetic:tiny ---------------------------------------------------------------

@pytest.fixture(scope="module")
def models(cache, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Encoders trained 1 epoch on synthetic:tiny: vMF+VOS per re-ID fold, and one OOD-protocol fold 0."""
    from mot_bench.data.splits import fold_count

    root = tmp_path_factory.mktemp("models")
    for fold in range(fold_count("reid")):
        assert main(["train", "--vos", "--fold", str(fold), "--out", str(root / "reid" / f"fold{fold}"), *TRAIN]) == 0
    assert main(["train", "--vos", "--protocol", "ood", "--fold", "0", "--out", str(root / "ood" / "fold0"),
                 *TRAIN]) == 0
    return {"two-dataset": root / "reid", "one-dataset": root / "ood"}


def _takes(command: str, option: str, capsys: pytest.CaptureFixture) -> bool:
    with pytest.raises(SystemExit):
        main([command, "--help"])
    return option in capsys.readouterr().out


def _check_committed(name: str, setting: str, folds: str) -> None:
    """What the model substitution replaces must exist: the committed checkpoint of every fold the command names."""
    from mot_bench.data.splits import fold_count
    from mot_bench.reid.embed import default_checkpoint

    numbers = range(fold_count("reid")) if folds == "all" else [int(f) for f in folds.split(",")]
    for fold in numbers:
        default_checkpoint(name, fold, "ood" if setting == "one-dataset" else "reid")  # CheckpointError if absent


def _write_flight_video(path: Path, frames: int = 30) -> None:
    """A user's drone video stand-in: the first frames of synthetic:tiny's first video, as an MPEG-4 file."""
    import cv2

    from mot_bench.data.specs import load_dataset

    seq = next(iter(load_dataset(TINY)))
    first = seq.frame(1)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (first.shape[1], first.shape[0]))
    assert writer.isOpened(), "OpenCV cannot write MPEG-4 here"
    for t in range(1, min(frames, seq.info.length) + 1):
        writer.write(cv2.cvtColor(seq.frame(t), cv2.COLOR_RGB2BGR))
    writer.release()


def substitute(argv: list[str], models: Callable[[], dict[str, Path]], capsys: pytest.CaptureFixture) -> list[str]:
    """The documented substitutions (module docstring) applied to one ``mot-bench`` command's arguments."""
    from mot_bench.data.specs import load_dataset

    out = list(argv)
    if "video:flight.mp4" in out and not Path("flight.mp4").exists():
        _write_flight_video(Path("flight.mp4"))
    if "model=my_yolo.onnx" in out and not Path("my_yolo.onnx").exists():
        assert main(["export", "--fold", "0", "--out", "my_yolo.onnx"]) == 0
    if "/data/cuhk03-np" in out:
        out[out.index("/data/cuhk03-np")] = load_dataset(TINY).meta["ood_patch_root"]
    if out[0] in ("ood", "reid"):
        setting = out[out.index("--setting") + 1] if "--setting" in out else "two-dataset"
        name = out[out.index("--model") + 1] if "--model" in out else DEFAULT_MODEL[out[0]]
        if name in COMMITTED_MODELS:
            _check_committed(name, setting, out[out.index("--fold") + 1] if "--fold" in out else "0")
            if "--model" not in out:
                out += ["--model", name]
            out[out.index("--model") + 1] = str(models()[setting])
    if "--dataset" not in out and _takes(out[0], "--dataset", capsys):
        out += ["--dataset", TINY]
    if out[0] == "train" and "--epochs" not in out:
        out += ["--epochs", "1"]  # the schedule is the README's; its length (24 detector epochs) is not the point here
    return out


def run_shell_line(line: str, block: Block, models: Callable[[], dict[str, Path]],
                   capsys: pytest.CaptureFixture) -> list[str]:
    """Run one README command line (an ``&&`` chain); returns the parts not run, with the reason."""
    skipped = []
    tokens = shlex.split(line, comments=True)
    chain: list[list[str]] = [[]]
    for token in tokens:
        if token == "&&":
            chain.append([])
        elif token in ("|", ";", "||", ">", "<"):
            pytest.fail(f"{block.name}: {line!r}: shell operator {token!r} is not handled by tests/test_readme.py")
        else:
            chain[-1].append(token)
    for command in (c for c in chain if c):
        text = " ".join(command)
        reason = next((why for start, why in NOT_RUN.items() if text.startswith(start)), None) or next(
            (why for name, why in NOT_RUN_IF_NAMING.items() if name in text), None)
        if reason:
            skipped.append(f"{text!r}: {reason}")
            continue
        if command[0] != "mot-bench":
            pytest.fail(f"{block.name}: {text!r}: tests/test_readme.py does not know how to run {command[0]!r}")
        argv = substitute(command[1:], models, capsys)
        code = main(argv)
        captured = capsys.readouterr()
        assert code == 0, f"{block.name}: {text!r} (run as mot-bench {' '.join(argv)}) exited {code}: {captured.err}"
    return skipped


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.lang == "bash"], ids=lambda b: b.name)
def test_shell_block(block: Block, cache, request, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    models = lambda: request.getfixturevalue("models")  # noqa: E731 - trained only for blocks that need them
    lines, joined = [], ""
    for raw in block.text.splitlines():
        joined += raw.rstrip("\\") + " " if raw.rstrip().endswith("\\") else raw
        if not raw.rstrip().endswith("\\"):
            lines.append(joined)
            joined = ""
    skipped = []
    ran = 0
    for line in (ln for ln in lines if ln.strip() and not ln.strip().startswith("#")):
        parts = run_shell_line(line, block, models, capsys)
        skipped += parts
        ran += len([t for t in shlex.split(line, comments=True) if t == "&&"]) + 1 - len(parts)
    if not ran:
        pytest.skip("; ".join(skipped))


# --- Python and TOML blocks ---------------------------------------------------------------------------------

def _defines(block: Block, name: str) -> bool:
    return re.search(rf"^class {name}\b", block.text, re.M) is not None


def _entry_points(block: Block) -> dict[str, dict[str, str]]:
    return tomllib.loads(block.text)["project"]["entry-points"]


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.lang == "python"], ids=lambda b: b.name)
def test_python_block(block: Block, cache, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "readme_block"}
    exec(compile(block.text, block.name, "exec"), namespace)  # the README's own code, as written
    if "episode_return" in namespace:  # the environment block: the identity its comment states
        assert namespace["info"]["metrics"]["MOTA"] == pytest.approx(1 + namespace["episode_return"], abs=1e-9)
    from mot_bench.tracker import Tracker

    trackers = [k for k, v in namespace.items() if isinstance(v, type) and issubclass(v, Tracker)
                and v.__module__ == "readme_block"]  # the block's own classes, not those it imports
    for cls in trackers:
        # played the way the README's text runs it unregistered: module:Class from the module its toml names
        targets = [v for b in BLOCKS if b.lang == "toml" for group in _entry_points(b).values()
                   for v in group.values() if v.endswith(f":{cls}")]
        module = targets[0].partition(":")[0] if targets else f"readme_{cls.lower()}"  # one module per class
        (tmp_path / f"{module}.py").write_text(block.text, encoding="utf-8")
        monkeypatch.syspath_prepend(str(tmp_path))
        argv = ["run", "--tracker", f"{module}:{cls}", "--dataset", TINY, "--output", str(tmp_path / "run")]
        argv += ["--param", "threshold=0.3"] if "threshold" in block.text else []
        # a tracker calling a detector capability runs with the learned detector, which has it (the README says so)
        argv += ["--detector", "centernet"] if getattr(namespace[cls], "detector_methods", ()) else []
        assert main(argv) == 0, capsys.readouterr().err
        assert (tmp_path / "run" / "metrics.json").is_file()


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.lang == "toml"], ids=lambda b: b.name)
def test_toml_block_registers_its_plugins(block: Block, tmp_path: Path) -> None:
    """The entry points, installed as a real distribution's metadata beside their module, show in mot-bench list."""
    groups = _entry_points(block)
    site = tmp_path / "site"
    info = site / "readme_plugins-0.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: readme-plugins\nVersion: 0.0\n")
    (info / "entry_points.txt").write_text(
        "".join(f"[{g}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) + "\n" for g, eps in groups.items()))
    for eps in groups.values():
        for value in eps.values():
            module, _, cls = value.partition(":")
            source = next((b for b in BLOCKS if b.lang == "python" and _defines(b, cls)), None)
            assert source is not None, f"{block.name}: no README python block defines {cls}"
            (site / f"{module}.py").write_text(source.text, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
    for group, eps in groups.items():
        assert group.startswith("mot_bench."), f"{block.name}: {group} is not a mot-bench plug-in group"
        kind = group.removeprefix("mot_bench.")
        done = subprocess.run([sys.executable, "-m", "mot_bench", "list", kind], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        for name in eps:
            line = next((ln for ln in done.stdout.splitlines() if ln.split()[:1] == [name]), None)
            assert line is not None, f"{block.name}: 'mot-bench list {kind}' does not show {name}:\n{done.stdout}"
            assert "cannot load" not in line, line


def test_every_stated_time_is_a_measured_one() -> None:
    """A duration in the README sits in a paragraph that says it was measured (and where): never a guess."""
    paragraphs = re.split(r"\n\s*\n", README.read_text(encoding="utf-8"))
    times = [(m.group(0), p) for p in paragraphs for m in re.finditer(r"\b\d+(\.\d+)? ?(s|min|seconds|minutes)\b", p)]
    assert times  # the set-up times are stated
    unmeasured = [t for t, p in times if not re.search(r"[Mm]easured|machine above", p)]
    assert not unmeasured, f"times in README.md without a measurement: {unmeasured}"
