"""A run resolved once: the request as given, and the plan every later step reads (plug-ins, cells, config).

:class:`RunRequest` is what the user asked for (names and ``NAME=VALUE`` strings, executor options).
:func:`plan_run` resolves it exactly once into a :class:`RunPlan`: the dataset, the :class:`RunSpec` (tracker and
detector resolved with typed parameters and defaults, fold-awareness), the cells to play and the output folder.
A run's config.json is :meth:`RunPlan.config`, derived from that plan, never written separately.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mot_bench.data.checks import warn
from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError
from mot_bench.plugins import resolve_plugin
from mot_bench.protocol import DEFAULT_PROTOCOL, Cell, Selection, cells, has_protocol, select
from mot_bench.run.progress import note
from mot_bench.run.models import model_warnings
from mot_bench.run.provenance import RunKeys
from mot_bench.run.sequence import RunSpec, check_detector_fits

# dataset kinds whose format has no detection files: the oracle (ground truth through the seeded detector
# model) is their default detection source; a MOTChallenge folder must ship det/det.txt or ask for the oracle
FORMATS_WITHOUT_DETECTION_FILES = ("synthetic", "pdestre", "visdrone")


@dataclass
class RunRequest:
    """What the user asked for, as given on the command line (or by :mod:`mot_bench.leaderboard`)."""

    tracker: str
    tracker_params: list[str] = field(default_factory=list)
    detector: str | None = None
    detector_params: list[str] = field(default_factory=list)
    dataset: str = "synthetic"
    split: str | None = None  # None: the protocol's default (test), or every sequence of data without folds
    fold: str | int | None = None
    seed: int = 0
    frame_budget: float | None = None
    workers: int = 1
    executor: str = "local"
    address: str | None = None
    output: str | None = None
    skip_bad: bool = False
    protocol: str = DEFAULT_PROTOCOL
    overwrite: bool = False


@dataclass
class RunPlan:
    """A request resolved: everything the run reads afterwards (nothing is looked up twice)."""

    request: RunRequest
    dataset: Dataset
    spec: RunSpec
    selection: Selection
    cells: list[Cell]
    output: Path
    keys: RunKeys
    warnings: list[str] = field(default_factory=list)  # said on stderr at plan time (the models against the data)

    @property
    def folds(self) -> list[int | None]:
        return self.selection.folds

    def config(self) -> dict[str, Any]:
        """What determines the run's numbers (config.json's ``run``); equal configs may share an output folder."""
        from mot_bench.metrics import METRICS_VERSION

        spec = self.spec.config()
        return {
            "tracker": spec["tracker"],
            "tracker_params": spec["tracker_params"],
            "detector": spec["detector"],
            "detector_params": spec["detector_params"],
            "dataset": self.request.dataset,
            "protocol": self.request.protocol if has_protocol(self.dataset) else None,
            "split": self.selection.split,
            "folds": self.selection.recorded_folds,
            "seed": spec["seed"],
            "frame_budget": spec["frame_budget"],
            "metrics_version": METRICS_VERSION,
        }


def default_detector(dataset: Dataset) -> str:
    """``file`` when every sequence has its detection file; ``oracle`` for formats without such files.

    Anything else is refused in one line: a MOTChallenge folder without det/det.txt (or with it for only some
    sequences) would otherwise be tracked on boxes made from its own ground truth.
    """
    if dataset.kind == "video":
        raise ConfigError("a video: dataset has no ground truth for the oracle; choose a detector, e.g. --detector hog")
    lacking = [seq.name for seq in dataset if seq.detections is None]
    if not lacking:
        return "file"
    if dataset.kind in FORMATS_WITHOUT_DETECTION_FILES and len(lacking) == len(dataset):
        return "oracle"
    shown = ", ".join(lacking[:5]) + (f" and {len(lacking) - 5} more" if len(lacking) > 5 else "")
    raise ConfigError(f"--detector: {len(lacking)} of {len(dataset)} sequence(s) have no detection file "
                      f"(det/det.txt): {shown}; the default --detector file needs one for every sequence. "
                      "Add the files, or ask for --detector oracle (boxes made from the ground truth) explicitly")


def check_frames_available(dataset: Dataset, spec: RunSpec, todo: list[Cell]) -> None:
    """Refuse, before anything is played or written, a tracker or detector that reads pixels on sequences without
    images or video (naming which of the two needs them and the sequences that lack them)."""
    lacking = sorted({c.sequence for c in todo if not dataset[c.sequence].has_frames})
    if not lacking:
        return
    needing = [f"{what} {plugin.name!r}" for what, plugin in (("tracker", spec.tracker_plugin),
                                                               ("detector", spec.detector_plugin))
               if getattr(plugin.cls, "needs_frames", False)]
    if not needing:
        return
    shown = ", ".join(lacking[:5]) + (f" and {len(lacking) - 5} more" if len(lacking) > 5 else "")
    raise ConfigError(f"{' and '.join(needing)} need{'s' if len(needing) == 1 else ''} frames, and {len(lacking)} of "
                      f"{len({c.sequence for c in todo})} sequence(s) have no images or video: {shown}; add the frames "
                      "(img1/ or a video beside gt/), or choose a tracker and detector that read no pixels")


def default_output(tracker: str) -> Path:
    return Path("runs") / tracker.replace(":", "_").replace("/", "_")


def note_synthetic_build(dataset_spec: str) -> None:
    """Say on stderr, before it starts, that loading the embedded benchmark first builds it (minutes, once)."""
    from mot_bench.data.specs import parse_spec

    kind, variant = parse_spec(dataset_spec)
    if kind != "synthetic":
        return
    from mot_bench.data.synthetic.dataset import default_cache_dir, is_built

    if not is_built(variant):
        note(f"building the embedded benchmark synthetic:{variant} into {default_cache_dir()} "
             "(first use only; the default benchmark takes minutes)")


def plan_run(request: RunRequest, progress: bool = True) -> RunPlan:
    """Load the dataset and resolve the plug-ins and cells of ``request``, once."""
    from mot_bench.data.specs import load_dataset

    tracker = resolve_plugin("trackers", request.tracker, request.tracker_params)  # before loading data: fail fast
    given = resolve_plugin("detectors", request.detector, request.detector_params) if request.detector else None
    if given is not None:
        check_detector_fits(tracker, given)  # e.g. a re-localising tracker with --detector file: before any data
    if progress:
        note_synthetic_build(request.dataset)
    dataset = load_dataset(request.dataset, skip_bad=request.skip_bad)
    selection = select(dataset, request.split, request.fold)  # the one split/fold rule (mot_bench.protocol)
    detector = given or resolve_plugin("detectors", default_detector(dataset), request.detector_params)
    spec = RunSpec(tracker, detector=detector, seed=request.seed, frame_budget=request.frame_budget)
    todo = cells(dataset, selection.split, selection.folds, request.protocol)
    # a per-fold model (a learned detector's or tracker's checkpoint) must exist for every fold before anything is
    # written: a missing one is a one-line error, not an output folder with a config and no results. The files
    # each loaded are part of the cells' keys (:mod:`mot_bench.run.provenance`)
    instances = build_instances(spec, sorted({cell.fold for cell in todo}, key=str))
    check_frames_available(dataset, spec, todo)
    keys = RunKeys(dataset, spec)
    keys.record_models(instances)
    if selection.note and progress:  # said once the run is known to go ahead
        note(selection.note)
    names = {"trackers": spec.tracker_plugin.name, "detectors": spec.detector_plugin.name}
    warnings = model_warnings([(kind, names[kind], instance) for (kind, _), instance in instances.items()], dataset)
    for line in warnings:
        warn(line)
    output = Path(request.output) if request.output else default_output(request.tracker)
    return RunPlan(request, dataset, spec, selection, todo, output, keys, warnings)


def build_instances(spec: RunSpec, folds: list[int | None]) -> dict[tuple[str, int | None], Any]:
    """The tracker and the detector of each fold, ``{(kind, fold): instance}``: one per fold for a plug-in that
    takes the cell's fold (its per-fold model), one (fold None) otherwise. Built at plan time, so a missing
    checkpoint or a bad parameter is one line before anything is written; discarded after (cells build their own)."""
    out: dict[tuple[str, int | None], Any] = {}
    for fold in folds:
        cell = Cell(fold, "")
        for kind, plugin, overrides in (("trackers", spec.tracker_plugin, spec.tracker_overrides(cell)),
                                        ("detectors", spec.detector_plugin, spec.detector_overrides(cell))):
            slot = (kind, fold if overrides else None)
            if slot not in out:
                out[slot] = plugin.build(**overrides)
    return out
