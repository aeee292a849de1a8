"""Assembling a report from run folders: sections, figures and the overlay GIF, then HTML or Markdown on disk."""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from mot_bench import __version__
from mot_bench.errors import ConfigError, MotBenchError
from mot_bench.io import write_bytes_atomic, write_text_atomic
from mot_bench.metrics import families
from mot_bench.metrics.families import COUNT_KEYS, display_keys
from mot_bench import plotting as plots
from mot_bench.report.document import Alert, Block, Details, Heading, Image, Table, Text
from mot_bench.report.gif import DEFAULT_FRAMES, MAX_BYTES, TRAIL_FRAMES, OverlayGif, Panel, render_overlay_gif
from mot_bench.report.runs import Run, comparability_warnings, load_runs, sequence_set_difference

FORMATS = ("html", "md")
# every tracking key list comes from the metric families (mot_bench.metrics.families)
TABLE_KEYS = display_keys("report")
RATIO_KEYS = tuple(k for k in TABLE_KEYS if k not in COUNT_KEYS)
COUNT_TABLE_KEYS = tuple(k for k in TABLE_KEYS if k in COUNT_KEYS)
FOLD_KEYS = display_keys("report_folds")
SEQUENCE_TABLE_KEYS = ("MOTA", "IDF1", "HOTA", "IDSW", "FP", "FN")
LOWER_IS_BETTER = families.LOWER_IS_BETTER
REID_KEYS = ("mAP", "Rank-1", "Rank-20", "MeanDirection")
OOD_KEYS = ("AUC-PR", "AUROC", "AUPR-OUT", "FPR95")
MAX_PANELS = 6  # methods side by side in the overlay GIF (more would shrink each below readability)


@dataclass
class Report:
    """What :func:`build_report` wrote: the report file, every file, the warnings shown, the pictures."""

    path: Path
    files: list[Path]
    warnings: list[str]
    figures: dict[str, bytes] = field(default_factory=dict)  # file name -> PNG bytes
    gif: OverlayGif | None = None


# --- formatting ---------------------------------------------------------------------------------------

def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def fmt_value(key: str, mean: Any, std: Any = None, folds: int = 1) -> str:
    """Ratios in percent (one decimal); counts as whole numbers per fold (the fold's total, or the mean and std
    over folds rounded to integers: a fractional count reads as false precision); ``± std`` over several folds."""
    if not _number(mean):
        return "-"
    count = key in COUNT_KEYS
    if folds <= 1 or not _number(std):
        return f"{int(round(mean))}" if count else f"{100 * mean:.1f}"
    return f"{int(round(mean))} ± {int(round(std))}" if count else f"{100 * mean:.1f} ± {100 * std:.1f}"


def fmt_delta(key: str, delta: Any) -> str:
    """A difference against the first run: percentage points for ratios, counts per fold for counts."""
    if not _number(delta):
        return "-"
    text = f"{int(round(delta)):+d}" if key in COUNT_KEYS else f"{100 * delta:+.1f}"
    return text.lstrip("+-") if text.lstrip("+-") in ("0", "0.0") else text


def _best_cells(values: list[list[Any]], keys: Sequence[str], offset: int) -> set[tuple[int, int]]:
    """(row, column) of the best mean in each column, when two or more rows compete."""
    bold = set()
    for c, key in enumerate(keys):
        column = [(r, v) for r, v in enumerate(row[c] for row in values) if _number(v)]
        if len(column) < 2 or len({v for _, v in column}) == 1:
            continue
        best = (min if key in LOWER_IS_BETTER else max)(v for _, v in column)
        bold |= {(r, c + offset) for r, v in column if v == best}
    return bold


def _fold_stats(folds: dict[str, dict[str, Any]], key: str) -> tuple[float | None, float | None, int]:
    values = [float(f[key]) for f in folds.values() if _number(f.get(key))]
    if not values:
        return None, None, 0
    return float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else 0.0, len(values)


