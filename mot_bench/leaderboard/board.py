"""The regression leaderboard: rows produced by the project's own runs, re-checked in CI.

Which board: ``--leaderboard DIR`` (a lab's own board), else the committed board that ships with the package
(:data:`PACKAGED_BOARD`: the ``leaderboards`` folder beside ``mot_bench``, which is the repository's
``leaderboards/`` in a checkout or editable install and the installed package data otherwise), so the command gives
the same answer from any folder. ``--update`` writes only where rows are committed: an explicit DIR, or the
packaged board when it lies in a source checkout; an installed copy in site-packages is refused
(:func:`resolve_board`).

Layout of a board folder:

    methods.json                            what to run: per task, a list of method declarations
    <benchmark>/<protocol>/<task>.json      one row per method (written only by ``--update``)
    <benchmark>/<protocol>/<task>.md        the rendered table

Relative paths in declarations (a model folder such as ``mot_bench/models/simclr/fold0``) are relative to the
folder that holds the board folder (for the committed board: the checkout), whatever the current folder.

A method declaration: ``{"method": NAME, "tracker": ..., "params": [...], "detector": ..., "folds": "all",
"check_folds": [0], "tolerance": 0.0}`` (tracking; re-ID and OOD tasks declare their own keys). ``--check``
re-runs each declaration on its ``check_folds`` and compares every metric of those folds with the stored row:
exactly (tolerance 0) for deterministic methods, within the declared tolerance for trained ones (absolute for
ratios, relative for counts such as IDSW). A change in
either direction fails; ``--update`` records the new truth.
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from mot_bench.errors import ConfigError, DatasetFormatError
from mot_bench.io import write_json_atomic, write_text_atomic
from mot_bench.leaderboard.declarations import Declaration, parse
from mot_bench.leaderboard.tasks import TASKS, Task, TaskResult
from mot_bench.metrics.families import PUBLISHED_COUNT_KEYS
from mot_bench.parallel import Executor

BOARD_FORMAT = 1
#: the committed board: ``<checkout>/leaderboards`` beside ``<checkout>/mot_bench``, or the same folder installed as
#: package data beside ``site-packages/mot_bench`` (pyproject.toml ships it)
PACKAGED_BOARD = Path(__file__).resolve().parents[2] / "leaderboards"
COUNT_KEYS = set(PUBLISHED_COUNT_KEYS)  # relative tolerance in --check, shown as integers
README_START, README_END = "<!-- leaderboard:start -->", "<!-- leaderboard:end -->"


@dataclass(frozen=True)
class Methods:
    """A board's ``methods.json``: the benchmark and, per task, its typed declarations."""

    benchmark: str
    tasks: dict[str, list[Declaration]]


# --- which board --------------------------------------------------------------------------------------

def in_checkout(board: Path) -> bool:
    """Whether ``board`` is the ``leaderboards/`` folder of a source checkout (its project file beside it)."""
    return (board.parent / "pyproject.toml").is_file()


def resolve_board(board: Path | None, writing: bool = False) -> Path:
    """The board to read (or, ``writing``, to rewrite): ``board`` if given, else :data:`PACKAGED_BOARD`.

    Writing to the default board needs it to be a checkout's: rows written into site-packages would be lost on the
    next install and never committed, so that is an error naming what to pass instead.
    """
    if board is not None:
        return board
    if writing and not in_checkout(PACKAGED_BOARD):
        raise ConfigError(f"--update: the default board {PACKAGED_BOARD} is the installed package's copy, not a "
                          "checkout's; pass --leaderboard DIR (the repository's leaderboards/ or your own board)")
    return PACKAGED_BOARD


def readme_for(board: Path, readme: Path | None) -> Path | None:
    """The README whose generated section ``--update`` refreshes: ``readme`` if given, else the checkout's
    README.md when ``board`` is the checkout's committed board, else none (a lab's board has no README section)."""
    if readme is not None:
        return readme
    if board.resolve() == PACKAGED_BOARD and in_checkout(PACKAGED_BOARD):
        return PACKAGED_BOARD.parent / "README.md"
    return None


# --- files --------------------------------------------------------------------------------------------

def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DatasetFormatError(f"{what} not found", path) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetFormatError(f"{what} is not valid JSON: {exc}", path) from None


