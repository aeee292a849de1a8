"""A run resolved once: the request as given, and the plan every later step reads (plug-ins, cells, config).

:class:`RunRequest` is what the user asked for (names and ``NAME=VALUE`` strings, executor options).
:func:`plan_run` resolves it exactly once into a :class:`RunPlan`: the dataset, the :class:`RunSpec` (tracker and
detector resolved with typed parameters and defaults, fold-awareness), the cells to play and the output folder.
A run's config.json is :meth:`RunPlan.config`, derived from that plan, never written separately.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mot_bench.data.checks import warn
from mot_bench.data.sequence import Dataset
from mot_bench.data.formats import dataset_traits
from mot_bench.errors import ConfigError, PluginError
from mot_bench.plugins import ResolvedPlugin, available, resolve_plugin
from mot_bench.tracker import detector_mismatch, missing_detector_methods, uses_fold
from mot_bench.protocol import DEFAULT_PROTOCOL, Cell, Selection, cells, has_protocol, select
from mot_bench.progress import note
from mot_bench.run.models import model_warnings
from mot_bench.run.provenance import RunKeys

@dataclass(frozen=True)
class RunSpec:
    """Everything that determines a cell's numbers: the tracker and detector, each resolved once with typed
    parameters (:class:`~mot_bench.plugins.ResolvedPlugin`), the seed and the per-frame budget. It travels to every
    cell (and worker); a run's config.json is derived from :meth:`config`. :meth:`of` builds one from names."""

    tracker_plugin: ResolvedPlugin
    detector_plugin: ResolvedPlugin
    seed: int = 0
    frame_budget: float | None = None
    split: str | None = None  # the split the cells belong to (told to the tracker; no number depends on it)

    def __post_init__(self) -> None:
        check_detector_fits(self.tracker_plugin, self.detector_plugin)
        check_fold_convention(self.tracker_plugin)

    @classmethod
    def of(cls, tracker: str, tracker_params: list[str] | Mapping[str, Any] | None = None, detector: str = "oracle",
           detector_params: list[str] | Mapping[str, Any] | None = None, seed: int = 0,
           frame_budget: float | None = None) -> "RunSpec":
        """A spec from plug-in names and their parameters (``NAME=VALUE`` strings or typed values)."""
        return cls(resolve_plugin("trackers", tracker, tracker_params), resolve_plugin("detectors", detector, detector_params),
                   seed, frame_budget)

    @property
    def tracker(self) -> str:
        return self.tracker_plugin.name

    @property
    def detector(self) -> str:
        return self.detector_plugin.name

    @property
    def fold_aware(self) -> bool:
        """The tracker uses the fold it is played in (``uses_fold``: it reads ``info.fold`` at ``reset``, e.g. the vMF
        encoder) or the detector takes the cell's fold (a learned detector's checkpoint); otherwise a video scores
        alike in every fold, and a run plays it once."""
        return uses_fold(self.tracker_plugin.cls) or _takes_cell_fold(self.detector_plugin)

    def tracker_overrides(self, cell: Cell) -> dict[str, Any]:
        """Nothing: a tracker learns its fold from ``reset(info)`` (``info.fold``), never from its constructor."""
        return {}

    def detector_overrides(self, cell: Cell) -> dict[str, Any]:
        """The same for the detector (a learned detector's per-fold checkpoint)."""
        return {"fold": cell.fold} if cell.fold is not None and _takes_cell_fold(self.detector_plugin) else {}

    def config(self) -> dict[str, Any]:
        """The spec's part of a run's config.json (every parameter with its effective value)."""
        return {
            "tracker": self.tracker,
            "tracker_params": self.tracker_plugin.effective,
            "detector": self.detector,
            "detector_params": self.detector_plugin.effective,
            "seed": self.seed,
            "frame_budget": self.frame_budget,
        }


def check_detector_fits(tracker: ResolvedPlugin, detector: ResolvedPlugin) -> None:
    """Refuse, in one line and before anything is built or written, a tracker that calls a detector capability
    (``detector_methods``, e.g. ``regress``) that the run's detector class lacks; the line also names the
    registered detectors that have it (found by what they have, never by name)."""
    missing = missing_detector_methods(tracker.cls, detector.cls)
    if not missing:
        return
    fitting = []
    for name, plugin in available("detectors").items():
        try:
            cls = plugin.load()
        except PluginError:  # a broken detector plug-in is no candidate; it is reported when asked for
            continue
        if not missing_detector_methods(tracker.cls, cls):
            fitting.append(name)
    raise ConfigError(detector_mismatch(tracker.name, detector.name, missing, fitting))