def _params(params: Any) -> str:
    if not isinstance(params, dict) or not params:
        return "defaults" if params == {} else "-"
    return ", ".join(f"{k}={v}" for k, v in sorted(params.items()))


def _folds_text(folds: Any) -> str:
    if not folds:
        return "-"
    if isinstance(folds, list) and len(folds) > 3 and folds == list(range(folds[0], folds[0] + len(folds))):
        return f"{folds[0]}-{folds[-1]} ({len(folds)})"
    return ", ".join(str(f) for f in folds) if isinstance(folds, list) else str(folds)


def _delta_table(labels: Sequence[str], means: list[list[Any]], keys: Sequence[str], what: str) -> Table:
    """Each later run minus the first, per metric; cells tagged better / worse by the metric's direction."""
    rows, styles = [], {}
    for r, (label, row) in enumerate(zip(labels[1:], means[1:])):
        cells = [label]
        for c, (key, value, base) in enumerate(zip(keys, row, means[0])):
            delta = value - base if _number(value) and _number(base) else None
            cells.append(fmt_delta(key, delta))
            if delta and fmt_delta(key, delta) not in ("0", "0.0"):
                better = delta < 0 if key in LOWER_IS_BETTER else delta > 0
                styles[(r, c + 1)] = "better" if better else "worse"
        rows.append(cells)
    return Table(["method", *(f"Δ {k}" for k in keys)], rows,
                 caption=f"Difference against the first run, {labels[0]}: {what}. Green: better, red: worse.",
                 styles=styles)


def _href(target: Path, out_dir: Path) -> str:
    """``target`` relative to the report's folder, so the links keep working when runs and report move together."""
    return Path(os.path.relpath(target.resolve(), out_dir.resolve())).as_posix()


def _common(runs: Sequence[Run], key: str, missing: str = "-") -> str:
    """The runs' one value of ``key``; ``differs`` when they differ (a run without one, e.g. no protocol on data
    without folds, differs from one with it); ``missing`` when none has one."""
    values = list(dict.fromkeys(None if r.settings.get(key) is None else str(r.settings.get(key)) for r in runs))
    if len(values) > 1:
        return "differs"
    return values[0] if values and values[0] is not None else missing


def _fold_count_text(run: Run) -> str:
    """A run's number of folds, or ``none`` for data without protocol folds (its one combined row is the run's)."""
    return "none" if run.settings.get("folds") is None else str(run.fold_count)


# --- sections -----------------------------------------------------------------------------------------

def _header(runs: Sequence[Run], warnings: list[str], out_dir: Path) -> list[Block]:
    tracking = [r for r in runs if r.metrics is not None] or list(runs)
    folds = list(dict.fromkeys(_folds_text(r.settings.get("folds")) for r in tracking))
    summary = (f"Dataset {_common(tracking, 'dataset')} · protocol "
               f"{_common(tracking, 'protocol', missing='none (data without protocol folds)')} · "
               f"split {_common(tracking, 'split')} · folds "
               f"{(folds[0] if folds[0] != '-' else 'none') if len(folds) == 1 else 'differ'} · "
               f"metrics version {_common(tracking, 'metrics_version')}")
    when = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    blocks: list[Block] = [Text(summary),
                           Text(f"{len(runs)} run folder(s); report made {when} by mot-bench {__version__}.",
                                note=True)]
    blocks += [Alert(w) for w in warnings]
    rows, links = [], {}
    for i, r in enumerate(runs):
        s = r.settings
        scored = (f"{len(r.sequences)}" + (f" ({len(r.failed)} failed)" if r.failed else "")
                  if r.metrics is not None else "-")
        files = [(r.path.resolve().name, r.path)] + [
            (name, r.path / name) for name in ("config.json", "metrics.json", "reid.json", "ood.json")
            if (r.path / name).is_file()]
        links[(i, 10)] = [(text, _href(target, out_dir)) for text, target in files]
        rows.append([r.label, str(s.get("tracker") or "-"), str(s.get("detector") or "-"),
                     str(s.get("dataset") or "-"), str(s.get("protocol") or "none"), str(s.get("split") or "-"),
                     _folds_text(s.get("folds")) if s.get("folds") is not None else "none",
                     str(s.get("seed", "-")), scored, str(r.config.get("code_version") or "-"),
                     ", ".join(text for text, _ in files)])
    blocks += [Heading("Runs"), Table(["method", "tracker", "detector", "dataset", "protocol", "split", "folds", "seed",
                                       "sequences scored", "code version", "files"], rows, links=links)]
    blocks += _parameters(runs)
    libraries = []
    for r in runs:
        libs = r.config.get("libraries")
        if isinstance(libs, dict) and libs:
            libraries.append([r.label, ", ".join(f"{k} {v}" for k, v in sorted(libs.items()))])
    if libraries:
        blocks.append(Details("Libraries", [Table(["method", "versions"], libraries)]))
    return blocks


