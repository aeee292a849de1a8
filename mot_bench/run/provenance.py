"""A cell's key: everything that made its numbers besides the run's configuration (:mod:`mot_bench.provenance`).

A run folder keeps a finished cell only while its key is unchanged: the tracker's and the detector's code, the
model files each loaded for the cell's fold, the sequence's input files (or the generator settings of generated
data), mot-bench's own code and the metrics version. :class:`RunKeys` computes the run-wide parts once and the
per-cell ones on demand; the plug-in instances it reads model files from are built once per fold, at plan time.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from mot_bench.data.sequence import Dataset
from mot_bench.protocol import Cell
from mot_bench.provenance import code_digest, files_digest, instance_files, mot_bench_digest

if TYPE_CHECKING:
    from mot_bench.run.spec import RunSpec


@dataclass
class RunKeys:
    """The keys of a run's cells; ``model_files[(kind, fold)]`` are filled by :meth:`record_models` (plan time)."""

    dataset: Dataset
    spec: RunSpec
    model_files: dict[tuple[str, int | None], dict[str, str]] = field(default_factory=dict)
    _static: dict[str, Any] | None = field(default=None, repr=False)

    def record_models(self, instances: dict[tuple[str, int | None], Any]) -> None:
        """Digest the files each built plug-in loaded, ``{(kind, fold or None): instance}``
        (:func:`mot_bench.run.spec.build_instances`)."""
        plugins = {"trackers": self.spec.tracker_plugin, "detectors": self.spec.detector_plugin}
        for (kind, fold), instance in instances.items():
            overrides = (self.spec.tracker_overrides if kind == "trackers" else self.spec.detector_overrides)(Cell(fold, ""))
            self.model_files[(kind, fold)] = instance_files(instance, {**plugins[kind].effective, **overrides})

    def static(self) -> dict[str, Any]:
        """The parts shared by every cell: code and metrics version."""
        if self._static is None:
            from mot_bench.metrics import METRICS_VERSION

            self._static = {
                "mot_bench": mot_bench_digest(),
                "metrics_version": METRICS_VERSION,
                "tracker_code": code_digest(self.spec.tracker_plugin.cls),
                "detector_code": code_digest(self.spec.detector_plugin.cls),
            }
        return self._static

    def _files(self, kind: str, fold: int | None) -> dict[str, str]:
        return self.model_files.get((kind, fold), self.model_files.get((kind, None), {}))

    def inputs(self, sequence: str) -> dict[str, Any]:
        """The sequence's input files by role, and the generator settings of generated data."""
        out: dict[str, Any] = files_digest(self.dataset[sequence].sources)
        generator = self.dataset.meta.get("generator")
        if generator is not None:
            out["generator"] = generator
        return out

    def key(self, cell: Cell) -> dict[str, Any]:
        return {**self.static(), "tracker_files": self._files("trackers", cell.fold),
                "detector_files": self._files("detectors", cell.fold), "inputs": self.inputs(cell.sequence)}

    def run_record(self) -> dict[str, Any]:
        """What config.json records: the shared parts and the model files of every fold."""
        models = {f"{kind}@{'any fold' if fold is None else f'fold{fold}'}": files
                  for (kind, fold), files in sorted(self.model_files.items(), key=lambda kv: (kv[0][0], str(kv[0][1])))}
        return {**self.static(), "model_files": models}