def _raw_methods(board: Path) -> dict[str, Any]:
    path = board / "methods.json"
    decl = _read_json(path, "leaderboard method list")
    if not isinstance(decl, dict) or not isinstance(decl.get("benchmark"), str) or not isinstance(decl.get("tasks"), dict):
        raise DatasetFormatError("expected an object with 'benchmark' and 'tasks'", path)
    for task, methods in decl["tasks"].items():
        if task not in TASKS:
            raise DatasetFormatError(f"unknown task {task!r} (valid: {', '.join(TASKS)})", path)
        if not isinstance(methods, list):
            raise DatasetFormatError(f"tasks.{task}: expected a list of method declarations", path)
        names = [m.get("method") if isinstance(m, dict) else None for m in methods]
        if None in names or len(set(names)) != len(names):
            raise DatasetFormatError(f"task {task!r}: every method needs a unique 'method' name", path)
    return decl


def load_methods(board: Path) -> Methods:
    """``board``'s ``methods.json``, every declaration parsed and checked (:mod:`.declarations`): a bad one is one
    line naming the file and the key."""
    raw = _raw_methods(board)
    path = board / "methods.json"
    tasks: dict[str, list[Declaration]] = {}
    for task, methods in raw["tasks"].items():
        tasks[task] = [parse(m, path, task, i, TASKS[task].parse) for i, m in enumerate(methods)]
    return Methods(raw["benchmark"], tasks)


def board_file(board: Path, benchmark: str, protocol: str, task: str) -> Path:
    """``BOARD/<benchmark>/<protocol>/<task>.json``; a spec with a path (``mot:/data/x``) becomes one folder name."""
    folder = re.sub(r"[^A-Za-z0-9_.-]", "-", benchmark).lstrip(".") or "-"
    return board / folder / protocol / f"{task}.json"


def load_rows(path: Path) -> dict[str, Any]:
    if not path.is_file():
        return {"format": BOARD_FORMAT, "rows": []}
    data = _read_json(path, "leaderboard file")
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list):
        raise DatasetFormatError("leaderboard file has no 'rows' list", path)
    if data.get("format") != BOARD_FORMAT:
        raise DatasetFormatError(f"leaderboard format {data.get('format')!r} is not {BOARD_FORMAT}", path)
    return data


def _mean_std(folds: dict[str, dict[str, Any]]) -> tuple[dict[str, float], dict[str, float]]:
    keys = sorted({k for m in folds.values() for k, v in m.items() if isinstance(v, (int, float))})
    mean, std = {}, {}
    for key in keys:
        values = [float(m[key]) for m in folds.values() if isinstance(m.get(key), (int, float))]
        mu = sum(values) / len(values)
        mean[key] = mu
        std[key] = math.sqrt(sum((v - mu) ** 2 for v in values) / (len(values) - 1)) if len(values) > 1 else 0.0
    return mean, std


def _protocol_of(benchmark: str) -> str:
    from mot_bench.protocol import DEFAULT_PROTOCOL

    return DEFAULT_PROTOCOL


# --- update / check -----------------------------------------------------------------------------------

def _select(methods: Methods, method: str | None) -> list[tuple[Task, Declaration]]:
    if method in TASKS:  # a whole task: in one process, so that e.g. the OOD scorers share their embeddings
        return [(TASKS[method], d) for d in methods.tasks.get(method, [])]
    task_filter, _, name = method.rpartition("/") if method and method.split("/", 1)[0] in TASKS else ("", "", method)
    chosen = [(TASKS[task], d) for task, decls in methods.tasks.items() for d in decls
              if name in (None, d.method) and task_filter in ("", task)]
    if method is not None and not chosen:
        known = ", ".join(f"{t}/{d.method}" for t, ds in methods.tasks.items() for d in ds)
        raise ConfigError(f"--method {method!r}: not declared in methods.json (declared: {known})")
    return chosen


def _rerun(task: Task, decl: Declaration, benchmark: str, folds: str, executor: Executor,
           failed: list[dict[str, Any]] | None, base: Path) -> TaskResult | None:
    """``task.run(...)``; a failure raises, or is appended to ``failed`` (keep going) and gives None."""
    from mot_bench.partial import failure, reason_of

    try:
        with contextlib.chdir(base):  # relative paths in methods.json (a model folder) are relative to the board's parent
            return task.run(decl, benchmark, folds, executor)
    except Exception as exc:
        if failed is None:
            raise
        failed.append(failure("method", f"{task.name}/{decl.method}", reason_of(exc)))
        return None