def _parameters(runs: Sequence[Run]) -> list[Block]:
    """Tracker parameters once per run; detector parameters once when every run used the same detector setting."""
    blocks: list[Block] = []
    trackers = [[r.label, str(r.settings.get("tracker")), _params(r.settings.get("tracker_params"))]
                for r in runs if r.settings.get("tracker")]
    if trackers:
        blocks += [Heading("Parameters", 3), Table(["method", "tracker", "tracker parameters"], trackers)]
    detectors = {r.label: (str(r.settings.get("detector")), _params(r.settings.get("detector_params")))
                 for r in runs if r.settings.get("detector")}
    if len(set(detectors.values())) == 1:
        name, params = next(iter(detectors.values()))
        every = "every run" if len(detectors) == len(runs) else ", ".join(detectors)
        blocks.append(Text(f"Detector for {every}: {name} ({params})."))
    elif detectors:
        blocks.append(Table(["method", "detector", "detector parameters"],
                            [[label, name, params] for label, (name, params) in detectors.items()]))
    return blocks


def _summaries(runs: Sequence[Run]) -> list[plots.MethodSummary]:
    return [plots.MethodSummary(r.label, r.metrics.get("combined") or {}, r.metrics.get("combined_std") or {},
                                {k: r.fold_values(k) for k in (*plots.BAR_KEYS, "IDSW")}, r.fold_count)
            for r in runs]


def _scored_line(run: Run) -> str:
    s = run.settings
    where = (f"fold(s) {_folds_text(s.get('folds'))} of the {s.get('split') or '-'} split of {s.get('dataset') or '-'}"
             if s.get("folds") is not None else f"every sequence of {s.get('dataset') or '-'} (no protocol folds)")
    failed = f"; {len(run.failed)} failed (left out)" if run.failed else ""
    return f"{run.label}: {len(run.sequences)} sequence(s) scored, {where}{failed}."


