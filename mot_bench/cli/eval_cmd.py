"""``mot-bench eval``: score tracker result files against ground truth with the fixed metrics.

Two forms:
- ``--gt FILE --results FILE``: one sequence. ``--json`` prints one object with the metric keys
  (MOTA, MOTP, IDF1, ..., HOTA, DetA, AssA, GT, extras, ``metrics_version``).
- ``--gt DIR --results DIR``: every GT sequence of DIR against ``RESULTS/<seq>.txt`` (matched by name), plus
  a combined row (counts summed; see :func:`mot_bench.metrics.combine`). DIR is either a MOTChallenge split
  (``DIR/<seq>/gt/gt.txt``) or a folder of annotation files (``DIR/<seq>.txt``; a DIR holding an
  ``annotations/`` or ``annotation/`` folder, as VisDrone and P-DESTRE roots do, means that folder).
  ``--json`` prints ``{"combined": {...}, "sequences": {"<seq>": {...}, ...}}``.

Formats: ``mot`` (MOTChallenge gt.txt; results ``frame,id,x,y,w,h,...``), ``pdestre`` (P-DESTRE annotation
files; results in the MOTChallenge result format that ``mot-bench run`` writes) and ``visdrone``
(VisDrone-MOT annotations; VisDrone or MOTChallenge-style results, pedestrian / unspecified category rows).
Bad input (missing file, malformed line, file vs folder mismatch, a sequence without a result file) is
one line on stderr and exit status 2. So is a number that would be meaningless: ground truth with no
(evaluated) rows, and ground-truth or result rows past the sequence's last frame when it is known
(``seqinfo.ini``'s ``seqLength`` beside a MOTChallenge ``gt/gt.txt``). Result rows past the last annotated
frame when the length is unknown, boxes wholly outside a known image and an empty result file are
scored with a warning line giving the count, and so is a result file that may belong to another sequence (named
for another, or ending far before the ground truth's last frame); ``--json`` carries each warning line in
``warnings``. For folders, ``--keep-going`` scores the sequences that
can be scored, lists the others (``--json``: ``"failed": [{"file": "<seq>", "reason": ...}]``,
``"partial": true``) and exits 1.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Callable

from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.errors import ConfigError, DatasetFormatError, MotBenchError
from mot_bench.partial import ALLOW_PARTIAL_HELP, KEEP_GOING_HELP, exit_status, failure, mark, report
from mot_bench.metrics import families

_ANNOTATION_SUBFOLDERS = ("annotations", "annotation")
# (heading, key, kind): kind "%" prints a ratio as a percentage, "d" a count.
# (heading, key, format): from the metric families (mot_bench.metrics.families), counts as integers
TABLE_COLUMNS = tuple((families.heading(k), k, "d" if k in families.COUNT_KEYS else "%")
                      for k in families.display_keys("eval"))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "eval",
        help="score result files against ground truth (MOTA, IDF1, HOTA, ...)",
        description=(
            "Score a tracker result file against a ground-truth file, or a folder of result files "
            "(RESULTS/<seq>.txt) against a folder of GT sequences, with the fixed mot-bench metrics. "
            "Ratios are printed as percentages; --json prints them as fractions (in [0, 1]; MOTA can be "
            "negative) and counts as integers (folders: {\"combined\": ..., \"sequences\": {...}}). "
            "Refused (exit 2): ground truth with no evaluated rows, and ground-truth or result rows past the "
            "sequence's last frame (seqinfo.ini beside gt/gt.txt), or, without it, a result file most of whose "
            "rows lie past the last annotated frame. Fewer stray rows, boxes outside the image and an empty "
            "result file are scored with a warning giving the count."
        ),
    )
    p.add_argument("--gt", required=True, metavar="FILE|DIR", help="ground-truth file, or folder of sequences")
    p.add_argument("--results", required=True, metavar="FILE|DIR", help="result file, or folder of <seq>.txt")
    p.add_argument("--format", default="mot", metavar="FORMAT",
                   help=f"annotation format: {', '.join(scorable_formats())} or a registered one (default: mot)")
    p.add_argument("--benchmark", choices=("auto", "MOT15", "MOT16", "MOT17", "MOT20"), default="auto",
                   help="MOTChallenge GT rules for --format mot (default: auto-detect MOT15 vs MOT16/17)")
    p.add_argument("--wh-order", choices=("wh", "hw"), default="wh",
                   help="P-DESTRE box size column order for --format pdestre (default: wh)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--keep-going", action="store_true", help=KEEP_GOING_HELP.format(unit="sequence of a folder"))
    p.add_argument("--allow-partial", action="store_true", help=ALLOW_PARTIAL_HELP.format(unit="sequence"))
    p.set_defaults(func=main)


# --- readers -----------------------------------------------------------------------------------------------

Readers = tuple[Callable[[Path], GroundTruth], Callable[[Path], Tracks], Callable[[Path], Any] | None]


def scorable_formats() -> list[str]:
    """The registered dataset formats that have ground-truth and result readers (:mod:`mot_bench.data.formats`)."""
    from mot_bench.data.formats import formats

    return [kind for kind, f in formats().items() if f.read_gt and f.read_results]


def readers(fmt: str, benchmark: str = "auto", wh_order: str = "wh") -> Readers:
    """The (GT reader, result reader, sequence facts or None) of a registered format, with the eval options it
    takes (``--benchmark`` for MOTChallenge GT, ``--wh-order`` for P-DESTRE annotations)."""
    from mot_bench.data.formats import get_format, resolve

    found = get_format(fmt)
    if found is None or not (found.read_gt and found.read_results):
        raise ConfigError(f"--format {fmt!r}: must be one of {', '.join(scorable_formats())}")
    options = {k: v for k, v in (("benchmark", benchmark), ("wh_order", wh_order)) if k in found.eval_options}
    read_gt = resolve(found.read_gt, f"--format {fmt}: the reader")
    facts = resolve(found.sequence_facts, f"--format {fmt}: the reader") if found.sequence_facts else None
    return (lambda p: read_gt(p, **options)), resolve(found.read_results, f"--format {fmt}: the reader"), facts


def gt_files(gt_dir: Path) -> dict[str, Path]:
    """Sequence name -> GT file of a folder (MOTChallenge split, or a folder of ``<seq>.txt``)."""
    split = {p.name: p / "gt" / "gt.txt" for p in sorted(gt_dir.iterdir()) if (p / "gt" / "gt.txt").is_file()}
    if split:
        from mot_bench.data.mot import is_sequence_dir

        unscored = [p.name for p in sorted(gt_dir.iterdir()) if p.is_dir() and p.name not in split and is_sequence_dir(p)]
        if unscored:
            from mot_bench.data.checks import warn

            warn(f"{gt_dir}: {len(unscored)} sequence folder(s) have no gt/gt.txt and are not scored: "
                 f"{', '.join(unscored)}")
        return split
    folder = gt_dir
    for name in _ANNOTATION_SUBFOLDERS:
        if not any(gt_dir.glob("*.txt")) and (gt_dir / name).is_dir():
            folder = gt_dir / name
            break
    files = {p.stem: p for p in sorted(folder.glob("*.txt")) if p.is_file()}
    if not files:
        raise DatasetFormatError(
            "no ground truth found (expected <seq>/gt/gt.txt folders or <seq>.txt files)", gt_dir
        )
    return files


# --- evaluation --------------------------------------------------------------------------------------------

def evaluate_files(gt_path: Path, results_path: Path, rd: Readers, name: str | None = None,
                   warnings: list[str] | None = None) -> dict[str, Any]:
    """Score one result file; refuses what would give a meaningless number (see the module docstring). What it
    warns of (a file that may belong to another sequence ``name``) is appended to ``warnings``."""
    from mot_bench.data.checks import check_ground_truth, check_results_fit, pairing_warnings
    from mot_bench.metrics import evaluate_sequence

    length, size, source = rd[2](gt_path) if rd[2] is not None else (None, None, "")
    gt = rd[0](gt_path)
    check_ground_truth(gt, gt_path, length, source)
    tracks = rd[1](results_path)
    said = check_results_fit(tracks, results_path, gt, length, size, source)
    said += pairing_warnings(name or sequence_name(gt_path), gt, results_path, tracks,
                             () if name is not None else sibling_sequences(gt_path))
    if warnings is not None:
        warnings += said
    return evaluate_sequence(gt, tracks)


def evaluate_folders(gt_dir: Path, results_dir: Path, rd: Readers, keep_going: bool = False,
                     warnings: list[str] | None = None) -> tuple[dict[str, Any], dict[str, Any] | None, list[dict[str, Any]]]:
    """(per-sequence results, combined result or None, failures) of every GT sequence of ``gt_dir``.

    Without ``keep_going`` the first sequence that cannot be scored raises; with it, it is listed in the
    failures (``{"file": <seq>, "reason": ...}``) and the combined row covers the others.
    """
    from mot_bench.metrics import combine

    per_seq: dict[str, Any] = {}
    failed: list[dict[str, Any]] = []
    files = gt_files(gt_dir)
    extra = sorted(p.stem for p in results_dir.glob("*.txt") if p.is_file() and p.stem not in files)
    if extra:
        from mot_bench.data.checks import warn

        warn(f"{results_dir}: {len(extra)} result file(s) match no ground-truth sequence and are not scored: "
             f"{', '.join(extra)}")
    for name, gt_path in files.items():
        result_path = results_dir / f"{name}.txt"
        try:
            if not result_path.is_file():
                raise DatasetFormatError(f"no result file for sequence {name}", result_path)
            per_seq[name] = evaluate_files(gt_path, result_path, rd, name, warnings)
        except MotBenchError as exc:
            if not keep_going:
                raise
            failed.append(failure("file", name, str(exc)))
    return per_seq, (combine(list(per_seq.values())) if per_seq else None), failed


def sibling_sequences(gt_path: Path) -> list[str]:
    """The other sequences beside a single GT file's: ``<split>/<other>/gt/gt.txt`` folders, or ``<other>.txt``
    annotation files in its folder (what a mis-paired result file would be named for)."""
    if gt_path.name == "gt.txt":
        folder = gt_path.parent.parent if gt_path.parent.name == "gt" else gt_path.parent
        split = folder.parent
        return [p.name for p in split.iterdir() if p.is_dir() and p != folder] if split.is_dir() else []
    return [p.stem for p in gt_path.parent.glob("*.txt") if p != gt_path]


def sequence_name(gt_path: Path) -> str:
    """Row name of a single GT file: ``<seq>`` for ``<seq>/gt/gt.txt`` or ``<seq>/gt.txt``, else the stem."""
    if gt_path.name == "gt.txt":
        folder = gt_path.parent.parent if gt_path.parent.name == "gt" else gt_path.parent
        return folder.resolve().name or gt_path.stem
    return gt_path.stem


# --- output ------------------------------------------------------------------------------------------------

def _cell(value: Any, kind: str) -> str:
    return f"{100.0 * float(value):.1f}" if kind == "%" else str(int(value))


def format_table(rows: dict[str, dict[str, Any]]) -> str:
    """A fixed-width table: one row per name, ratios in percent (1 decimal), counts as integers."""
    name_width = max([len("sequence")] + [len(n) for n in rows])
    cells = {n: [_cell(r[key], kind) for _, key, kind in TABLE_COLUMNS] for n, r in rows.items()}
    widths = [max([len(head)] + [len(c[i]) for c in cells.values()]) for i, (head, _, _) in enumerate(TABLE_COLUMNS)]
    lines = ["  ".join(["sequence".ljust(name_width)] + [h.rjust(w) for (h, _, _), w in zip(TABLE_COLUMNS, widths)])]
    for name, row in cells.items():
        lines.append("  ".join([name.ljust(name_width)] + [c.rjust(w) for c, w in zip(row, widths)]))
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    from mot_bench.metrics import METRICS_VERSION
    from mot_bench.metrics.summary import public

    rd = readers(args.format, args.benchmark, args.wh_order)  # an unknown format first: before any file is read
    gt, results = Path(args.gt), Path(args.results)
    for flag, path in (("--gt", gt), ("--results", results)):
        if not path.exists():
            raise DatasetFormatError(f"{flag}: file or folder does not exist", path)
    if gt.is_dir() != results.is_dir():
        kinds = {True: "a folder", False: "a file"}
        raise ConfigError(
            f"--gt is {kinds[gt.is_dir()]} but --results is {kinds[results.is_dir()]}: give two files or two folders"
        )
    warnings: list[str] = []
    if not gt.is_dir():
        result = evaluate_files(gt, results, rd, warnings=warnings)
        if args.json:
            print(json.dumps({**public(result), "warnings": warnings}, allow_nan=False))
        else:
            print(format_table({sequence_name(gt): result}))
            print(f"metrics version {METRICS_VERSION}")
        return 0
    allow = getattr(args, "allow_partial", False)
    per_seq, combined, failed = evaluate_folders(gt, results, rd, getattr(args, "keep_going", False) or allow,
                                                 warnings)
    report(failed, len(per_seq) + len(failed), "sequence")
    if args.json:
        out = {"combined": public(combined) if combined is not None else None,
               "sequences": {n: public(r) for n, r in per_seq.items()}, "warnings": warnings}
        print(json.dumps(mark(out, failed), allow_nan=False))
    else:
        rows = {**per_seq, **({"COMBINED (partial)" if failed else "COMBINED": combined} if combined else {})}
        if rows:
            print(format_table(rows))
        print(f"metrics version {METRICS_VERSION}")
    return exit_status(failed, len(per_seq) + len(failed), allow)