def update(board: Path, method: str | None = None, executor: Executor | None = None,
           log: Callable[[str], None] = print, failed: list[dict[str, Any]] | None = None) -> list[dict]:
    """Re-run declared methods on all their folds and rewrite their rows (the only way rows change).

    A method that fails raises; given a ``failed`` list, it is appended there instead (its committed row is
    kept as it was) and the other methods go on. Each method's pieces (cells, folds) run on ``executor``.
    """
    from mot_bench.metrics import METRICS_VERSION
    from mot_bench.provenance import code_version, library_versions

    methods = load_methods(board)
    benchmark = methods.benchmark
    protocol = _protocol_of(benchmark)
    written = []
    for task, decl in _select(methods, method):
        log(f"updating {task.name}/{decl.method} ...")
        result = _rerun(task, decl, benchmark, decl.folds, executor or Executor(), failed, board.resolve().parent)
        if result is None:
            log(f"{task.name}/{decl.method} FAILED: {failed[-1]['reason']}; its committed row is kept")
            continue
        mean, std = _mean_std(result.folds)
        row = {
            "benchmark": benchmark,
            "protocol": protocol,
            "task": task.name,
            "method": decl.method,
            "declaration": dict(decl.raw),
            "config": result.config,
            "metrics": mean,
            "std": std,
            "folds": result.folds,
            "metrics_version": METRICS_VERSION,
            "code_version": code_version(),
            "libraries": library_versions(),
            "date": _dt.date.today().isoformat(),
            "provenance": _provenance(result),
        }
        if result.speed is not None:
            row["speed"] = result.speed
        path = board_file(board, benchmark, protocol, task.name)
        data = load_rows(path)
        declared = {d.method for d in methods.tasks.get(task.name, [])}
        dropped = sorted(r.get("method") for r in data["rows"] if r.get("method") not in declared)
        if dropped:
            log(f"dropping {task.name} row(s) no longer declared in methods.json: {', '.join(map(str, dropped))}")
        data["rows"] = [r for r in data["rows"] if r.get("method") != decl.method and r.get("method") in declared] + [row]
        data["rows"].sort(key=lambda r: r["method"])
        data.update(format=BOARD_FORMAT, benchmark=benchmark, protocol=protocol, task=task.name)
        write_json_atomic(path, data)
        written.append(row)
    for data in all_boards(board):  # every table, so a change of the renderer reaches the untouched tasks too
        write_text_atomic(_markdown_path(board, data), render_markdown(data))
    return written


def _markdown_path(board: Path, data: dict[str, Any]) -> Path:
    return board_file(board, data["benchmark"], data["protocol"], data["task"]).with_suffix(".md")


def stale_tables(board: Path) -> list[str]:
    """Rendered tables that do not match their JSON rows (edited by hand, or rendered by older code)."""
    problems = []
    for data in all_boards(board):
        path = _markdown_path(board, data)
        if not path.is_file() or path.read_text(encoding="utf-8") != render_markdown(data):
            problems.append(f"{path}: does not match its rows (run 'mot-bench leaderboard --update'; never edit it)")
    return problems


def _provenance(result: TaskResult) -> dict[str, Any]:
    """A row's provenance: mot-bench's code digest and the metrics version, plus the task's own parts."""
    from mot_bench.metrics import METRICS_VERSION
    from mot_bench.provenance import mot_bench_digest

    return {"mot_bench": mot_bench_digest(), "metrics_version": METRICS_VERSION, **result.provenance}


def _moved_since(row: dict[str, Any], result: TaskResult) -> str:
    """What moved between a row's recorded provenance and a re-run's, for a problem line."""
    from mot_bench.provenance import moved_parts

    recorded = row.get("provenance")
    if not isinstance(recorded, dict):
        return "the row records no provenance (made before rows recorded it; --update records it)"
    moved = moved_parts(recorded, _provenance(result))
    return f"moved since the row was made: {'; '.join(moved)}" if moved else "no recorded code or model digest moved"


def _differs(old: Any, new: Any, tolerance: float) -> bool:
    if isinstance(old, (int, float)) and isinstance(new, (int, float)):
        if math.isnan(float(old)) and math.isnan(float(new)):
            return False
        return abs(float(old) - float(new)) > tolerance
    return old != new