def _tracking(runs: Sequence[Run], figures: dict[str, bytes]) -> list[Block]:
    runs = [r for r in runs if r.metrics is not None]
    if not runs:
        return []
    blocks: list[Block] = [Heading("Tracking")]
    blocks += [Text("Sequences scored — " + _scored_line(r)) for r in runs]
    scored = [r for r in runs if r.metrics.get("combined")]
    if not scored:
        if any(r.failed for r in runs):
            return blocks + [Text("No sequence of any run was scored (see the failed cells below).")]
        return blocks + [Text("Nothing to score: the dataset has no ground truth. The overlay shows the tracks.")]
    difference = sequence_set_difference(scored)
    ranked = len(scored) > 1 and not difference
    if difference:
        blocks.append(Alert("Not ranked: the runs scored different sequences, so their numbers are not comparable "
                            "and no best values or differences are shown. " + "; ".join(difference) + ".",
                            blocking=True))
    labels = [r.label for r in scored]
    several = max(r.fold_count for r in scored) > 1
    foldless = all(r.settings.get("folds") is None for r in scored)
    unit = "run" if foldless else "fold"
    for keys, caption in (
            (RATIO_KEYS, "Ratios in percent. " + ("Mean ± std over folds of each fold's combined metrics. "
                                                  if several else f"Combined over the {unit}'s sequences. ")),
            (COUNT_TABLE_KEYS, (f"Counts: the {unit}'s total" if not several else "Counts per fold: the fold's total")
             + (", or mean ± std over folds, rounded. " if several else ". "))):
        means = [[r.metrics["combined"].get(k) for k in keys] for r in scored]
        rows = [[r.label, _fold_count_text(r)] + [fmt_value(k, r.metrics["combined"].get(k),
                                                          (r.metrics.get("combined_std") or {}).get(k), r.fold_count)
                                                for k in keys] for r in scored]
        bold = _best_cells(means, keys, 2) if ranked else set()
        blocks.append(Table(["method", "folds", *keys], rows, bold,
                            caption + ("Best value per column in bold." if ranked else "")))
        if ranked:
            blocks.append(_delta_table(labels, means, keys, "percentage points" if keys is RATIO_KEYS
                                       else "counts per fold"))
    unscored = [r.label for r in runs if not r.metrics.get("combined")]
    if unscored:
        blocks.append(Text(f"Not in the table (no sequence scored): {', '.join(unscored)}.", note=True))
    folds = {json.dumps(r.settings.get("folds")) for r in scored}
    only = scored[0].settings.get("folds") if len(folds) == 1 else None
    note = f"fold {only[0]}, {scored[0].settings.get('split', 'test')} split" \
        if isinstance(only, list) and len(only) == 1 else ""
    summaries = _summaries(scored)
    figures["metrics.png"] = plots.metric_bars(summaries, note=note)
    blocks.append(Image("metrics.png", figures["metrics.png"], "combined metrics per method",
                        "Higher is better for all of them. " + ("Error bars: std over folds." if several else "")))
    figures["hota_idsw.png"] = plots.hota_idsw(summaries)
    blocks.append(Image("hota_idsw.png", figures["hota_idsw.png"], "HOTA and identity switches per method",
                        "HOTA (higher is better) and IDSW per fold (lower is better)"
                        + (": bars are means over folds, error bars the std, dots single folds." if several
                           else ".")))
    cells = [r.sequences for r in runs]
    if any(cells):
        figures["sequences.png"] = plots.sequence_dots([r.label for r in runs], cells)
        blocks.append(Heading("Per sequence", 3))
        blocks.append(Image("sequences.png", figures["sequences.png"], "MOTA, IDF1, HOTA and IDSW per sequence",
                            "One row per played sequence (fold/sequence), one marker per method."))
    return blocks


def _per_fold_details(runs: Sequence[Run], out_dir: Path) -> list[Block]:
    runs = [r for r in runs if r.metrics is not None and r.metrics.get("folds")]
    blocks: list[Block] = []
    if any(len(r.metrics["folds"]) > 1 for r in runs):
        rows = [[r.label, f"fold {fold}"] + [fmt_value(k, m.get(k)) for k in FOLD_KEYS]
                for r in runs for fold, m in r.metrics["folds"].items()]
        blocks.append(Details("Combined metrics of each fold", [Table(["method", "fold", *FOLD_KEYS], rows)]))
    keys: list[str] = []
    for r in runs:
        keys.extend(k for k in r.sequences if k not in keys)
    if keys:
        rows, links = [], {}
        for key in keys:
            for r in runs:
                if key not in r.sequences:
                    continue
                m = r.sequences[key]
                rows.append([key, r.label, *[fmt_value(k, m.get(k)) for k in SEQUENCE_TABLE_KEYS], "-"])
                if r.result_file(key).is_file():
                    rows[-1][-1] = f"{key.split('/')[-1]}.txt"
                    links[(len(rows) - 1, len(rows[-1]) - 1)] = [(rows[-1][-1], _href(r.result_file(key), out_dir))]
        blocks.append(Details("Metrics and result file of each sequence",
                              [Table(["sequence", "method", *SEQUENCE_TABLE_KEYS, "result file"], rows,
                                     caption="Result files in MOTChallenge format, linked relative to this report.",
                                     links=links)]))
    return blocks


