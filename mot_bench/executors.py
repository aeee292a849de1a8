"""Where cells run: in this process, in a local process pool, or on a Ray cluster. Same cells, same numbers.

A cell carries only names (dataset spec, tracker, detector, parameters, seed), so any worker can rebuild
everything it needs: the synthetic benchmark from its seed (each machine builds its own cache), real data from
a path every worker can read (a shared file system on a multi-node cluster). Results come back in
submission order, so the output never depends on which worker was faster.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Iterator

from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError
from mot_bench.protocol import Cell
from mot_bench.runner import CellResult, RunSpec, run_cell

EXECUTORS = ("local", "ray")

_datasets: dict[tuple[str, bool], Dataset] = {}


def _dataset(spec: str, skip_bad: bool) -> Dataset:
    """The dataset of ``spec``, loaded once per worker process."""
    key = (spec, skip_bad)
    if key not in _datasets:
        from mot_bench.data.specs import load_dataset

        _datasets[key] = load_dataset(spec, skip_bad=skip_bad)
    return _datasets[key]


def run_cell_by_spec(dataset_spec: str, skip_bad: bool, cell: Cell, spec: RunSpec) -> CellResult:
    return run_cell(_dataset(dataset_spec, skip_bad), cell, spec)


def run_cells(
    dataset: Dataset,
    dataset_spec: str,
    skip_bad: bool,
    cells: list[Cell],
    spec: RunSpec,
    executor: str = "local",
    workers: int = 1,
    address: str | None = None,
    on_frame: Callable[[], None] | None = None,
    on_cell: Callable[[CellResult], None] | None = None,
) -> Iterator[CellResult]:
    """Yield the result of every cell, in the order given."""
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor {executor!r}: expected one of {', '.join(EXECUTORS)}")
    if executor == "ray":
        yield from _run_ray(dataset_spec, skip_bad, cells, spec, workers, address)
    elif workers > 1 and len(cells) > 1:
        _datasets[(dataset_spec, skip_bad)] = dataset  # forked workers inherit it, no reload
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_cell_by_spec, dataset_spec, skip_bad, cell, spec) for cell in cells]
            for fut in futures:
                yield fut.result()
    else:
        for cell in cells:
            yield run_cell(dataset, cell, spec, on_frame=on_frame)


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
            options["num_cpus"] = max(int(workers), 1)
        try:
            ray.init(**options)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise ConfigError(f"--executor ray: cannot start or reach Ray ({address or 'local'}): {exc}") from exc
        started_here = True
    try:
        remote = ray.remote(num_cpus=1)(run_cell_by_spec)
        refs = [remote.remote(dataset_spec, skip_bad, cell, spec) for cell in cells]
        for ref in refs:
            yield ray.get(ref)
    finally:
        if started_here:
            ray.shutdown()
