"""The py-motmetrics adapter: the pinned version range and the private event layout it reads."""
from __future__ import annotations

import re
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from mot_bench.metrics import motmetrics_adapter as adapter
from mot_bench.metrics.clear import ClearAccumulator

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


@pytest.mark.parametrize("version", ["1.4.0", "1.4", "1.4.3", "1.4.0.post1"])
def test_supported_versions_pass(version: str) -> None:
    adapter.check_version(version)


@pytest.mark.parametrize("version", ["1.2.5", "1.3.9", "1.5.0", "2.0", "nightly"])
def test_other_versions_fail_with_one_line(version: str) -> None:
    with pytest.raises(adapter.UnsupportedMotmetrics) as info:
        adapter.check_version(version)
    message = str(info.value)
    assert "\n" not in message and f"motmetrics{adapter.REQUIREMENT}" in message


def test_pyproject_pins_the_range_the_adapter_supports() -> None:
    pins = re.findall(r'"motmetrics([^"]*)"', PYPROJECT.read_text(encoding="utf-8"))
    assert pins == [">=1.4.0,<1.5"]
    low, high = adapter.SUPPORTED
    assert pins[0] == adapter.REQUIREMENT == f">={'.'.join(map(str, low))},<{'.'.join(map(str, high[:2]))}"


def test_the_installed_version_is_supported_and_checked_on_use(monkeypatch) -> None:
    adapter.check_version(metadata.version("motmetrics"))
    monkeypatch.setattr(adapter, "_checked", None)
    monkeypatch.setattr(adapter, "installed_version", lambda: "1.5.1")
    with pytest.raises(adapter.UnsupportedMotmetrics, match="py-motmetrics 1.5.1 is not supported"):
        adapter.EventLog()


def test_the_private_event_layout_is_what_the_adapter_reads() -> None:
    log = adapter.EventLog()
    assert log.is_empty()
    dist = np.array([[0.1, np.nan], [np.nan, 0.4]])
    types, oids, dists = log.update(1, np.array([1, 2]), np.array([7, 8]), dist)
    # motmetrics 1.4.0: a frame-marker RAW (NaN), one RAW per pairable (object, hypothesis), then the frame's
    # MATCH / SWITCH (preceded by TRANSFER) / MISS / FP events; counts read only the latter
    assert types == ["RAW", "RAW", "RAW", "MATCH", "MATCH"] and len(oids) == len(dists) == 5
    assert list(oids[3:]) == [1, 2] and dists[3:] == pytest.approx([0.1, 0.4])
    types, oids, _ = log.update(2, np.array([1]), np.array([8]), np.array([[0.2]]))
    assert types == ["RAW", "RAW", "TRANSFER", "SWITCH"] and list(oids[1:]) == [1, 1, 1] and not log.is_empty()
    table = log.events()  # the public view of the same events (RAW rows dropped)
    assert list(table["Type"]) == ["MATCH", "MATCH", "TRANSFER", "SWITCH"]
    assert log.compute(["num_switches", "num_matches"]) == {"num_switches": 1, "num_matches": 2}


def test_clear_counts_go_through_the_adapter_only() -> None:
    acc = ClearAccumulator()
    events = acc.update(1, np.array([1]), np.array([5]), np.array([[0.9]]))
    assert events == {"matches": 1, "fn": 0, "fp": 0, "idsw": 0, "sum_iou": pytest.approx(0.9)}
    source = (Path(__file__).resolve().parents[1] / "mot_bench").rglob("*.py")
    touching = sorted(p.name for p in source if re.search(r"\b_events\b|\b_indices\b|import motmetrics",
                                                          p.read_text(encoding="utf-8")))
    assert touching == ["motmetrics_adapter.py"]


def test_the_scipy_solver_is_motmetrics_own_on_the_same_function() -> None:
    """``scipy_solver`` gives what motmetrics' ``lsa_solve_scipy`` gives (NaN edges, ties, rectangles), and it is
    used only while motmetrics' own default is ``"scipy"``."""
    import motmetrics

    rng = np.random.default_rng(0)
    for _ in range(300):
        costs = rng.choice([0.0, 0.2, 0.5, np.nan, 0.3], size=tuple(rng.integers(1, 7, size=2)))
        got, want = adapter.scipy_solver(costs), motmetrics.lap.lsa_solve_scipy(costs)
        assert [a.tolist() for a in got] == [a.tolist() for a in want]
    assert motmetrics.lap.default_solver == "scipy"  # the case this environment runs (no lap / lapsolver)
    with adapter.solver_context():
        assert motmetrics.lap.default_solver is adapter.scipy_solver
    assert motmetrics.lap.default_solver == "scipy"  # restored: user code in the same process is unaffected


def test_another_default_solver_is_left_alone(monkeypatch) -> None:
    import motmetrics

    monkeypatch.setattr(motmetrics.lap, "default_solver", "lap")
    with adapter.solver_context():
        assert motmetrics.lap.default_solver == "lap"