def check_fold_convention(tracker: ResolvedPlugin) -> None:
    """Refuse a tracker whose constructor takes ``fold`` but which does not declare ``uses_fold``: the harness tells
    a tracker its fold in ``reset(info)`` (``info.fold``) and never sets a constructor's ``fold``, so such a tracker
    would play every fold with its default fold's model (unless the user fixed one with ``--param fold=K``)."""
    if tracker.fold_aware and not tracker.fold_given and not uses_fold(tracker.cls):
        raise ConfigError(f"tracker {tracker.name!r}: its constructor takes 'fold', which the harness does not set; "
                          "read the fold in reset(info) (info.fold) and declare 'uses_fold = True', or fix one with "
                          "--param fold=K")


def _takes_cell_fold(plugin: ResolvedPlugin) -> bool:
    return plugin.fold_aware and not plugin.fold_given


def is_fold_aware(name: str, kind: str = "trackers") -> bool:
    """Trackers that declare ``uses_fold`` and detectors (``kind="detectors"``) whose constructor takes ``fold`` (e.g.
    one trained model per fold) are played in each fold (a tracker told so in ``reset(info)``).

    Every other plug-in's output on a video is the same in every fold, so a run plays each video once.
    """
    plugin = resolve_plugin(kind, name)
    return uses_fold(plugin.cls) if kind == "trackers" else plugin.fold_aware


@dataclass
class RunRequest:
    """What the user asked for, as given on the command line (or by :mod:`mot_bench.leaderboard`)."""

    tracker: str
    tracker_params: list[str] | Mapping[str, Any] = field(default_factory=list)  # NAME=VALUE strings, or values
    detector: str | None = None
    detector_params: list[str] | Mapping[str, Any] = field(default_factory=list)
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
    """``file`` when every sequence has its detection file; ``oracle`` for formats without such files (the ground
    truth through the seeded detector model; ``DatasetTraits.detection_files`` false).

    Anything else is refused in one line: a MOTChallenge folder without det/det.txt (or with it for only some
    sequences) would otherwise be tracked on boxes made from its own ground truth.
    """
    if not dataset_traits(dataset).ground_truth:
        raise ConfigError(f"{dataset.spec} has no ground truth for the oracle; choose a detector, e.g. --detector hog")
    lacking = [seq.name for seq in dataset if seq.detections is None]
    if not lacking:
        return "file"
    if not dataset_traits(dataset).detection_files and len(lacking) == len(dataset):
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


def plan_run(request: RunRequest, progress: bool = True) -> RunPlan:
    """Load the dataset and resolve the plug-ins and cells of ``request``, once."""
    from mot_bench.data.specs import load_dataset

    tracker = resolve_plugin("trackers", request.tracker, request.tracker_params)  # before loading data: fail fast
    given = resolve_plugin("detectors", request.detector, request.detector_params) if request.detector else None
    if given is not None:
        check_detector_fits(tracker, given)  # e.g. a re-localising tracker with --detector file: before any data
    if progress:
        from mot_bench.data.specs import build_pending

        pending = build_pending(request.dataset)
        if pending is not None:
            note(pending)
    dataset = load_dataset(request.dataset, skip_bad=request.skip_bad)
    selection = select(dataset, request.split, request.fold)  # the one split/fold rule (mot_bench.protocol)
    detector = given or resolve_plugin("detectors", default_detector(dataset), request.detector_params)
    spec = RunSpec(tracker, detector, seed=request.seed, frame_budget=request.frame_budget, split=selection.split)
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
    takes the cell's fold (its per-fold model; a tracker that ``uses_fold`` is reset with each fold's info, as it
    loads that fold's model there), one (fold None) otherwise. Built at plan time, so a missing checkpoint or a bad
    parameter is one line before anything is written; discarded after (cells build their own)."""
    from mot_bench.data.sequence import SequenceInfo

    out: dict[tuple[str, int | None], Any] = {}
    for fold in folds:
        cell = Cell(fold, "")
        for kind, plugin, overrides in (("trackers", spec.tracker_plugin, spec.tracker_overrides(cell)),
                                        ("detectors", spec.detector_plugin, spec.detector_overrides(cell))):
            by_info = kind == "trackers" and uses_fold(plugin.cls)  # it loads the fold's model at reset(info)
            slot = (kind, fold if overrides or by_info else None)
            if slot not in out:
                out[slot] = plugin.build(**overrides)
                if by_info:
                    out[slot].reset(SequenceInfo("plan", 30.0, 1, 1, 1, "", fold=fold, split=spec.split))
    return out
