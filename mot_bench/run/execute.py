"""A whole run: its plan's cells played through an executor, outputs on disk, metrics per fold and over folds.

Which module does what: :mod:`mot_bench.protocol` picks the splits, folds and cells; :mod:`mot_bench.run.spec`
resolves a request once into a plan; this module runs a plan (output folder, resume, executor);
:mod:`mot_bench.run.sequence` plays one sequence; :mod:`mot_bench.run.aggregate` and
:mod:`mot_bench.run.table` combine and print the results. The folder's layout is :mod:`mot_bench.run.layout`'s;
every file is written atomically, so an interrupted run never leaves half a file.

A cell whose JSON exists with status "ok" under the same configuration is reused on a re-run (resume, said on
stderr: "reused N finished cells") only while its key is unchanged (:mod:`mot_bench.run.provenance`: the tracker's
and detector's code, the model files they loaded, the sequence's input files, mot-bench's code and the metrics
version); a cell whose key moved is played again and one line says which part moved ("tracker code changed
(mytr.py): 6 finished cell(s) ... played again"). A folder holding a run of another configuration is refused (one
line naming what differs) unless ``overwrite`` is asked for; then its old cells and result files are removed
first, whatever its configuration.
"""
from __future__ import annotations

import dataclasses
import json
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from mot_bench.errors import ConfigError
from mot_bench.data.sequence import Dataset
from mot_bench.data.specs import share_dataset, worker_dataset
from mot_bench.parallel import Executor
from mot_bench.provenance import code_version, library_versions
from mot_bench.io import write_json_atomic
from mot_bench.protocol import Cell
from mot_bench.run.aggregate import aggregate, combined_row, finite
from mot_bench.run.layout import CONFIG, METRICS, cell_path, cell_records, overlay_path, result_path
from mot_bench.progress import Progress, note
from mot_bench.run.sequence import CellResult, RunSpec, run_cell
from mot_bench.run.spec import RunPlan, RunRequest, plan_run

__all__ = ["RunOutcome", "RunRequest", "cell_path", "code_version", "execute_plan", "execute_run", "library_versions",
           "prepare_output", "result_path", "run_cells"]


@dataclass
class RunOutcome:
    output: Path
    config: dict[str, Any]
    results: list[CellResult]
    metrics: dict[str, Any]
    reused: int = 0
    provenance: dict[str, Any] = field(default_factory=dict)  # the run's code and model digests (config.json)
    warnings: list[str] = field(default_factory=list)  # said on stderr while planning or running, one line each

    def ok_cells(self) -> list[CellResult]:
        return [r for r in self.results if r.status == "ok"]

    def failed_cells(self) -> list[CellResult]:
        return [r for r in self.results if r.status != "ok"]

    def combined_json(self) -> dict[str, Any]:
        """The combined metrics as one flat object (keys as ``mot-bench eval --json``); {} if nothing scored.

        Over several folds each value is the mean over folds (counts then are means too).
        """
        return combined_row(self.metrics)

    @property
    def scored(self) -> bool:
        """Whether any played sequence had ground truth to score (a ``video:`` run has none)."""
        return bool(self.metrics.get("folds"))

    def written_files(self) -> list[Path]:
        """The result files (and overlay videos of sequences without ground truth) of the finished cells."""
        out = []
        for res in self.ok_cells():
            out.append(result_path(self.output, res.cell))
            if overlay_path(self.output, res.cell).is_file():
                out.append(overlay_path(self.output, res.cell))
        return out

    def unscored_summary(self) -> dict[str, Any]:
        """What a run without ground truth produced: tracks (distinct ids per sequence), boxes, frames, files."""
        tracks = [r.tracks for r in self.ok_cells() if r.tracks is not None]
        return {"tracks": sum(len(np.unique(t.ids)) for t in tracks), "boxes": sum(len(t) for t in tracks),
                "frames": sum(int(r.frames) for r in self.ok_cells()), "files": [str(p) for p in self.written_files()]}

    def unscored_line(self) -> str:
        """``nothing scored (no ground truth): N tracks (B boxes) in M frames, written to ...``."""
        s = self.unscored_summary()
        return (f"nothing scored (no ground truth): {s['tracks']} tracks ({s['boxes']} boxes) in {s['frames']} "
                f"frames, written to {', '.join(s['files']) or 'nothing'}")

    def report_json(self) -> dict[str, Any]:
        """``mot-bench run --json``: the combined metrics plus ``failed`` (cell and reason each), ``partial``,
        ``scored`` (false without ground truth: then ``tracks``, ``boxes``, ``frames`` and ``files`` instead of
        metrics), ``warnings`` (one line each: e.g. a model applied to data unlike its training data) and
        ``speed`` (the tracker's and the detector's own frames per second, boxes per frame).

        ``partial`` is true when any cell failed: the means are then over the cells that finished only.
        """
        from mot_bench.partial import failure

        failed = [failure("cell", r.cell.key, r.error or "") for r in self.failed_cells()]
        out = {**self.combined_json(), "failed": failed, "partial": bool(failed), "scored": self.scored,
               "warnings": list(self.warnings), "speed": (self.metrics.get("speed") or {}).get("combined")}
        if not self.scored:
            out.update(self.unscored_summary())
        return out