def _failed(runs: Sequence[Run]) -> list[Block]:
    runs = [r for r in runs if r.metrics is not None]
    if not runs:
        return []
    rows = [[r.label, key, str(reason)] for r in runs for key, reason in r.failed.items()]
    if not rows:
        return [Heading("Failed cells"), Text("None: every sequence of every run was played to the end.")]
    return [Heading("Failed cells"),
            Text("These cells are left out of every number above.", note=True),
            Table(["method", "cell", "reason"], rows)]


def _result_table(runs: Sequence[Run], source: Callable[[Run], dict[str, Any] | None],
                  keys: Sequence[str], extra: Callable[[Run], list[str]] | None = None,
                  extra_header: Sequence[str] = ()) -> list[Block]:
    present = [k for k in keys if any(_fold_stats(source(r)["folds"], k)[2] for r in runs)]
    rows, means = [], []
    for r in runs:
        folds = source(r)["folds"]
        stats = [_fold_stats(folds, k) for k in present]
        means.append([m for m, _, _ in stats])
        rows.append([r.label, str(len(folds)), *(extra(r) if extra else []),
                     *[fmt_value(k, m, s, n) for k, (m, s, n) in zip(present, stats)]])
    offset = 2 + len(extra_header)
    several = any(len(source(r)["folds"]) > 1 for r in runs)
    ranked = len({tuple(sorted(source(r)["folds"])) for r in runs}) == 1
    table = Table(["method", "folds", *extra_header, *present], rows,
                  _best_cells(means, present, offset) if ranked else set(),
                  "Percent" + ("; mean ± std over folds." if several else ".")
                  + ("" if ranked or len(runs) < 2 else " Not ranked: the runs cover different folds."))
    blocks: list[Block] = [table]
    if ranked and len(runs) > 1:
        blocks.append(_delta_table([r.label for r in runs], means, present, "percentage points"))
    return blocks


def _reid(runs: Sequence[Run], figures: dict[str, bytes]) -> list[Block]:
    runs = [r for r in runs if r.reid is not None]
    if not runs:
        return []
    blocks: list[Block] = [Heading("Re-identification"), *_result_table(runs, lambda r: r.reid, REID_KEYS)]
    with_cmc = [r for r in runs if any("cmc" in f for f in r.reid["folds"].values())]
    if with_cmc:
        figures["reid_cmc.png"] = plots.cmc_curves(
            [r.label for r in with_cmc], [[f["cmc"] for f in r.reid["folds"].values() if "cmc" in f] for r in with_cmc])
        blocks.append(Image("reid_cmc.png", figures["reid_cmc.png"], "CMC curves",
                            "Share of queries whose first true match is within the first k gallery entries."))
    return blocks


def _ood(runs: Sequence[Run], figures: dict[str, bytes]) -> list[Block]:
    runs = [r for r in runs if r.ood is not None]
    if not runs:
        return []
    has_setting = any(r.ood.get("setting") for r in runs)
    table = _result_table(runs, lambda r: r.ood, OOD_KEYS,
                          (lambda r: [str(r.ood.get("setting") or "-")]) if has_setting else None,
                          ("setting",) if has_setting else ())
    blocks: list[Block] = [Heading("OOD detection"), *table,
                           Text("In-distribution identities are the positive class.", note=True)]
    curves = [r for r in runs if any("precision" in f for f in r.ood["folds"].values())]
    matrices = [r for r in runs if any("confusion" in f for f in r.ood["folds"].values())]
    shares = {round(float(np.sum(_confusion(r)[1]) / max(np.sum(_confusion(r)), 1)), 6) for r in matrices}
    if curves:
        figures["ood_pr.png"] = plots.pr_curves(
            [r.label for r in curves],
            [[plots.PRFold(f["recall"], f["precision"], f.get("AUC-PR")) for f in r.ood["folds"].values()
              if "precision" in f] for r in curves],
            chance=shares.pop() if len(shares) == 1 else None)
        blocks.append(Image("ood_pr.png", figures["ood_pr.png"], "OOD precision / recall curves",
                            "One line per fold; the legend gives the mean AUC-PR."))
    if matrices:
        notes = []
        for r in matrices:
            folds = [f for f in r.ood["folds"].values() if "confusion" in f]
            thresholds = [f["threshold"] for f in folds if _number(f.get("threshold"))]
            note = f"summed over {len(folds)} folds" if len(folds) > 1 else \
                (f"threshold {thresholds[0]:.4g}" if thresholds else "")
            notes.append(note)
        figures["ood_confusion.png"] = plots.confusion_matrices([r.label for r in matrices],
                                                                [_confusion(r) for r in matrices], notes)
        blocks.append(Image("ood_confusion.png", figures["ood_confusion.png"], "ID/OOD confusion matrices",
                            "Rows: true class; columns: decision at the run's threshold (score ≥ threshold: ID)."))
    return blocks


