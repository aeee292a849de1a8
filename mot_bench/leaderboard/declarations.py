"""A board's ``methods.json`` parsed once, on load, into typed declarations: one dataclass per task kind.

A malformed declaration is one line naming ``methods.json`` and the key (``tasks.tracking[4] (vMF).tolerance:
expected a number, got 'x'``). Plug-in parameters (``params``, ``detector_params``: the ``NAME=VALUE`` strings the
CLI takes) are checked against the plug-in's signature and kept typed (``tracker_params``: ``{"threshold": 0.9}``),
so a run is asked for with values, never with strings formatted and parsed again. :attr:`Declaration.raw` is the
JSON object as written: what a row records as its ``declaration``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Mapping

from mot_bench.errors import DatasetFormatError, MotBenchError

#: keys every declaration has (with their defaults), whatever its task
COMMON = ("method", "folds", "check_folds", "tolerance", "note", "seed")


@dataclass(frozen=True)
class Declaration:
    """What every task declares: a unique ``method`` name, the folds of its row (``"all"`` or ``"0,2"``), the folds
    ``--check`` re-runs, the tolerance of that check (absolute for ratios, relative for counts) and a note."""

    method: str
    folds: str = "all"
    check_folds: tuple[int, ...] = (0,)
    tolerance: float = 0.0
    note: str = ""
    seed: int = 0
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True)
class Replay:
    """``"detections"`` of a tracking declaration: track on this detector's boxes, detected once per fold and
    replayed from the detection cache, keeping those scoring at least ``min_score`` when given."""

    detector: str
    params: tuple[str, ...] = ()
    min_score: float | None = None


@dataclass(frozen=True)
class TrackingDeclaration(Declaration):
    tracker: str = ""
    tracker_params: Mapping[str, Any] = field(default_factory=dict)
    detector: str | None = None
    detector_params: Mapping[str, Any] = field(default_factory=dict)
    detections: Replay | None = None


@dataclass(frozen=True)
class DetectionDeclaration(Declaration):
    detector: str = ""
    detector_params: tuple[str, ...] = ()


@dataclass(frozen=True)
class ReidDeclaration(Declaration):
    model: str = ""
    per_identity: int | None = None


@dataclass(frozen=True)
class OodDeclaration(Declaration):
    scorer: str = ""
    model: str = "vmf_vos"
    setting: str = "two-dataset"
    params: tuple[str, ...] = ()
    ood_data: str | None = None
    threshold: float | None = None
    per_identity: int | None = None


class _Reader:
    """Reads one declaration's keys with one-line errors naming the file and the key."""

    def __init__(self, raw: Any, path: Path, where: str) -> None:
        self.path, self.where = path, where
        if not isinstance(raw, dict):
            self.fail("", f"expected an object, got {type(raw).__name__}")
        self.raw: dict[str, Any] = raw

    def fail(self, key: str, problem: str) -> None:
        raise DatasetFormatError(f"{self.where}{'.' + key if key else ''}: {problem}", self.path)

    def text(self, key: str, default: str | None = None, required: bool = False) -> Any:
        value = self.raw.get(key, default)
        if required and (value is None or value == ""):
            self.fail(key, "is required (a non-empty string)")
        if value is not None and not isinstance(value, str):
            self.fail(key, f"expected a string, got {value!r}")
        return value

    def number(self, key: str, default: float | None = None, minimum: float | None = None) -> Any:
        value = self.raw.get(key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            self.fail(key, f"expected a number, got {value!r}")
        if minimum is not None and float(value) < minimum:
            self.fail(key, f"must be >= {minimum:g}, got {value!r}")
        return float(value)

    def integer(self, key: str, default: int | None = None) -> Any:
        value = self.raw.get(key, default)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            self.fail(key, f"expected an integer, got {value!r}")
        return value

    def strings(self, key: str) -> tuple[str, ...]:
        value = self.raw.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.fail(key, f"expected a list of strings, got {value!r}")
        return tuple(value)

    def folds(self, key: str, default: Any) -> str:
        value = self.raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (str, int)):
            self.fail(key, f"expected 'all', a fold number or '0,2', got {value!r}")
        return str(value)

    def fold_numbers(self, key: str) -> tuple[int, ...]:
        value = self.raw.get(key, [0])
        if not isinstance(value, list) or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value):
            self.fail(key, f"expected a list of fold numbers, got {value!r}")
        return tuple(value)

    def unknown(self, known: set[str]) -> None:
        extra = sorted(set(self.raw) - known)
        if extra:
            self.fail(extra[0], f"unknown key (known: {', '.join(sorted(known))})")

    def common(self) -> dict[str, Any]:
        return {"method": self.text("method", required=True), "folds": self.folds("folds", "all"),
                "check_folds": self.fold_numbers("check_folds"), "tolerance": self.number("tolerance", 0.0, 0.0),
                "note": self.text("note", "") or "", "seed": self.integer("seed", 0), "raw": dict(self.raw)}

    def plugin_params(self, key: str, kind: str, name: str) -> dict[str, Any]:
        """``NAME=VALUE`` strings checked against plug-in ``name``'s signature, as typed values."""
        from mot_bench.plugins import option_of, resolve_plugin

        pairs = self.strings(key)
        try:
            return dict(resolve_plugin(kind, name, list(pairs)).params)
        except MotBenchError as exc:
            self.fail(key, f"{option_of(kind)} of {kind[:-1]} {name!r}: {exc}")
            raise  # unreachable: fail raises


