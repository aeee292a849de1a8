"""Executors: a local process pool and a real local Ray instance give the sequential run's numbers."""
from __future__ import annotations

import json
import os

import pytest

from mot_bench.cli import main
from mot_bench.errors import ConfigError


def _run(capsys, tmp_path, name, *extra):
    rc = main(["run", "--tracker", "sort", "--dataset", "synthetic:tiny", "--split", "all",
               "--output", str(tmp_path / name), "--json", *extra])
    out = capsys.readouterr()
    assert rc == 0, out.err
    numbers = json.loads(out.out)
    assert numbers.pop("speed")["frames"] > 0  # frames per second: the machine's, compared nowhere
    return numbers, {p.name: p.read_bytes() for p in (tmp_path / name).rglob("*.txt")}


def test_ray_executor_matches_sequential(tmp_path, capsys):
    pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'mot-bench[ray]'")
    sequential, files = _run(capsys, tmp_path, "seq")
    on_ray, ray_files = _run(capsys, tmp_path, "ray", "--executor", "ray", "--workers", "2")
    assert on_ray == sequential
    assert ray_files == files and len(files) == 6  # every video of synthetic:tiny


def test_process_pool_matches_sequential(tmp_path, capsys):
    sequential, files = _run(capsys, tmp_path, "seq")
    pooled, pool_files = _run(capsys, tmp_path, "pool", "--workers", "2")
    assert pooled == sequential and pool_files == files


def test_unreachable_ray_cluster_is_a_clear_error(tmp_path, capsys):
    pytest.importorskip("ray")
    rc = main(["run", "--tracker", "sort", "--dataset", "synthetic:tiny", "--executor", "ray",
               "--address", "127.0.0.1:1", "--output", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot start or reach Ray" in err


def _square_unless_two(x: int) -> int:
    if x == 2:
        raise ConfigError("job 2 is bad")
    return x * x


def test_map_jobs_keeps_order_and_raises_a_jobs_error():
    from mot_bench.parallel import map_jobs

    jobs = [(k,) for k in (5, 1, 4, 3)]
    assert list(map_jobs(_square_unless_two, jobs, workers=2)) == [25, 1, 16, 9] == list(map_jobs(_square_unless_two, jobs))
    with pytest.raises(ConfigError, match="job 2 is bad"):  # the worker's MotBenchError, as sequentially
        list(map_jobs(_square_unless_two, [(1,), (2,), (3,)], workers=2))


def test_a_ray_map_left_early_cancels_only_its_unfinished_tasks(monkeypatch):
    """Closing the results before their end (a caller that stops reading, Ctrl-C) cancels the tasks not finished
    and never a finished one: Ray 2.61 aborts the driver when a cancel races a completing task's reply (a ``zip``
    over the results once closed the generator after its last result and cancelled every task: CI's crash)."""
    ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'mot-bench[ray]'")
    import time

    from mot_bench.parallel import ray_map, release_ray

    cancelled: list = []
    real_cancel = ray.cancel
    monkeypatch.setattr(ray, "cancel", lambda ref, **kw: (cancelled.append(ref), real_cancel(ref, **kw)))
    read_to_the_end = ray_map(time.sleep, [(0,), (0,)])
    assert [r for _, r in zip(range(2), read_to_the_end)] == [None, None]
    read_to_the_end.close()  # what a zip whose first iterable ended first leaves to the garbage collector
    assert cancelled == []
    try:
        left_early = ray_map(time.sleep, [(0,), (600,)])
        assert next(left_early) is None
        left_early.close()
        assert len(cancelled) == 1  # the 600 s task, cancelled, not waited for
    finally:
        release_ray()


def test_the_local_ray_and_its_workers_are_kept_between_maps():
    """A command that maps several times (leaderboard --update: once per method) starts its local Ray once, and
    the second map runs in the workers of the first (which keep the datasets they loaded); a map asking for
    another number of CPUs gets a Ray of that size."""
    ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'mot-bench[ray]'")
    from mot_bench.parallel import ray_map, release_ray

    try:
        first = set(ray_map(os.getpid, [()] * 4, workers=2))
        node = ray.get_runtime_context().get_node_id()
        second = set(ray_map(os.getpid, [()] * 4, workers=2))
        assert ray.get_runtime_context().get_node_id() == node and second <= first and os.getpid() not in first
        assert ray.cluster_resources()["CPU"] == 2
        list(ray_map(os.getpid, [()], workers=1))
        assert ray.cluster_resources()["CPU"] == 1
    finally:
        release_ray()
    assert not ray.is_initialized()