def _confusion(run: Run) -> np.ndarray:
    return np.sum([np.asarray(f["confusion"], dtype=float) for f in run.ood["folds"].values() if "confusion" in f],
                  axis=0)


# --- the overlay GIF ----------------------------------------------------------------------------------

def _cell_for(run: Run, wanted: str) -> str | None:
    """The run's cell showing ``wanted`` (``fold<K>/<seq>`` or ``<seq>``): exact, else the sequence in any fold."""
    played = run.played
    if wanted in played:
        return wanted
    name = wanted.split("/")[-1]
    return next((k for k in played if k.split("/")[-1] == name), None)


def _overlay(runs: Sequence[Run], sequence: str | None, frames: int, start: int, max_bytes: int,
             warnings: list[str]) -> tuple[list[Block], OverlayGif | None]:
    from mot_bench.data.mot import read_mot_results
    from mot_bench.data.specs import load_dataset

    tracking = [r for r in runs if r.metrics is not None]
    if sequence is None:
        firsts = [k for r in tracking for k in r.played]
        if not firsts:
            warnings.append("no result file to draw an overlay GIF from")
            return [], None
        wanted = firsts[0]
    else:
        wanted = sequence
        if not any(_cell_for(r, wanted) for r in tracking):
            played = list(dict.fromkeys(k for r in tracking for k in r.played))
            shown = ", ".join(played[:6]) + (", ..." if len(played) > 6 else "")
            raise ConfigError(f"--gif-sequence {sequence!r}: no run played it (played: {shown or 'none'})")
    datasets: dict[str, Any] = {}
    panels = []
    for r in tracking:
        key = _cell_for(r, wanted)
        if key is None:
            why = "its cell failed" if any(k.split("/")[-1] == wanted.split("/")[-1] for k in r.failed) \
                else "no result file"
            warnings.append(f"{r.label}: {why} for {wanted}; left out of the overlay GIF")
            continue
        spec = r.dataset or "synthetic"
        try:
            if spec not in datasets:
                datasets[spec] = load_dataset(spec)
            seq = datasets[spec][key.split("/")[-1]]
        except (MotBenchError, KeyError) as exc:
            if sequence is not None:
                raise ConfigError(f"--gif-sequence {sequence!r}: cannot load its frames: {exc}") from None
            warnings.append(f"{r.label}: cannot load {key} from dataset {spec!r} ({exc}); no overlay GIF")
            continue
        if not seq.has_frames:
            warnings.append(f"{r.label}: dataset {spec!r} has no frames for {key}; no overlay GIF")
            continue
        panels.append((key, Panel(r.label, seq, read_mot_results(r.result_file(key)))))
    if not panels:
        return [], None
    if len(panels) > MAX_PANELS:
        warnings.append(f"the overlay GIF shows the first {MAX_PANELS} of {len(panels)} methods")
        panels = panels[:MAX_PANELS]
    keys = list(dict.fromkeys(k for k, _ in panels))
    notes = [f"sequence {keys[0]}" if len(keys) == 1 else "sequences differ per method", "",
             "thin white box: ground truth" if any(p.seq.gt is not None for _, p in panels) else "no ground truth",
             "coloured box, number: track, id",
             f"line: the track's last {TRAIL_FRAMES} frames", ""]
    for key, panel in panels:
        m = next(r for r in tracking if r.label == panel.label).sequences.get(key, {})
        notes.append(f"{panel.label}: MOTA {fmt_value('MOTA', m.get('MOTA'))}%  "
                     f"IDF1 {fmt_value('IDF1', m.get('IDF1'))}%  IDSW {fmt_value('IDSW', m.get('IDSW'))}")
    gif = render_overlay_gif([p for _, p in panels], frames, start, max_bytes, notes=notes)
    where = keys[0] if len(keys) == 1 else ", ".join(f"{p.label}: {k}" for k, p in panels)
    has_gt = any(p.seq.gt is not None for _, p in panels)
    caption = (f"{where}, frames {gif.first_frame}-{gif.first_frame + gif.frames - 1} "
               f"({gif.size[0]}×{gif.size[1]} px, {len(gif.data) / 1e6:.1f} MB). "
               + ("Thin white: ground truth; coloured" if has_gt else "Coloured")
               + f": the tracker's boxes with their ids and the last {TRAIL_FRAMES} frames of each track's "
               "path (feet point). A person whose box changes colour got a new id: a fragmented track or an identity "
               "switch.")
    return [Heading("Tracking overlay", 3), Image("overlay.gif", gif.data, "tracking overlay", caption, "image/gif")], gif


