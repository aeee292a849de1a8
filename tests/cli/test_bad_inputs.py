"""Inventory of bad inputs per entry point (issue #9): each row is one bad input, the exit code and the
one-line message the CLI promises for it.

Every case runs ``mot_bench.cli.main(argv)`` in-process on tiny data generated in ``tmp_path``; a few also
run through a real ``python -m mot_bench.cli`` process. User errors exit 2 with exactly one stderr line
``mot-bench[ <cmd>]: error: ...`` and no traceback. Plug-in faults at run time are not user errors of the
run: the cell fails with a reason (printed as ``FAILED: ...`` in the table), the other cells go on, and the
exit code is 1 when no cell succeeded.

Bad inputs already covered by other test files (not repeated here):
- tests/cli/test_run_cli.py: unknown tracker / detector, unknown or badly typed ``--param``, ``--fold 12``,
  ``--split train``, unknown dataset kind, ``--workers 0``, missing ``mot:`` path (console script),
  a tracker raising in ``update``.
- tests/test_plugins.py: faulty trackers (raising, wrongly shaped, NaN), per-frame budget, bad params.
- tests/data/test_mot_format.py, test_pdestre.py, test_visdrone.py, test_video.py, test_specs.py: the parsers'
  line-level malformations, missing / empty / binary files, corrupt and truncated videos, bad specs.
- tests/reid/test_reid_train.py: checkpoints (missing, corrupt, truncated, other kind, other format version,
  other architecture, pickles) at ``load_model`` level; tests/leaderboard/test_leaderboard.py: corrupt board files.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from mot_bench.cli import main
from mot_bench.tracker import TrackUpdate
from paths import REPO, TESTS

HERE = Path(__file__).resolve().parent  # this module's folder: its plug-in classes are imported by name

ROOT = REPO
SEQINFO = "[Sequence]\nname={name}\nimDir=img1\nframeRate=10\nseqLength=3\nimWidth=64\nimHeight=48\n"
GT = "1,1,1,1,10,10,1,1,1\n2,1,2,1,10,10,1,1,1\n3,1,3,1,10,10,1,1,1\n"
DET = "1,-1,1,1,10,10,0.9\n2,-1,2,1,10,10,0.9\n3,-1,3,1,10,10,0.9\n"
RESULTS = "1,1,1,1,10,10,1\n2,1,2,1,10,10,1\n"
PDESTRE_ROW = "1,1,10,20,30,40" + ",-1" * 19 + "\n"
VISDRONE_GT = "1,1,10,20,30,40,1,1,0,0\n"
LATIN1_GT = GT.encode() + "# café\n".encode("latin-1")
BROKEN_GT = "1,1,1,1,10,10,1,1,1\nbroken\n"
IMPORT_RAISES = 'raise ImportError("needs libfoo")'


# --- tiny data ---------------------------------------------------------------------------------------------

def write(path: Path, content: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def mot_root(tmp: Path, names: tuple[str, ...] = ("S1",), gt: str | bytes = GT, det: str = DET,
             seqinfo: str | None = SEQINFO) -> Path:
    """A MOTChallenge split: ``root/<name>/{seqinfo.ini, gt/gt.txt, det/det.txt}`` (no images)."""
    root = tmp / "mot"
    for name in names:
        if seqinfo is not None:
            write(root / name / "seqinfo.ini", seqinfo.format(name=name))
        write(root / name / "gt" / "gt.txt", gt)
        write(root / name / "det" / "det.txt", det)
    return root


def video_file(tmp: Path, frames: int = 3, size: tuple[int, int] = (32, 24), name: str = "clip.avi") -> Path:
    import cv2

    path = tmp / name
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, size)
    for t in range(frames):
        frame = np.zeros((size[1], size[0], 3), np.uint8)
        frame[:, (3 * t) % size[0]:] = 120 + t  # every frame differs (MJPG frames of equal size)
        writer.write(frame)
    writer.release()
    return path


def truncated_video(tmp: Path) -> Path:
    """A 30-frame video cut in half: the header still claims 30 frames (the HOG detector needs 64x128)."""
    full = video_file(tmp, frames=30, size=(160, 160), name="full.avi")
    cut = tmp / "cut.avi"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    return cut


def board(tmp: Path, methods: object, rows: object | None = None) -> Path:
    folder = tmp / "board"
    write(folder / "methods.json", methods if isinstance(methods, str) else json.dumps(methods))
    if rows is not None:
        write(folder / "synthetic-tiny" / "pdestre-v1" / "tracking.json", json.dumps(rows))
    return folder


def checkpoint(tmp: Path, weights: bytes | None = None, edit: Callable[[dict], None] | None = None) -> Path:
    """A copy of the committed vMF fold-0 encoder, optionally with other weights or an edited config."""
    src = ROOT / "mot_bench" / "models" / "vmf" / "fold0"
    if not (src / "model.pt").is_file():
        pytest.skip("committed vMF checkpoint not available")
    dst = tmp / "ckpt"
    write(dst / "model.pt", weights if weights is not None else (src / "model.pt").read_bytes())
    config = json.loads((src / "config.json").read_text())
    if edit is not None:
        edit(config)
    write(dst / "config.json", json.dumps(config))
    return dst


def run_mot(tmp: Path, tracker: str, *extra: str, names: tuple[str, ...] = ("S1",)) -> list[str]:
    return ["run", "--tracker", tracker, "--dataset", f"mot:{mot_root(tmp, names)}", "--output", str(tmp / "out"),
            *extra]


# --- faulty tracker plug-ins (referenced as test_bad_inputs:<Class>) -----------------------------------------

class EchoTracker:
    """Every detection becomes a track with the id of its row in the frame (ids 1..N)."""

    def reset(self, info):
        self.info = info

    def update(self, detections, frame):
        return np.column_stack([np.arange(1, len(detections) + 1), detections[:, :4]])

    def finish(self):
        return None


class NoUpdateTracker:
    """Missing method: has reset and finish but no update."""

    def reset(self, info):
        pass

    def finish(self):
        return None


class ResetRaises(EchoTracker):
    def reset(self, info):
        raise KeyError("no calibration for this camera")


class FinishRaises(EchoTracker):
    def finish(self):
        raise ZeroDivisionError("empty track")


class StringTracker(EchoTracker):
    def update(self, detections, frame):
        return [["one", "1", "1", "10", "10"]]


class FractionalIds(EchoTracker):
    def update(self, detections, frame):
        out = super().update(detections, frame)
        out[:, 0] += 0.5
        return out


class DictTracker(EchoTracker):
    def update(self, detections, frame):
        return {"tracks": detections}


class NegativeBoxes(EchoTracker):
    def update(self, detections, frame):
        out = super().update(detections, frame)
        out[:, 3] = -5.0
        return out


class DuplicateIds(EchoTracker):
    def update(self, detections, frame):
        out = super().update(detections, frame)
        return np.vstack([out, out])


class BadIdentities(EchoTracker):
    """Reports identities, one too few for its boxes."""

    def known_identities(self):
        return [1, 2]

    def update(self, detections, frame):
        return TrackUpdate(super().update(detections, frame), identity=np.zeros(0))


class GalleryRaises(EchoTracker):
    def known_identities(self):
        raise RuntimeError("gallery file missing")


class HangsOnS2(EchoTracker):
    """Never returns on sequence S2 (an infinite wait a per-frame budget must cut)."""

    def update(self, detections, frame):
        if self.info.name == "S2":
            time.sleep(3600)
        return super().update(detections, frame)


class CtorRuntimeError(EchoTracker):
    def __init__(self, threshold: float = 0.5) -> None:
        raise RuntimeError("CUDA driver not found")


class CtorValueError(EchoTracker):
    def __init__(self, threshold: float = 0.5) -> None:
        if threshold > 0:
            raise ValueError(f"threshold {threshold} must be <= 0")


NOT_A_CLASS = 42


# --- the inventory ------------------------------------------------------------------------------------------

@dataclass
class Case:
    """One bad input: ``build(tmp)`` returns the argv; ``code`` the exit status; ``message`` a substring of
    the one stderr line (``stream="stderr"``) or of stdout (``"stdout"``: a failed-cell line of the table)."""

    id: str
    entry: str
    build: Callable[[Path], list[str]]
    message: str
    code: int = 2
    stream: str = "stderr"


def _pdestre(tmp: Path, text: str | bytes | None, name: str = "08-11-2019-1-1") -> list[str]:
    root = tmp / "pd"
    (root / "annotation").mkdir(parents=True)
    if text is not None:
        write(root / "annotation" / f"{name}.txt", text)
    return ["run", "--tracker", "iou", "--dataset", f"pdestre:{root}", "--split", "all", "--output", str(tmp / "o")]


def _eval(tmp: Path, gt: str | bytes, results: str | bytes, *extra: str) -> list[str]:
    return ["eval", "--gt", str(write(tmp / "gt.txt", gt)), "--results", str(write(tmp / "res.txt", results)),
            *extra]


def _run(tmp: Path, dataset: str, *extra: str) -> list[str]:
    return ["run", "--tracker", "iou", "--dataset", dataset, "--output", str(tmp / "o"), *extra]


TRUNCATED_PDESTRE = PDESTRE_ROW + PDESTRE_ROW.replace("1,1,", "2,1,", 1)[:23]  # file cut in the middle of a row
LEADERBOARD_ROW = {"method": "IOU", "protocol": "pdestre-v0", "metrics": {}, "std": {}, "folds": {}, "config": {}}
METHODS = {"benchmark": "synthetic:tiny", "tasks": {"tracking": [{"method": "IOU", "tracker": "iou"}]}}

CASES = [
    # dataset specs and paths ------------------------------------------------------------------------------
    Case("spec-empty", "run --dataset", lambda t: _run(t, ""), "empty dataset spec"),
    Case("spec-no-path", "run --dataset", lambda t: _run(t, "mot:"), "needs a path (mot:PATH)"),
    Case("spec-synthetic-variant", "run --dataset", lambda t: _run(t, "synthetic:huge"), "unknown synthetic variant"),
    Case("mot-empty-folder", "run --dataset mot:", lambda t: _run(t, f"mot:{(t / 'e').mkdir() or t / 'e'}"),
         "no MOTChallenge sequence folder"),
    Case("mot-path-is-a-file", "run --dataset mot:", lambda t: _run(t, f"mot:{write(t / 'f.txt', 'x')}"),
         "MOTChallenge folder does not exist"),
    Case("mot-gt-not-a-number", "run --dataset mot:",
         lambda t: _run(t, f"mot:{mot_root(t, gt='1,1,a,1,10,10,1,1,1')}"), "gt.txt:1: column 3 (x) is not a number"),
    Case("mot-gt-truncated-row", "run --dataset mot:",
         lambda t: _run(t, f"mot:{mot_root(t, gt=GT + '4,1,3')}"), "gt.txt:4: MOTChallenge gt line needs at least 7"),
    Case("mot-gt-wrong-encoding", "run --dataset mot:",
         lambda t: _run(t, "mot:" + str(mot_root(t, gt=LATIN1_GT))), "gt.txt: not a text file"),
    Case("mot-gt-is-a-folder", "run --dataset mot:", lambda t: _run(t, f"mot:{_gt_folder(t)}"), "gt.txt: not a file"),
    Case("mot-det-bad-width", "run --dataset mot:",
         lambda t: _run(t, f"mot:{mot_root(t, det=DET.replace('2,-1,2,1,10', '2,-1,2,1,-10'))}"),
         "det.txt:2: box width must be positive"),
    Case("mot-seqinfo-missing-key", "run --dataset mot:",
         lambda t: _run(t, f"mot:{mot_root(t, seqinfo=SEQINFO.replace('seqLength=3', ''))}"),
         "[Sequence] has no seqLength"),
    Case("mot-seqinfo-name-escapes", "run --dataset mot:",
         lambda t: _run(t, f"mot:{mot_root(t, seqinfo=SEQINFO.replace('{name}', '../../evil'))}"),
         "[Sequence] name must be a plain file name"),
    Case("mot-det-missing-default-detector", "run --detector", lambda t: _without_det(t, "S2"),
         "1 of 2 sequence(s) have no detection file (det/det.txt): S2"),
    Case("output-of-another-configuration", "run --output", lambda t: _other_run(t),
         "holds a run of another configuration (tracker: 'sort' -> 'iou'"),
    Case("mot-fold-without-protocol", "run --fold", lambda t: run_mot(t, "iou", "--fold", "1"),
         "has no protocol folds"),
    Case("pdestre-no-annotation-folder", "run --dataset pdestre:",
         lambda t: _run(t, f"pdestre:{(t / 'p').mkdir() or t / 'p'}"), "no 'annotation' folder"),
    Case("pdestre-empty-annotation-folder", "run --dataset pdestre:", lambda t: _pdestre(t, None),
         "holds no <seq>.txt files"),
    Case("pdestre-truncated-file", "run --dataset pdestre:", lambda t: _pdestre(t, TRUNCATED_PDESTRE),
         "08-11-2019-1-1.txt:2: expected at least 25 comma-separated columns"),
    Case("pdestre-wrong-encoding", "run --dataset pdestre:", lambda t: _pdestre(t, PDESTRE_ROW.encode() + b"\xff\xfe"),
         ".txt:2: not UTF-8 text"),
    Case("visdrone-no-sequences", "run --dataset visdrone:", lambda t: _run(t, f"visdrone:{(t / 'v').mkdir() or t / 'v'}"),
         "no 'sequences' folder"),
    Case("visdrone-empty-sequences", "run --dataset visdrone:",
         lambda t: _run(t, f"visdrone:{(t / 'v/sequences').mkdir(parents=True) or t / 'v'}"), "no sequence folders"),
    Case("video-zero-bytes", "run --dataset video:", lambda t: _run(t, f"video:{write(t / 'a.mp4', b'')}", "--detector", "hog"),
         "a.mp4: cannot open video"),
    Case("video-garbage", "run --dataset video:",
         lambda t: _run(t, f"video:{write(t / 'a.mp4', bytes(range(256)) * 64)}", "--detector", "hog"),
         "a.mp4: cannot open video"),
    Case("video-without-detector", "run --dataset video:", lambda t: _run(t, f"video:{video_file(t)}"),
         "no ground truth for the oracle"),
    Case("video-truncated-mid-run", "run --dataset video:",
         lambda t: _run(t, f"video:{truncated_video(t)}", "--detector", "hog"),
         "cannot be decoded (the header claims 30 frames): the video is truncated or corrupted"),
    # CLI arguments ------------------------------------------------------------------------------------------
    Case("fold-not-a-number", "run --fold", lambda t: _run(t, "synthetic:tiny", "--fold", "abc"),
         "--fold must be fold numbers 0..9 (e.g. 2 or 0,2) or 'all'"),
    Case("fold-negative", "run --fold", lambda t: _run(t, "synthetic:tiny", "--fold", "-1"), "out of range"),
    Case("fold-twice", "run --fold", lambda t: _run(t, "synthetic:tiny", "--fold", "1,1"), "names fold 1 twice"),
    Case("param-without-equals", "run --param", lambda t: run_mot(t, "iou", "--param", "sigma_iou"),
         "expected NAME=VALUE"),
    Case("param-empty-name", "run --param", lambda t: run_mot(t, "iou", "--param", "=0.3"), "expected NAME=VALUE"),
    Case("param-float-type", "run --param", lambda t: run_mot(t, "iou", "--param", "sigma_iou=high"),
         "--param sigma_iou=high: expected float"),
    Case("detector-param-unknown", "run --detector-param", lambda t: run_mot(t, "iou", "--detector-param", "nms=1"),
         "--detector-param nms: unknown parameter for file"),
    Case("seed-not-int", "run --seed", lambda t: run_mot(t, "iou", "--seed", "x"), "invalid int value: 'x'"),
    Case("frame-budget-not-float", "run --frame-budget", lambda t: run_mot(t, "iou", "--frame-budget", "soon"),
         "invalid float value: 'soon'"),
    Case("executor-unknown", "run --executor", lambda t: run_mot(t, "iou", "--executor", "slurm"), "invalid choice"),
    Case("tracker-missing", "run", lambda t: ["run", "--dataset", "synthetic:tiny"], "required: --tracker"),
    Case("command-unknown", "mot-bench", lambda t: ["track"], "invalid choice: 'track'"),
    Case("list-kind-unknown", "list", lambda t: ["list", "models"], "invalid choice: 'models'"),
    Case("splits-fold-out-of-range", "splits", lambda t: ["splits", "--dataset", "synthetic:tiny", "--fold", "10"],
         "--fold 10 is out of range"),
    Case("splits-task-unknown", "splits", lambda t: ["splits", "--task", "detection"], "invalid choice"),
    Case("data-every-zero", "data", lambda t: ["data", "--dataset", f"mot:{mot_root(t)}", "--every", "0"],
         "--every must be >= 1"),
    Case("data-max-per-identity-zero", "data",
         lambda t: ["data", "--dataset", f"mot:{mot_root(t)}", "--max-per-identity", "0"], "--max-per-identity must be >= 1"),
    # eval: annotation and result lines ----------------------------------------------------------------------
    Case("eval-results-nan", "eval", lambda t: _eval(t, GT, "1,1,nan,1,10,10,1\n"),
         "res.txt:1: column 3 (x) is not a finite number"),
    Case("eval-results-duplicate-id", "eval", lambda t: _eval(t, GT, RESULTS + "2,1,5,5,10,10,1\n"),
         "res.txt:3: duplicate id 1 in frame 2 (first on line 2)"),
    Case("eval-results-frame-zero", "eval", lambda t: _eval(t, GT, "0,1,1,1,10,10,1\n"), "res.txt:1: frame numbers start at 1"),
    Case("eval-results-negative-id", "eval", lambda t: _eval(t, GT, "1,-1,1,1,10,10,1\n"),
         "res.txt:1: id must not be negative"),
    Case("eval-results-fractional-frame", "eval", lambda t: _eval(t, GT, "1.5,1,1,1,10,10,1\n"),
         "res.txt:1: frame must be an integer"),
    Case("eval-results-wrong-encoding", "eval", lambda t: _eval(t, GT, b"1,1,1,1,10,10,1 \xe4\n"), "res.txt: not a text file"),
    Case("eval-gt-class-out-of-range", "eval",
         lambda t: _eval(t, "1,1,1,1,10,10,1,99,1\n", RESULTS, "--benchmark", "MOT17"), "gt.txt:1: class must be one of 1..13"),
    Case("eval-gt-visibility-out-of-range", "eval",
         lambda t: _eval(t, "1,1,1,1,10,10,1,1,1.5\n", RESULTS, "--benchmark", "MOT17"), "gt.txt:1: visibility must lie in [0, 1]"),
    Case("eval-pdestre-given-mot-gt", "eval", lambda t: _eval(t, GT, RESULTS, "--format", "pdestre"),
         "gt.txt:1: expected at least 25 comma-separated columns, got 9"),
    Case("eval-visdrone-short-result-line", "eval",
         lambda t: _eval(t, VISDRONE_GT, "1,1,10,20,30,40,0.9,1,-1\n", "--format", "visdrone"),
         "res.txt:1: expected 10 comma-separated fields"),
    Case("eval-visdrone-huge-integer", "eval",
         lambda t: _eval(t, "1" * 40 + ",1,10,20,30,40,1,1,0,0\n", RESULTS, "--format", "visdrone"),
         "gt.txt:1: frame '1111111111111111111111111111111111111111' is out of range"),
    Case("eval-empty-gt-folder", "eval",
         lambda t: ["eval", "--gt", str((t / "g").mkdir() or t / "g"), "--results", str((t / "r").mkdir() or t / "r")],
         "no ground truth found"),
    Case("eval-format-unknown", "eval", lambda t: _eval(t, GT, RESULTS, "--format", "kitti"), "--format 'kitti': must be one of"),
    # plug-ins: import / construction (user errors of the whole run) -----------------------------------------
    Case("plugin-module-missing", "run --tracker", lambda t: run_mot(t, "no_such_module_xyz:Tracker"),
         "cannot import module 'no_such_module_xyz'"),
    Case("plugin-import-raises", "run --tracker", lambda t: run_mot(t, _module(t, IMPORT_RAISES) + ":T"),
         "ImportError: needs libfoo"),
    Case("plugin-syntax-error", "run --tracker", lambda t: run_mot(t, _module(t, "def (:") + ":T"),
         "SyntaxError"),
    Case("plugin-attribute-missing", "run --tracker", lambda t: run_mot(t, "test_bad_inputs:Nope"),
         "module 'test_bad_inputs' has no attribute 'Nope'"),
    Case("plugin-not-a-class", "run --tracker", lambda t: run_mot(t, "test_bad_inputs:NOT_A_CLASS"), "is not a class"),
    Case("plugin-constructor-value-error", "run --tracker", lambda t: run_mot(t, "test_bad_inputs:CtorValueError"),
         "bad parameters: threshold 0.5 must be <= 0"),
    Case("plugin-constructor-raises", "run --tracker", lambda t: run_mot(t, "test_bad_inputs:CtorRuntimeError"),
         "constructor raised RuntimeError: CUDA driver not found"),
    # plug-ins at run time: the cell fails with its reason, the run goes on ----------------------------------
    Case("plugin-missing-method", "run --tracker", lambda t: run_mot(t, "test_bad_inputs:NoUpdateTracker"),
         "NoUpdateTracker has no update() method; a tracker needs reset(info) and update(detections, frame)"),
    Case("plugin-reset-raises", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:ResetRaises"),
         "FAILED: frame 1: tracker raised KeyError", 1, "stdout"),
    Case("plugin-finish-raises", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:FinishRaises"),
         "FAILED: frame 3: tracker raised ZeroDivisionError: empty track", 1, "stdout"),
    Case("plugin-returns-strings", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:StringTracker"),
         "FAILED: frame 1: tracker raised ValueError", 1, "stdout"),
    Case("plugin-returns-dict", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:DictTracker"),
         "FAILED: frame 1: tracker raised TypeError: float() argument must be", 1, "stdout"),
    Case("plugin-fractional-ids", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:FractionalIds"),
         "FAILED: frame 1: tracker returned non-integer track ids", 1, "stdout"),
    Case("plugin-negative-boxes", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:NegativeBoxes"),
         "FAILED: frame 1: malformed tracks", 1, "stdout"),
    Case("plugin-duplicate-ids", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:DuplicateIds"),
         "FAILED: frame 1: malformed tracks", 1, "stdout"),
    Case("plugin-bad-identities", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:BadIdentities"),
         "FAILED: frame 1: tracker returned 0 identity values for 1 tracks", 1, "stdout"),
    Case("plugin-gallery-raises", "run (cell)", lambda t: run_mot(t, "test_bad_inputs:GalleryRaises"),
         "FAILED: tracker's known_identities(): RuntimeError: gallery file missing", 1, "stdout"),
    Case("plugin-hangs", "run (cell)",
         lambda t: run_mot(t, "test_bad_inputs:HangsOnS2", "--frame-budget", "0.2", names=("S1", "S2")),
         "S2                            FAILED: frame 1: tracker exceeded its per-frame budget of 0.2 s", 1, "stdout"),
    # checkpoints -------------------------------------------------------------------------------------------
    Case("checkpoint-missing", "reid --model", lambda t: ["reid", "--model", str(t / "none"), "--dataset", "synthetic:tiny"],
         "no such checkpoint folder"),
    Case("checkpoint-corrupt", "reid --model",
         lambda t: ["reid", "--model", str(checkpoint(t, weights=b"PK\x03\x04garbage")), "--dataset", "synthetic:tiny"],
         "model.pt: unreadable torch file"),
    Case("checkpoint-other-version", "reid --model",
         lambda t: ["reid", "--model", str(checkpoint(t, edit=lambda c: c.update(format_version=2))),
                    "--dataset", "synthetic:tiny"], "checkpoint format version 2 is not the supported 1"),
    Case("checkpoint-other-model", "run --tracker vmf",
         lambda t: run_mot(t, "vmf", "--param", f"encoder={checkpoint(t, edit=lambda c: c.update(embedding_dim=64))}"),
         "has shape"),
    Case("checkpoint-config-not-json", "run --tracker vmf",
         lambda t: run_mot(t, "vmf", "--param", f"encoder={_broken_config(t)}"), "unreadable checkpoint config"),
    # leaderboard files -------------------------------------------------------------------------------------
    Case("board-methods-not-json", "leaderboard", lambda t: ["leaderboard", "--leaderboard", str(board(t, "{'a': 1"))],
         "methods.json: leaderboard method list is not valid JSON"),
    Case("board-methods-not-object", "leaderboard", lambda t: ["leaderboard", "--leaderboard", str(board(t, [1, 2]))],
         "expected an object with 'benchmark' and 'tasks'"),
    Case("board-unknown-task", "leaderboard",
         lambda t: ["leaderboard", "--leaderboard", str(board(t, {"benchmark": "synthetic:tiny", "tasks": {"dance": []}}))],
         "unknown task 'dance'"),
    Case("board-duplicate-method", "leaderboard",
         lambda t: ["leaderboard", "--leaderboard",
                    str(board(t, {"benchmark": "x", "tasks": {"tracking": [{"method": "A"}, {"method": "A"}]}}))],
         "every method needs a unique 'method' name"),
    Case("board-rows-other-format", "leaderboard",
         lambda t: ["leaderboard", "--leaderboard", str(board(t, METHODS, {"format": 2, "rows": []}))],
         "leaderboard format 2 is not 1"),
    Case("board-row-other-protocol", "leaderboard --check",
         lambda t: ["leaderboard", "--check", "--leaderboard",
                    str(board(t, METHODS, {"format": 1, "benchmark": "synthetic:tiny", "protocol": "pdestre-v1",
                                           "task": "tracking", "rows": [LEADERBOARD_ROW]}))],
         "tracking/IOU: row is from protocol pdestre-v0, not pdestre-v1", 1, "stdout"),
    # report inputs ------------------------------------------------------------------------------------------
    Case("report-missing-folder", "report", lambda t: ["report", str(t / "none")], "not a folder"),
    Case("report-not-a-run-folder", "report", lambda t: ["report", str((t / "r").mkdir() or t / "r")], "no config.json"),
    Case("report-corrupt-metrics", "report",
         lambda t: ["report", str(_run_folder(t, metrics="{"))],
         "metrics.json:1: corrupt JSON"),
]


def _module(tmp: Path, body: str) -> str:
    """Write a plug-in module ``badplugin_<n>`` into a folder on sys.path; returns its name."""
    folder = tmp / "plugins"
    folder.mkdir(exist_ok=True)
    name = f"badplugin_{abs(hash((str(tmp), body))) % 10**8}"
    write(folder / f"{name}.py", body + "\n")
    sys.path.insert(0, str(folder))
    return name


def _without_det(tmp: Path, lacking: str) -> list[str]:
    argv = run_mot(tmp, "iou", names=("S1", lacking))
    (tmp / "mot" / lacking / "det" / "det.txt").unlink()
    return argv


def _other_run(tmp: Path) -> list[str]:
    """An --output folder holding a finished run of another tracker."""
    write(tmp / "out" / "config.json", json.dumps({"run": {"tracker": "sort"}}))
    write(tmp / "out" / "cells" / "S1.json", json.dumps({"fold": None, "sequence": "S1", "status": "ok"}))
    return run_mot(tmp, "iou")


def _gt_folder(tmp: Path) -> Path:
    root = mot_root(tmp)
    (root / "S1" / "gt" / "gt.txt").unlink()
    (root / "S1" / "gt" / "gt.txt").mkdir()
    return root


def _run_folder(tmp: Path, metrics: str) -> Path:
    write(tmp / "r" / "config.json", "{}")
    write(tmp / "r" / "metrics.json", metrics)
    return tmp / "r"


def _broken_config(tmp: Path) -> Path:
    folder = checkpoint(tmp)
    (folder / "config.json").write_text('{"format": "mot-bench-reid-checkpoint", ')
    return folder


def call(argv: list[str]) -> int:
    """``main(argv)``, with argparse's SystemExit turned into its exit code."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # nothing a case writes by default lands in the checkout
    monkeypatch.setattr(sys, "path", list(sys.path))  # plug-in folders added by a case are dropped afterwards
    argv = case.build(tmp_path)
    code = call(argv)
    out, err = capfd.readouterr()  # file-descriptor level: C libraries' own messages (FFmpeg) count too
    assert "Traceback" not in err and "Traceback" not in out
    assert code == case.code, f"{case.id}: exit {code}\nstdout: {out}\nstderr: {err}"
    if case.stream == "stderr":
        lines = [line for line in err.splitlines() if line.strip()
                 and not line.startswith(("mot-bench: note: ", "mot-bench: warning: "))]  # said, not the error
        assert len(lines) == 1, f"{case.id}: expected one stderr line, got {lines}"
        assert lines[0].startswith("mot-bench") and ": error: " in lines[0], lines[0]
        assert case.message in lines[0], f"{case.id}: {case.message!r} not in {lines[0]!r}"
    else:
        assert case.message in out, f"{case.id}: {case.message!r} not in\n{out}"