def check(board: Path, method: str | None = None, executor: Executor | None = None,
          log: Callable[[str], None] = print, failed: list[dict[str, Any]] | None = None) -> list[str]:
    """Re-run each declared method's check folds; return one line per metric that moved beyond tolerance.

    A method whose re-run fails raises; given a ``failed`` list, it is appended there (and named among the
    problems) and the other methods are checked.
    """
    methods = load_methods(board)
    benchmark = methods.benchmark
    protocol = _protocol_of(benchmark)
    problems: list[str] = stale_tables(board)
    for task, decl in _select(methods, method):
        rows = {r["method"]: r for r in load_rows(board_file(board, benchmark, protocol, task.name))["rows"]}
        name = decl.method
        row = rows.get(name)
        where = f"{task.name}/{name}"
        if row is None:
            problems.append(f"{where}: no committed row (run 'mot-bench leaderboard --update --method {name}')")
            continue
        if row.get("protocol") != protocol:
            problems.append(f"{where}: row is from protocol {row.get('protocol')}, not {protocol}")
            continue
        if not decl.check_folds:
            log(f"{where}: no check folds declared, nothing re-run")
            continue
        log(f"checking {where} on folds {list(decl.check_folds)} (tolerance {decl.tolerance:g}) ...")
        result = _rerun(task, decl, benchmark, ",".join(str(f) for f in decl.check_folds), executor or Executor(),
                        failed, board.resolve().parent)
        if result is None:
            problems.append(f"{where}: re-run failed: {failed[-1]['reason']}")
            continue
        before = len(problems)
        for fold_key, fresh in result.folds.items():
            stored = row["folds"].get(fold_key)
            if stored is None:
                problems.append(f"{where} fold {fold_key}: not in the committed row")
                continue
            for key in sorted(set(stored) | set(fresh)):
                old_value = stored.get(key)
                allowed = decl.tolerance
                if key in COUNT_KEYS and isinstance(old_value, (int, float)):
                    allowed = decl.tolerance * max(abs(float(old_value)), 1.0)  # counts: relative tolerance
                if _differs(old_value, fresh.get(key), allowed):
                    problems.append(f"{where} fold {fold_key} {key}: committed {stored.get(key)!r}, "
                                    f"now {fresh.get(key)!r} (tolerance {decl.tolerance:g})")
        for key, value in result.config.items():
            if key in row["config"] and row["config"][key] != value and key != "folds":
                problems.append(f"{where} config {key}: committed {row['config'][key]!r}, now {value!r}")
        if len(problems) > before:  # say why, where the row recorded what made it
            problems.append(f"{where}: {_moved_since(row, result)}")
    return problems


# --- rendering ----------------------------------------------------------------------------------------

def _cell(key: str, mean: Any, std: Any) -> str:
    if not isinstance(mean, (int, float)) or (isinstance(mean, float) and math.isnan(mean)):
        return "-"
    if key in COUNT_KEYS:
        return f"{mean:.0f}"
    s = f"{100 * mean:.1f}"
    if isinstance(std, (int, float)) and std > 0:
        s += f" ± {100 * std:.1f}"
    return s


