"""Issue #17 done-when: malformed MOTChallenge folders never give exit 0 with an absurd or silently changed number.

Hypothesis builds a two-sequence MOTChallenge split from a valid one, then breaks any combination of its files
(``seqinfo.ini``, ``gt/gt.txt``, ``det/det.txt`` of each sequence, and a result file): missing, empty, binary,
cut mid-line, a field that is not a number, a short row, a non-positive size, frame 0, rows past ``seqLength``,
blank lines, an 8-column row in a 9-column file, a missing key or a zero in seqinfo. ``mot-bench eval`` and
``mot-bench run`` are called in process. The property:

- exit 2 is one ``mot-bench: error:`` line (notes and warnings aside) and no traceback;
- exit 0 prints finite numbers over a non-empty ground truth (MOTA in [-1, 1]), and they equal those of the
  pristine folder unless a ``mot-bench: warning:`` line says what changed.
"""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mot_bench.cli import main

SEQINFO = "[Sequence]\nname={name}\nimDir=img1\nframeRate=10\nseqLength=6\nimWidth=200\nimHeight=160\nimExt=.jpg\n"
NAMES = ("S1", "S2")


def _gt(offset: int) -> str:
    rows = []
    for f in range(1, 7):
        rows.append(f"{f},1,{10 + 3 * f + offset},20,30,60,1,1,1")
        rows.append(f"{f},2,{120 - 2 * f},40,30,60,1,1,0.8")
    return "\n".join(rows) + "\n"


def _det(offset: int) -> str:
    rows = []
    for f in range(1, 7):
        rows.append(f"{f},-1,{11 + 3 * f + offset},21,30,60,0.9")
        rows.append(f"{f},-1,{119 - 2 * f},41,30,60,0.8")
        if f % 3 == 0:
            rows.append(f"{f},-1,150,100,30,60,0.6")  # a false positive
    return "\n".join(rows) + "\n"


RESULT = "".join(f"{f},{7},{10 + 3 * f},20,30,60,1,-1,-1,-1\n" for f in range(1, 6))

BREAKS = ("ok", "missing", "empty", "binary", "cut", "text_field", "short_row", "bad_size", "frame0",
          "past_length", "blank_lines", "eight_columns")
SEQINFO_BREAKS = ("ok", "missing", "empty", "no_section", "no_length", "zero_size", "not_a_number")


def _break_table(text: str, how: str) -> str | bytes | None:
    lines = text.splitlines()
    if how == "ok":
        return text
    if how == "missing":
        return None
    if how == "empty":
        return ""
    if how == "binary":
        return b"\xff\xfe\x00\x81garbage\x00"
    if how == "cut":
        return text[: len(text) - 4]  # the last row loses its last characters, and its line end
    if how == "text_field":
        parts = lines[2].split(",")
        parts[3] = "abc"
        return "\n".join(lines[:2] + [",".join(parts)] + lines[3:]) + "\n"
    if how == "short_row":
        return "\n".join(lines[:3] + ["4,1,10"] + lines[3:]) + "\n"
    if how == "bad_size":
        parts = lines[1].split(",")
        parts[4] = "-121"
        return "\n".join(lines[:1] + [",".join(parts)] + lines[2:]) + "\n"
    if how == "frame0":
        return "\n".join(["0" + lines[0][lines[0].index(","):]] + lines[1:]) + "\n"
    if how == "past_length":
        return text + lines[-1].replace(lines[-1].split(",")[0], "9", 1) + "\n"
    if how == "blank_lines":
        return "\n\n".join(lines) + "\n\n"
    if how == "eight_columns":
        return "\n".join(lines[:1] + [",".join(lines[1].split(",")[:8])] + lines[2:]) + "\n"
    raise AssertionError(how)


def _break_seqinfo(name: str, how: str) -> str | None:
    text = SEQINFO.format(name=name)
    return {
        "ok": text, "missing": None, "empty": "", "no_section": text.replace("[Sequence]\n", ""),
        "no_length": text.replace("seqLength=6\n", ""), "zero_size": text.replace("imWidth=200", "imWidth=0"),
        "not_a_number": text.replace("frameRate=10", "frameRate=ten"),
    }[how]


def _write(path: Path, content: str | bytes | None) -> None:
    if content is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)