def test_inventory_covers_every_entry_point() -> None:
    """The entry points issue #9 names each have bad inputs in the table (counts go in the report)."""
    entries = {c.entry.split()[0] for c in CASES}
    assert {"run", "eval", "data", "splits", "list", "reid", "leaderboard", "report", "mot-bench"} <= entries
    assert len({c.id for c in CASES}) == len(CASES)


def test_hanging_tracker_fails_alone_and_the_run_goes_on(tmp_path: Path, capsys) -> None:
    argv = run_mot(tmp_path, "test_bad_inputs:HangsOnS2", "--frame-budget", "0.2", "--json", "--allow-partial",
                   names=("S1", "S2"))
    assert call(argv) == 0
    cells = {p.stem: json.loads(p.read_text()) for p in (tmp_path / "out" / "cells").glob("*.json")}
    assert cells["S1"]["status"] == "ok" and cells["S2"]["status"] == "failed"
    assert "per-frame budget of 0.2 s" in cells["S2"]["error"]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert list(metrics["sequences"]) == ["S1"] and "S2" in metrics["failed"]
    assert not (tmp_path / "out" / "S2.txt").exists()  # no result file for a failed cell


@pytest.mark.parametrize(
    "argv_of, message",
    [
        (lambda t: _run(t, "mot:" + str(mot_root(t, gt=BROKEN_GT))), "gt.txt:2:"),
        (lambda t: run_mot(t, "test_bad_inputs:CtorRuntimeError"), "constructor raised RuntimeError"),
    ],
    ids=["bad-gt-line", "plugin-constructor-raises"],
)
def test_real_process_exit_code_and_one_line(tmp_path: Path, argv_of, message: str) -> None:
    """End to end through ``python -m mot_bench.cli``: exit 2, one stderr line, no traceback."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), str(TESTS), str(ROOT)])}
    proc = subprocess.run([sys.executable, "-m", "mot_bench.cli", *argv_of(tmp_path)], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path, env=env)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.strip().splitlines() if not line.startswith("mot-bench: note: ")]
    assert len(lines) == 1 and lines[0].startswith("mot-bench: error: ") and message in lines[0], proc.stderr


def test_hog_on_frames_smaller_than_its_window_does_not_crash(tmp_path: Path) -> None:
    video = video_file(tmp_path, frames=3, size=(64, 48))
    proc = subprocess.run([sys.executable, "-m", "mot_bench.cli", *_run(tmp_path, f"video:{video}", "--detector", "hog")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode in (0, 1, 2), f"killed by signal {-proc.returncode}"
