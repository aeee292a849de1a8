"""Where independent jobs run: in this process, in a local process pool, or as Ray tasks. Same jobs, same results.

The one parallel layer of the project (the bottom of the house: it knows nothing of runs, folds or boards). A
command builds its own jobs from names (a dataset spec, a fold, a method), so any worker can rebuild what it needs:
the synthetic benchmark from its seed (each machine builds its own cache), real data from a path every worker can
read (a shared file system on a multi-node cluster). :meth:`Executor.map` yields results in job order, so an
output never depends on which worker was faster, and the driver writes every output itself, atomically.

Faults: a worker process that dies mid-job (killed, out of memory) has its unfinished jobs run again, up to
:data:`RETRIES` times (Ray's own task retry on a cluster; a fresh pool locally), so a job must be repeatable: the
same inputs give the same result, and whatever it writes it writes atomically. An exception a job raises is not a
fault: it reaches the caller as the sequential loop would raise it. Ctrl-C stops the jobs not yet started.

Ray (``pip install 'mot-bench[ray]'``): without ``address`` a local Ray of ``workers`` CPUs is started at the first
map and kept for the command's next ones (:func:`release_ray` ends it), with node address 127.0.0.1 and no
dashboard. Ray has no authentication (anyone reaching a cluster's ports can run code there), and Ray 2.x binds its
services to every interface whatever the node address, so a command started with ``--executor ray`` and no
``--address`` runs in a private network namespace that has only the loopback interface
(:func:`private_network_command`: ``unshare --net`` on Linux): nothing outside the machine can reach the local Ray.
Where no namespace can be made, the command says so in one line and goes on.

With ``address`` (``HOST:PORT``, ``ray://HOST:10001`` or ``auto``) the jobs run on that cluster, each asking for
``cpus`` CPUs and ``gpus`` GPUs (a ``--device cuda`` training asks for one).
"""
from __future__ import annotations

import os
import sys
from concurrent.futures import BrokenExecutor, ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence, TypeVar

from mot_bench.errors import ConfigError

EXECUTORS = ("local", "ray")
RETRIES = 2  # runs of a job beyond the first after its worker died
LOOPBACK = "127.0.0.1"

T = TypeVar("T")


def _limit_threads(threads: int) -> None:
    """Pool initializer: N workers on C cores each get C // N torch / OpenMP threads, not C each."""
    os.environ["OMP_NUM_THREADS"] = str(threads)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def available_cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@dataclass(frozen=True)
class Executor:
    """``kind`` ``local`` (``workers`` processes; 1: this process) or ``ray`` (a local Ray of ``workers`` CPUs, or the
    cluster at ``address``)."""

    kind: str = "local"
    workers: int = 1
    address: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise ConfigError(f"--executor {self.kind!r}: expected one of {', '.join(EXECUTORS)}")
        if int(self.workers) < 1:
            raise ConfigError(f"--workers {self.workers}: must be >= 1")
        if self.address is not None and self.kind != "ray":
            raise ConfigError("--address names a Ray cluster: use it with --executor ray")

    @property
    def parallel(self) -> bool:
        """Whether jobs leave this process (a pool or Ray), so a job's own progress cannot be shown here."""
        return self.kind == "ray" or self.workers > 1

    def map(self, fn: Callable[..., T], jobs: Sequence[tuple], cpus: int = 1, gpus: float = 0) -> Iterator[T]:
        """``fn(*job)`` for every job, results in job order (module docstring). ``fn`` must be a module-level
        function and every job picklable when the jobs leave this process."""
        if self.kind == "ray":
            return ray_map(fn, jobs, self.workers, self.address, cpus, gpus)
        return map_jobs(fn, jobs, self.workers)


def map_jobs(fn: Callable[..., T], jobs: Sequence[tuple], workers: int = 1) -> Iterator[T]:
    """``fn(*job)`` for every job, in a local process pool when ``workers > 1``; results in job order.

    A pool whose worker died (``BrokenProcessPool``) is replaced and the jobs without a result are submitted again,
    up to :data:`RETRIES` times; an exception a job raises (a :class:`~mot_bench.errors.MotBenchError` included)
    is raised here, as the sequential loop would.
    """
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield fn(*job)
        return
    workers = min(workers, len(jobs))
    threads = max(1, available_cores() // workers)
    results: dict[int, Any] = {}
    pending = list(range(len(jobs)))
    next_out = 0
    for attempt in range(RETRIES + 1):
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_limit_threads, initargs=(threads,))
        try:
            futures = {i: pool.submit(fn, *jobs[i]) for i in pending}
            for i in sorted(futures):
                results[i] = futures[i].result()
                pending.remove(i)
                while next_out in results:  # in job order, as soon as the next one is there
                    yield results.pop(next_out)
                    next_out += 1
            return
        except BrokenExecutor:
            if attempt == RETRIES:
                raise ConfigError(f"a worker process died {RETRIES + 1} times running the same jobs (killed, or out "
                                  "of memory?); nothing half-written is kept: re-run the command to resume") from None
        finally:  # on an error (or Ctrl-C) the jobs not yet started are dropped, not waited for
            pool.shutdown(wait=True, cancel_futures=True)