def _own_keys(cls: type[Declaration]) -> set[str]:
    return {f.name for f in fields(cls)} - {"raw"}


def parse_tracking(reader: _Reader) -> TrackingDeclaration:
    tracker = reader.text("tracker", required=True)
    detector = reader.text("detector")
    replay = None
    if "detections" in reader.raw:
        sub = _Reader(reader.raw["detections"], reader.path, f"{reader.where}.detections")
        sub.unknown({"detector", "params", "min_score"})
        replay = Replay(sub.text("detector", required=True), sub.strings("params"), sub.number("min_score"))
        if detector is not None:
            reader.fail("detector", "a declaration replaying 'detections' names no other detector")
    reader.unknown({*COMMON, "tracker", "params", "detector", "detector_params", "detections"})
    return TrackingDeclaration(
        **reader.common(), tracker=tracker, tracker_params=reader.plugin_params("params", "trackers", tracker),
        detector=detector,
        detector_params=reader.plugin_params("detector_params", "detectors", detector) if detector else {},
        detections=replay)


def parse_detection(reader: _Reader) -> DetectionDeclaration:
    detector = reader.text("detector", required=True)
    reader.plugin_params("detector_params", "detectors", detector)  # checked here; the detect engine takes strings
    reader.unknown({*COMMON, "detector", "detector_params"})
    return DetectionDeclaration(**reader.common(), detector=detector, detector_params=reader.strings("detector_params"))


def parse_reid(reader: _Reader) -> ReidDeclaration:
    reader.unknown({*COMMON, "model", "per_identity"})
    return ReidDeclaration(**reader.common(), model=reader.text("model", required=True),
                           per_identity=reader.integer("per_identity"))


def parse_ood(reader: _Reader) -> OodDeclaration:
    reader.unknown({*COMMON, "scorer", "model", "setting", "params", "ood_data", "threshold", "per_identity"})
    return OodDeclaration(**reader.common(), scorer=reader.text("scorer", required=True),
                          model=reader.text("model", "vmf_vos"), setting=reader.text("setting", "two-dataset"),
                          params=reader.strings("params"), ood_data=reader.text("ood_data"),
                          threshold=reader.number("threshold"), per_identity=reader.integer("per_identity"))


Parser = Callable[[_Reader], Declaration]


def parse(raw: Any, path: Path, task: str, index: int, parser: Parser) -> Declaration:
    """Declaration ``index`` of ``task`` in the board's ``methods.json`` at ``path``."""
    name = raw.get("method") if isinstance(raw, dict) else None
    return parser(_Reader(raw, path, f"tasks.{task}[{index}]" + (f" ({name})" if isinstance(name, str) else "")))