def run_cell_by_spec(dataset_spec: str, skip_bad: bool, cell: Cell, spec: RunSpec) -> CellResult:
    """A worker's cell: the dataset rebuilt from its name (or inherited), the cell played."""
    return run_cell(worker_dataset(dataset_spec, skip_bad), cell, spec)


def run_cells(dataset: Dataset, dataset_spec: str, skip_bad: bool, cells: list[Cell], spec: RunSpec,
              executor: Executor | None = None, progress: Progress | None = None) -> Iterator[CellResult]:
    """Yield the result of every cell, in the order given, advancing ``progress`` as cells play.

    In this process a cell advances it frame by frame; from a worker (pool or Ray) its result advances it by
    the cell's length. Which happens is decided here, where the cells run, so no frame is counted twice.
    """
    if executor is not None and executor.parallel:
        share_dataset(dataset, dataset_spec, skip_bad)  # forked workers inherit it, no reload
        results = executor.map(run_cell_by_spec, [(dataset_spec, skip_bad, cell, spec) for cell in cells])
    else:
        on_frame = progress.frame if progress is not None else None
        results = (run_cell(dataset, cell, spec, on_frame=on_frame) for cell in cells)
    for res in results:
        if progress is not None:
            progress.cell_done(dataset[res.cell.sequence].info.length)
        yield res


# --- the output folder --------------------------------------------------------------------------------

def _canonical(obj: Any) -> Any:
    return json.loads(json.dumps(obj, sort_keys=True, default=str))