def check_reachable(address: str) -> None:
    """Fail fast, in one line, on a cluster address nothing listens on (Ray itself retries for minutes)."""
    import socket

    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if address == "auto" or not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host or LOOPBACK, int(port)), timeout=3).close()
    except OSError as exc:
        raise ConfigError(f"--executor ray: cannot start or reach Ray at {address}: {exc}") from None


def ray_map(fn: Callable[..., T], jobs: Sequence[tuple], workers: int = 1, address: str | None = None,
            cpus: int = 1, gpus: float = 0) -> Iterator[T]:
    """``fn(*job)`` for every job as Ray tasks (on the cluster at ``address``, else a local Ray of ``workers`` x
    ``cpus`` CPUs bound to the loopback address); results in job order. Ray missing or unreachable: one line."""
    try:
        import ray
    except ImportError:
        raise ConfigError("--executor ray needs Ray: pip install 'mot-bench[ray]'") from None
    if address:
        check_reachable(address)
    _connect(ray, address, max(int(workers), 1) * max(int(cpus), 1))
    remote = ray.remote(num_cpus=max(int(cpus), 1), num_gpus=gpus, max_retries=RETRIES)(_with_threads)
    refs = [remote.remote(fn, int(cpus), *job) for job in jobs]
    received = 0
    try:
        for ref in refs:
            result = ray.get(ref)
            received += 1
            yield result
    except BaseException:
        _cancel_unfinished(ray, refs[received:])
        raise


#: the Ray session this process started ((address, CPUs) it was asked for), kept for the next map: a command that
#: maps several times (``leaderboard --update``: once per method) pays Ray's start-up and its workers' imports and
#: dataset loads once, not per map (the workers keep what :func:`mot_bench.data.specs.worker_dataset` loaded).
#: The command ends it (:func:`release_ray`; Ray's own exit handler otherwise).
_started: dict[str, Any] = {}


def release_ray() -> None:
    """End the Ray session :func:`ray_map` started in this process, if any (one someone else started is left)."""
    if not _started:
        return
    ray = sys.modules.get("ray")
    _started.clear()
    if ray is not None and ray.is_initialized():
        ray.shutdown()


def _connect(ray: Any, address: str | None, num_cpus: int) -> None:
    """Connect to ``address`` or start a local Ray of ``num_cpus`` CPUs, unless this process is already connected
    to that (or to a Ray someone else started in it, which is used as it is)."""
    wanted = (address, None if address else num_cpus)
    if ray.is_initialized():
        if _started.get("key", wanted) == wanted:
            return
        ray.shutdown()  # the local Ray of another size, or another cluster, that this process started
        _started.clear()
    options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    if address:
        options["address"] = address
    else:  # our own Ray ("local": never a cluster found in the environment), advertised on the loopback address
        options.update(address="local", num_cpus=num_cpus, _node_ip_address=LOOPBACK)
    try:
        ray.init(**options)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise ConfigError(f"--executor ray: cannot start or reach Ray ({address or 'local'}): {exc}") from exc
    _started["key"] = wanted


def _cancel_unfinished(ray: Any, refs: Sequence[Any]) -> None:
    """Ctrl-C, a failed job or a caller that stops reading: the tasks not yet finished are cancelled, not waited
    for. Never a finished one: Ray 2.61 aborts the driver (``Check failed: it != submissible_tasks_.end()`` in
    ``task_manager.cc``) when a cancel races the reply of a task that is completing, as it did in CI when a
    generator left after its last result was closed and cancelled every task."""
    if not refs:
        return
    _, unfinished = ray.wait(list(refs), num_returns=len(refs), timeout=0)
    for ref in unfinished:
        ray.cancel(ref, force=False)


def _with_threads(fn: Callable[..., T], cpus: int, *job: Any) -> T:
    """A Ray task: ``fn(*job)`` with torch / OpenMP threads set to the task's CPUs (as a pool's initializer does)."""
    _limit_threads(max(1, int(cpus)))
    return fn(*job)


#: set in the environment of a command re-run in its private network namespace (so it does not re-run again)
PRIVATE_NETWORK_ENV = "MOT_BENCH_PRIVATE_NETWORK"


def private_network_command(argv: Sequence[str]) -> list[str] | None:
    """The command line that runs ``mot-bench argv`` again in a private network namespace holding only the loopback
    interface (an unprivileged ``unshare --net --map-root-user``, loopback brought up), or None where that cannot
    be made here (not Linux, no ``unshare`` / ``ip``, user namespaces disabled) or this already is such a run."""
    import shutil
    import subprocess

    if os.environ.get(PRIVATE_NETWORK_ENV) or not sys.platform.startswith("linux"):
        return None
    unshare, ip = shutil.which("unshare"), shutil.which("ip")
    if unshare is None or ip is None:
        return None
    base = [unshare, "--net", "--map-root-user", "--"]
    try:
        probe = subprocess.run([*base, ip, "link", "set", "lo", "up"], capture_output=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    if probe.returncode != 0:
        return None
    return [*base, "sh", "-c", f'"{ip}" link set lo up && exec "$0" "$@"', sys.executable, "-m", "mot_bench", *argv]
