"""The one place that touches py-motmetrics, including the parts of it that are not its public API.

:class:`EventLog` wraps ``motmetrics.MOTAccumulator``: feeding a frame returns that frame's new events, which
the accumulator keeps in the private ``_events`` (columns ``Type``, ``OId``, ``HId``, ``D``, lists appended to per
event) and ``_indices`` (``FrameId``, ``Event``) of motmetrics 1.4. Reading them directly is what makes per-frame
counts (the environment's reward) cheap: the public ``mot_events`` rebuilds a DataFrame of the whole sequence
every time. Because those attributes are private, the supported versions are pinned (:data:`SUPPORTED`,
matching pyproject's ``motmetrics>=1.4.0,<1.5``; 1.4.0 is the latest release and the one tested), and anything
else fails on first use with one line instead of miscounting. ``tests/test_motmetrics_adapter.py`` checks the
version rule and that the private layout is what this module reads.

py-motmetrics 1.4 also calls ``np.asfarray`` (removed in NumPy 2) in ``motmetrics.distances``; this project never
calls those helpers (:func:`mot_bench.metrics.clear.distance_matrix` builds the distances itself).

Solver: when py-motmetrics' own default LAP solver is ``"scipy"`` (no lapsolver / lap installed), its
``lsa_solve_scipy`` is run with SciPy's function as :mod:`mot_bench.lsap` loads it (the same function, without the
~0.3 s import of ``scipy.optimize`` that ``lsa_solve_scipy`` does on its first call), set for each call through
motmetrics' public ``lap.set_default_solver``; any other default solver is left as motmetrics chose it.
"""
from __future__ import annotations

import re
from contextlib import AbstractContextManager, nullcontext
from importlib import metadata
from typing import Any, Sequence

from mot_bench.errors import MotBenchError

SUPPORTED = ((1, 4, 0), (1, 5, 0))  # [lowest, first unsupported): keep in step with pyproject.toml
REQUIREMENT = ">=1.4.0,<1.5"  # the same range as a pip requirement (pyproject.toml's dependency)
DISTRIBUTION = "motmetrics"
_checked: str | None = None


class UnsupportedMotmetrics(MotBenchError):
    """The installed py-motmetrics is outside the versions whose private event layout this module reads."""


def parse_version(text: str) -> tuple[int, int, int]:
    """``"1.4.0"`` / ``"1.4"`` / ``"1.4.0.post1"`` -> ``(1, 4, 0)``; anything else is unsupported."""
    match = re.match(r"(\d+)\.(\d+)(?:\.(\d+))?", text.strip())
    if not match:
        raise UnsupportedMotmetrics(f"py-motmetrics version {text!r} is not a version number; mot-bench needs "
                                    f"motmetrics{REQUIREMENT}")
    return int(match.group(1)), int(match.group(2)), int(match.group(3) or 0)


def check_version(version: str) -> None:
    """One-line error unless ``version`` is in :data:`SUPPORTED`."""
    low, high = SUPPORTED
    if not low <= parse_version(version) < high:
        raise UnsupportedMotmetrics(
            f"py-motmetrics {version} is not supported: mot-bench reads its accumulator's events and needs "
            f"motmetrics{REQUIREMENT} (pip install 'motmetrics{REQUIREMENT}')")


def installed_version() -> str:
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        raise UnsupportedMotmetrics(f"py-motmetrics is not installed (pip install 'motmetrics{REQUIREMENT}')") from None


def _motmetrics() -> Any:
    """The motmetrics module, after the version check (done once per process)."""
    global _checked
    if _checked is None:
        version = installed_version()
        check_version(version)
        _checked = version
    import motmetrics

    return motmetrics


_HOST = None


def scipy_solver(costs: Any) -> tuple[Any, Any]:
    """``motmetrics.lap.lsa_solve_scipy`` (expensive edges for NaN, solve, drop the expensive pairs) on SciPy's
    ``linear_sum_assignment`` as :mod:`mot_bench.lsap` loads it."""
    from mot_bench.lsap import linear_sum_assignment

    lap = _motmetrics().lap
    rids, cids = linear_sum_assignment(lap.add_expensive_edges(costs))
    return lap._exclude_missing_edges(costs, rids, cids)


def solver_context() -> AbstractContextManager[Any]:
    """Within it, motmetrics solves with :func:`scipy_solver` when its default is ``"scipy"`` at that moment."""
    lap = _motmetrics().lap
    return lap.set_default_solver(scipy_solver) if lap.default_solver == "scipy" else nullcontext()


def _host() -> Any:
    global _HOST
    if _HOST is None:
        _HOST = _motmetrics().metrics.create()
    return _HOST


class EventLog:
    """A ``MOTAccumulator`` (``auto_id=False``) fed frame by frame, giving back each frame's new events."""

    def __init__(self) -> None:
        self.acc = _motmetrics().MOTAccumulator(auto_id=False)

    def reset(self) -> None:
        self.acc.reset()

    def update(self, frame: int, gt_ids: Any, track_ids: Any, distances: Any) -> tuple[list[str], list[Any], list[float]]:
        """Feed one frame; returns its events' ``(types, object ids, distances)`` (read, never written)."""
        events = self.acc._events
        start = len(events["Type"])
        with solver_context():
            self.acc.update(gt_ids, track_ids, distances, frameid=int(frame))
        return events["Type"][start:], events["OId"][start:], events["D"][start:]

    def is_empty(self) -> bool:
        """No frame fed since the last reset."""
        return not self.acc._indices["FrameId"]

    def compute(self, metrics: Sequence[str]) -> dict[str, Any]:
        """motmetrics' own metric functions over everything fed (``MetricsHost.compute``)."""
        with solver_context():
            return _host().compute(self.acc, metrics=list(metrics), return_dataframe=False)

    def events(self) -> Any:
        """motmetrics' public event table (a DataFrame indexed by ``FrameId``, ``Event``)."""
        return self.acc.mot_events