def _differences(old: dict[str, Any], new: dict[str, Any], order: list[str], limit: int = 3) -> list[str]:
    out = []
    for key in [*order, *sorted(set(old) - set(order))]:  # in the config's order: the tracker first
        a, b = old.get(key), new.get(key)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{key}.{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        else:
            out.append(f"{key}: {a!r} -> {b!r}")
    return out[:limit] + ([f"{len(out) - limit} more"] if len(out) > limit else [])


def _clear_old_run(output: Path) -> None:
    """Remove the cells, result files and metrics of the run recorded in ``output`` (``--overwrite``)."""
    for stale in cell_records(output):
        try:
            summary = json.loads(stale.read_text())
            old = result_path(output, Cell(summary.get("fold"), str(summary.get("sequence"))))
            if old.is_file() and old.resolve().is_relative_to(output.resolve()):
                old.unlink()
        except (OSError, ValueError, TypeError):
            pass
        stale.unlink()
    (output / METRICS).unlink(missing_ok=True)


def prepare_output(output: Path, config: dict[str, Any], overwrite: bool = False) -> bool:
    """Whether ``output``'s finished cells may be reused; refuses a folder holding another run's cells.

    Returns True for a folder of the same configuration (resume), False for a new or cleared one.
    """
    old_config = output / CONFIG
    has_cells = bool(cell_records(output))
    if not old_config.is_file():
        if has_cells and not overwrite:
            raise ConfigError(f"--output {output}: holds cells/ but no config.json (not a finished mot-bench run "
                              "folder); choose another --output, or --overwrite to replace it")
        if has_cells:
            _clear_old_run(output)
        return False
    try:
        previous = json.loads(old_config.read_text()).get("run")
    except (OSError, ValueError, AttributeError) as exc:
        if not overwrite:
            raise ConfigError(f"--output {output}: config.json is unreadable ({type(exc).__name__}); choose another "
                              "--output, or --overwrite to replace it") from None
        previous = None
    if isinstance(previous, dict) and _canonical(previous) == _canonical(config) and not overwrite:
        return True
    if not overwrite:
        what = "; ".join(_differences(previous, _canonical(config), list(config))) if isinstance(previous, dict) else "unknown"
        raise ConfigError(f"--output {output}: holds a run of another configuration ({what}); choose another "
                          "--output, or --overwrite to replace it")
    _clear_old_run(output)
    return False


# --- the run ------------------------------------------------------------------------------------------

def execute_run(request: RunRequest, progress: bool = True) -> RunOutcome:
    """Plan ``request`` (:func:`~mot_bench.run.spec.plan_run`) and run it; see the module docstring for the folder."""
    return execute_plan(plan_run(request, progress=progress), progress=progress)


def execute_plan(plan: RunPlan, progress: bool = True) -> RunOutcome:
    from mot_bench.data.mot import read_mot_results, write_mot_results
    from mot_bench.metrics import METRICS_VERSION
    from mot_bench.overlay import write_overlay_video

    request, dataset, output = plan.request, plan.dataset, plan.output
    config = plan.config()
    keys = {cell.key: plan.keys.key(cell) for cell in plan.cells}
    provenance = plan.keys.run_record()
    reusable = prepare_output(output, config, overwrite=request.overwrite)
    write_json_atomic(output / CONFIG, {
        "run": config, "code_version": code_version(), "libraries": library_versions(), "provenance": provenance,
        "command": sys.argv if sys.argv and "mot-bench" in Path(sys.argv[0]).name else None,
    })

    results: dict[str, CellResult] = {}
    pending: list[Cell] = []
    first_play: dict[str, Cell] = {}  # fold-independent trackers: each video is played once
    copies: list[tuple[Cell, Cell]] = []
    replayed: Counter[str] = Counter()  # why a finished cell was played again -> how many
    for cell in plan.cells:
        done, stale = _load_done_cell(output, cell, keys[cell.key], read_mot_results) if reusable else (None, None)
        if stale is not None:
            replayed[stale] += 1
        if done is not None:
            results[cell.key] = done
        elif not plan.spec.fold_aware and cell.sequence in first_play:
            copies.append((cell, first_play[cell.sequence]))
        else:
            pending.append(cell)
            first_play.setdefault(cell.sequence, cell)
    reused = len(results)
    if progress:
        for reason, count in replayed.items():
            note(f"{reason}: {count} finished cell(s) in {output} played again")
        if reused:
            note(f"reused {reused} finished cell(s) in {output} (same code, models, data and configuration); "
                 f"{len(pending)} to play")

    def finish(res: CellResult) -> None:
        if res.status == "ok" and res.tracks is not None:
            write_mot_results(result_path(output, res.cell), res.tracks)
            seq = dataset[res.cell.sequence]
            if seq.gt is None and seq.has_frames:  # nothing to score: show the tracks instead
                write_overlay_video(seq, res.tracks, overlay_path(output, res.cell))
        write_json_atomic(cell_path(output, res.cell), {**res.summary(), "provenance": keys[res.cell.key]})
        results[res.cell.key] = res

    bar = Progress(sum(dataset[c.sequence].info.length for c in pending), len(pending), plan.spec.tracker_plugin.name,
                   enabled=progress)
    try:
        for res in run_cells(dataset, request.dataset, request.skip_bad, pending, plan.spec,
                             Executor(request.executor, request.workers, request.address), progress=bar):
            finish(res)
    except BaseException:
        bar.close(final_line=False)  # the error is the one line to read
        raise
    bar.close()
    for cell, source in copies:
        if source.key in results:
            played = results[source.key]
            finish(dataclasses.replace(played, cell=cell))  # the same play, its speed included

    ordered = [results[c.key] for c in plan.cells]
    metrics = aggregate(ordered)
    metrics["metrics_version"] = METRICS_VERSION
    metrics["provenance"] = {**provenance, "inputs": {c.key: keys[c.key]["inputs"] for c in plan.cells}}
    write_json_atomic(output / METRICS, finite(metrics))
    return RunOutcome(output, config, ordered, metrics, reused, provenance, list(plan.warnings))


def _load_done_cell(output: Path, cell: Cell, key: dict[str, Any],
                    read_results: Any) -> tuple[CellResult | None, str | None]:
    """The finished cell of ``output`` when its recorded key equals ``key``; else (None, why it is played again),
    or (None, None) when there is no finished cell to reuse."""
    from mot_bench.provenance import compare

    path = cell_path(output, cell)
    result_file = result_path(output, cell)
    if not path.is_file() or not result_file.is_file():
        return None, None
    try:
        summary = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None, None
    if summary.get("status") != "ok":
        return None, None
    stale = compare(summary.get("provenance"), key)
    if stale is not None:
        return None, stale
    return CellResult.from_summary(cell, summary, read_results(result_file)), None