# --- the whole report ---------------------------------------------------------------------------------

def build_report(run_dirs: Sequence[str | Path], out: str | Path | None = None, fmt: str = "html",
                 gif_sequence: str | None = None, gif_frames: int = DEFAULT_FRAMES, gif_start: int = 1,
                 gif: bool = True, max_gif_bytes: int = MAX_BYTES) -> Report:
    """Read the run folders and write ``out/report.html`` (self-contained) or ``out/report.md`` + pictures.

    ``out`` defaults to ``<first run dir>/report``. Bad folders or arguments raise MotBenchError subclasses.
    """
    if fmt not in FORMATS:
        raise ConfigError(f"--format {fmt!r}: expected one of {', '.join(FORMATS)}")
    if gif_frames < 1:
        raise ConfigError(f"--gif-frames {gif_frames}: must be >= 1")
    if gif_start < 1:
        raise ConfigError(f"--gif-start {gif_start}: frames are numbered from 1")
    runs = load_runs(list(run_dirs))
    warnings = comparability_warnings(runs)
    failed = sum(len(r.failed) for r in runs)
    if failed:
        warnings.append(f"{failed} cell(s) failed and are left out of the numbers (see Failed cells)")
    out_dir = Path(out) if out is not None else runs[0].path / "report"
    figures: dict[str, bytes] = {}
    body: list[Block] = _tracking(runs, figures)
    movie: OverlayGif | None = None
    if gif and any(r.metrics is not None for r in runs):
        blocks, movie = _overlay(runs, gif_sequence, gif_frames, gif_start, max_gif_bytes, warnings)
        body += blocks
        if movie is not None:
            figures["overlay.png"] = _png(movie.still)
    body += _reid(runs, figures) + _ood(runs, figures) + _failed(runs) + _per_fold_details(runs, out_dir)
    blocks = _header(runs, warnings, out_dir) + body
    title = "mot-bench report: " + ", ".join(r.label for r in runs)
    files: list[Path] = []
    if fmt == "html":
        from mot_bench.report.html import render_html

        path = out_dir / "report.html"
        write_text_atomic(path, render_html(title, blocks))
        files.append(path)
    else:
        from mot_bench.report.markdown import images, render_markdown

        for image in images(blocks):
            write_bytes_atomic(out_dir / image.name, image.data)
            files.append(out_dir / image.name)
        path = out_dir / "report.md"
        write_text_atomic(path, render_markdown(title, blocks))
        files.append(path)
    return Report(path, files, warnings, figures, movie)


def _png(rgb: np.ndarray) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise MotBenchError("OpenCV could not encode a PNG")
    return buf.tobytes()