def _build(root: Path, breaks: dict[str, str]) -> Path:
    if root.exists():
        shutil.rmtree(root)
    for k, name in enumerate(NAMES):
        seq = root / "mot" / name
        seq.mkdir(parents=True)
        _write(seq / "seqinfo.ini", _break_seqinfo(name, breaks.get(f"{name}/seqinfo", "ok")))
        _write(seq / "gt" / "gt.txt", _break_table(_gt(k), breaks.get(f"{name}/gt", "ok")))
        _write(seq / "det" / "det.txt", _break_table(_det(k), breaks.get(f"{name}/det", "ok")))
    _write(root / "res" / "S1.txt", _break_table(RESULT, breaks.get("result", "ok")))
    _write(root / "res" / "S2.txt", RESULT)
    return root


def _call(capsys, argv: list[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _numbers(metrics: dict) -> dict:
    keep = ("MOTA", "MOTP", "IDF1", "HOTA", "FP", "FN", "IDSW", "GT")
    return {k: metrics.get(k) for k in keep}


def _commands(root: Path) -> dict[str, list[str]]:
    return {
        "eval": ["eval", "--gt", str(root / "mot" / "S1" / "gt" / "gt.txt"), "--results", str(root / "res" / "S1.txt"),
                 "--json"],
        "eval-folder": ["eval", "--gt", str(root / "mot"), "--results", str(root / "res"), "--json"],
        "run": ["run", "--tracker", "iou", "--dataset", f"mot:{root / 'mot'}", "--detector", "file",
                "-o", str(root / "out"), "--json"],
    }


def _result(command: str, out: str) -> dict | None:
    data = json.loads(out)
    if command == "eval":
        return data
    if command == "eval-folder":
        return data["combined"]
    return data or None  # run: {} when no sequence had ground truth


def _undetectable(command: str, breaks: dict[str, str]) -> bool:
    """A break that is valid data of another sequence: gt rows past seqLength where no seqinfo.ini gives the length."""
    names = ("S1",) if command == "eval" else NAMES
    return any(breaks.get(f"{n}/gt") == "past_length" and breaks.get(f"{n}/seqinfo") == "missing" for n in names)


def _check_outcome(command: str, code: int, out: str, err: str, baseline: dict) -> None:
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("mot-bench: error:")]
    warned = any(line.startswith("mot-bench: warning:") for line in lines)
    if code != 0:
        assert code == 2, f"{command}: exit {code}\n{err}"
        others = [line for line in lines if not line.startswith(("mot-bench: note:", "mot-bench: warning:"))]
        assert len(errors) == 1 and others == errors, f"{command}: expected one error line, got {lines}"
        return
    result = _result(command, out)
    if result is None:
        return
    for key in ("MOTA", "MOTP", "IDF1", "HOTA"):
        assert result[key] is not None and math.isfinite(result[key]), (command, key, result[key])
    assert result["GT"] > 0 and -1.0 <= result["MOTA"] <= 1.0, (command, result)
    if not warned and baseline is not None:
        assert _numbers(result) == baseline[command], f"{command}: number changed without a warning\n{err}"


_BREAK_PLAN = st.fixed_dictionaries({}, optional={
    **{f"{n}/gt": st.sampled_from(BREAKS) for n in NAMES},
    **{f"{n}/det": st.sampled_from(BREAKS) for n in NAMES},
    **{f"{n}/seqinfo": st.sampled_from(SEQINFO_BREAKS) for n in NAMES},
    "result": st.sampled_from(BREAKS),
})


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    """The pristine folder's numbers for each command (given without any warning)."""
    import contextlib
    import io

    root = _build(tmp_path_factory.mktemp("pristine"), {})
    numbers = {}
    for command, argv in _commands(root).items():
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        assert code == 0 and "warning" not in err.getvalue(), err.getvalue()
        numbers[command] = _numbers(_result(command, out.getvalue()))
    return numbers


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(breaks=_BREAK_PLAN)
def test_malformed_mot_folders_never_give_a_silent_wrong_number(tmp_path_factory, capsys, baseline, breaks):
    root = _build(tmp_path_factory.mktemp("broken", numbered=True), breaks)
    for command, argv in _commands(root).items():
        code, out, err = _call(capsys, argv)
        _check_outcome(command, code, out, err, None if _undetectable(command, breaks) else baseline)
