"""Where cells run: in this process, in a local process pool, or on a Ray cluster. Same cells, same numbers.

A cell carries only names (dataset spec, tracker, detector, parameters, seed), so any worker can rebuild
everything it needs: the synthetic benchmark from its seed (each machine builds its own cache), real data from
a path every worker can read (a shared file system on a multi-node cluster). Results come back in
submission order, so the output never depends on which worker was faster.
"""
from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Iterator, Sequence, TypeVar

from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError
from mot_bench.protocol import Cell
from mot_bench.run.progress import Progress
from mot_bench.run.sequence import CellResult, RunSpec, run_cell

EXECUTORS = ("local", "ray")

T = TypeVar("T")

_datasets: dict[tuple[str, bool], Dataset] = {}


def worker_dataset(spec: str, skip_bad: bool = False) -> Dataset:
    """The dataset of ``spec``, loaded once per worker process (or inherited from :func:`share_dataset`)."""
    key = (spec, skip_bad)
    if key not in _datasets:
        from mot_bench.data.specs import load_dataset

        _datasets[key] = load_dataset(spec, skip_bad=skip_bad)
    return _datasets[key]


def share_dataset(dataset: Dataset, spec: str | None = None, skip_bad: bool = False) -> None:
    """Make an already loaded dataset the one :func:`worker_dataset` returns (forked workers inherit it)."""
    _datasets[(spec or dataset.spec, skip_bad)] = dataset


def _limit_threads(threads: int) -> None:
    """Pool initializer: N workers on C cores each get C // N torch / OpenMP threads, not C each."""
    os.environ["OMP_NUM_THREADS"] = str(threads)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def map_jobs(fn: Callable[..., T], jobs: Sequence[tuple], workers: int = 1) -> Iterator[T]:
    """``fn(*job)`` for every job, in a local process pool when ``workers > 1``; results in job order.

    ``fn`` must be a module-level function and each job picklable. An exception in a job (a
    :class:`~mot_bench.errors.MotBenchError` included) is raised here, as the sequential loop would.
    """
    if workers > 1 and len(jobs) > 1:
        workers = min(workers, len(jobs))
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        threads = max(1, cores // workers)
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_limit_threads, initargs=(threads,))
        try:
            futures = [pool.submit(fn, *job) for job in jobs]
            for fut in futures:
                yield fut.result()
        finally:  # on an error (or Ctrl-C) the jobs not yet started are dropped, not waited for
            pool.shutdown(wait=True, cancel_futures=True)
    else:
        for job in jobs:
            yield fn(*job)


def run_cell_by_spec(dataset_spec: str, skip_bad: bool, cell: Cell, spec: RunSpec) -> CellResult:
    return run_cell(worker_dataset(dataset_spec, skip_bad), cell, spec)


def run_cells(
    dataset: Dataset,
    dataset_spec: str,
    skip_bad: bool,
    cells: list[Cell],
    spec: RunSpec,
    executor: str = "local",
    workers: int = 1,
    address: str | None = None,
    progress: Progress | None = None,
) -> Iterator[CellResult]:
    """Yield the result of every cell, in the order given, advancing ``progress`` as cells play.

    In this process a cell advances it frame by frame; from a worker (pool or Ray) its result advances it by
    the cell's length. Which happens is decided here, where the cells run, so no frame is counted twice.
    """
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor {executor!r}: expected one of {', '.join(EXECUTORS)}")
    if executor == "ray":
        results = _run_ray(dataset_spec, skip_bad, cells, spec, workers, address)
    elif workers > 1 and len(cells) > 1:
        share_dataset(dataset, dataset_spec, skip_bad)  # forked workers inherit it, no reload
        results = map_jobs(run_cell_by_spec, [(dataset_spec, skip_bad, cell, spec) for cell in cells], workers)
    else:
        on_frame = progress.frame if progress is not None else None
        results = (run_cell(dataset, cell, spec, on_frame=on_frame) for cell in cells)
    for res in results:
        if progress is not None:
            progress.cell_done(dataset[res.cell.sequence].info.length)
        yield res


def _check_reachable(address: str) -> None:
    """Fail fast on a cluster address nothing listens on (Ray itself retries for minutes)."""
    import socket

    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if address == "auto" or not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=3).close()
    except OSError as exc:
        raise ConfigError(f"--executor ray: cannot start or reach Ray at {address}: {exc}") from None


def _run_ray(dataset_spec: str, skip_bad: bool, cells: list[Cell], spec: RunSpec, workers: int,
             address: str | None) -> Iterator[CellResult]:
    return ray_map(run_cell_by_spec, [(dataset_spec, skip_bad, cell, spec) for cell in cells], workers, address)


def ray_map(fn: Callable[..., T], jobs: Sequence[tuple], workers: int = 1, address: str | None = None,
            cpus_per_job: int = 1) -> Iterator[T]:
    """``fn(*job)`` for every job as Ray tasks (on the cluster at ``address``, else a local Ray of ``workers``
    CPUs); results in job order. Ray not installed or not reachable: a one-line ConfigError."""
    try:
        import ray
    except ImportError:
        raise ConfigError("--executor ray needs Ray: pip install 'mot-bench[ray]'") from None
    if address:
        _check_reachable(address)
    started_here = False
    if not ray.is_initialized():
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if address:
            options["address"] = address
        else:
            options["num_cpus"] = max(int(workers), 1) * max(int(cpus_per_job), 1)
        try:
            ray.init(**options)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise ConfigError(f"--executor ray: cannot start or reach Ray ({address or 'local'}): {exc}") from exc
        started_here = True
    try:
        remote = ray.remote(num_cpus=max(int(cpus_per_job), 1))(fn)
        refs = [remote.remote(*job) for job in jobs]
        for ref in refs:
            yield ray.get(ref)
    finally:
        if started_here:
            ray.shutdown()


def map_on(executor: str, fn: Callable[..., T], jobs: Sequence[tuple], workers: int = 1, address: str | None = None,
           cpus_per_job: int = 1) -> Iterator[T]:
    """:func:`map_jobs` (``executor="local"``) or :func:`ray_map` (``"ray"``)."""
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor {executor!r}: expected one of {', '.join(EXECUTORS)}")
    if executor == "ray":
        return ray_map(fn, jobs, workers, address, cpus_per_job)
    return map_jobs(fn, jobs, workers)