def table_rows(data: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    keys = [k for k in TASKS[data["task"]].keys if any(k in r["metrics"] for r in data["rows"])]
    # the tracker's own frames per second, where rows recorded it (machine-dependent: read within one table)
    with_fps = any(isinstance(r.get("speed"), dict) and "tracker_fps" in r["speed"] for r in data["rows"])
    head = ["method", "folds"] + keys + (["fps"] if with_fps else [])
    from mot_bench.protocol import DEFAULT_PROTOCOL

    body = []
    rows = ranked_rows(data, keys[0]) if keys else list(data["rows"])
    reference = reference_row(rows)
    for r in rows:
        name = r["method"] + ("" if r.get("protocol") == DEFAULT_PROTOCOL else f" (protocol {r.get('protocol')}: not comparable)")
        if keys and reference is not None and r is not reference and _level_with(data["task"], r, reference, keys[0]):
            name += " " + LEVEL_MARK
        cells = [name, str(len(r["folds"]))] + [_cell(k, r["metrics"].get(k), r["std"].get(k)) for k in keys]
        if with_fps:
            fps = (r.get("speed") or {}).get("tracker_fps")
            cells.append("-" if not isinstance(fps, (int, float)) else f"{fps:.0f}")
        body.append(cells)
    return head, body


#: marks a row whose difference from the top row is not significant (mot_bench.leaderboard.compare)
LEVEL_MARK = "≈"


def ranked_rows(data: dict[str, Any], key: str) -> list[dict[str, Any]]:
    """The rows in table order: by ``key``, highest first."""
    return sorted(data["rows"], key=lambda r: -float(r["metrics"].get(key, float("-inf")) or 0))


def reference_row(ranked: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The row the others are tested against: the first of the ranked rows over at least two folds."""
    return next((r for r in ranked if len(r["folds"]) >= 2), None)


def _level_with(task: str, row: dict[str, Any], top: dict[str, Any], key: str) -> bool:
    """``row`` is not significantly worse than the top row on ``key``: the paired t interval of their per-fold
    differences (over at least two common folds, the same protocol) contains 0."""
    from mot_bench.leaderboard.compare import paired

    if row.get("protocol") != top.get("protocol"):
        return False
    comparison = paired(task, row, top, key)
    return comparison.n >= 2 and not comparison.significant


def _level_note(data: dict[str, Any], head: list[str], body: list[list[str]]) -> list[str]:
    if not any(cells[0].endswith(" " + LEVEL_MARK) for cells in body):
        return []
    reference = reference_row(ranked_rows(data, head[2]))
    assert reference is not None
    return [f"{LEVEL_MARK}: not significantly different from {reference['method']} (the top row over at least two "
            f"folds) on {head[2]}: the 95 % paired t interval of the per-fold differences, over the folds both rows "
            "have, contains 0 (`mot-bench leaderboard --compare`); rows sharing fewer than two folds with it are not "
            "tested.", ""]


def render_markdown(data: dict[str, Any]) -> str:
    head, body = table_rows(data)
    lines = [
        f"### {data['task']} — {data['benchmark']}, protocol {data['protocol']}",
        "",
        *TASKS[data["task"]].heading(data),
        "Mean ± std over the number of folds given per row; ratios in percent. "
        "Generated by `mot-bench leaderboard --update`; do not edit.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" for _ in head) + "|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    notes = _level_note(data, head, body)[:1] + _fps_note(head, body)
    return "\n".join(lines + [line for note in notes for line in ("", note)]) + "\n"


def _fps_note(head: list[str], body: list[list[str]]) -> list[str]:
    if "fps" not in head:
        return []
    missing = " (\"-\": a row made before speeds were recorded)" if any(row[-1] == "-" for row in body) else ""
    return ["fps: the tracker's own `update()` frames per second over the row's folds (decoding, detection and "
            "scoring excluded), measured when the row was made by `--update` on that machine and its `--workers`; "
            f"machine-dependent, so never part of `--check`{missing}."]


def render_terminal(data: dict[str, Any]) -> str:
    head, body = table_rows(data)
    widths = [max(len(x) for x in col) for col in zip(head, *body)] if body else [len(h) for h in head]
    fmt = lambda row: "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths)))  # noqa: E731
    out = [f"{data['task']} — {data['benchmark']} ({data['protocol']})", fmt(head), "-" * (sum(widths) + 2 * len(widths))]
    out += [fmt(row) for row in body]
    return "\n".join(out)


def all_boards(board: Path) -> list[dict[str, Any]]:
    benchmark = _raw_methods(board)["benchmark"]  # showing a board parses no declaration
    protocol = _protocol_of(benchmark)
    out = []
    for task in TASKS:
        path = board_file(board, benchmark, protocol, task)
        if path.is_file():
            out.append(load_rows(path))
    return out


def _fold_numbers(row: dict[str, Any]) -> list[Any]:
    """The folds a row is over, as numbers where they are (the stored keys are strings)."""
    return sorted((int(k) if str(k).isdigit() else k for k in row["folds"]), key=lambda k: (isinstance(k, str), k))


def json_rows(board: Path) -> list[dict[str, Any]]:
    """Every row of every task, with the folds it is over (``folds``, ``n_folds``: a 1-fold row is not a 5-fold
    one) and, where recorded, its speed and what made it (``provenance``)."""
    return [
        {"benchmark": r["benchmark"], "task": r["task"], "method": r["method"], "metrics": r["metrics"],
         "std": r["std"], "folds": _fold_numbers(r), "n_folds": len(r["folds"]), "protocol": r["protocol"],
         "config": r["config"], "code_version": r["code_version"], "date": r["date"], "libraries": r["libraries"],
         "metrics_version": r["metrics_version"], "speed": r.get("speed"), "provenance": r.get("provenance")}
        for data in all_boards(board) for r in data["rows"]
    ]


def update_readme(board: Path, readme: Path) -> bool:
    """Replace the README's generated leaderboard section (between the markers), if it has one."""
    if not readme.is_file():
        return False
    text = readme.read_text(encoding="utf-8")
    if README_START not in text or README_END not in text:
        return False
    tables = "\n".join(render_markdown(d) for d in all_boards(board))
    head, _, rest = text.partition(README_START)
    _, _, tail = rest.partition(README_END)
    write_text_atomic(readme, f"{head}{README_START}\n{tables}{README_END}{tail}")
    return True
