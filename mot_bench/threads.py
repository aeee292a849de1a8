"""One thread policy for everything in a run that runs PyTorch or ONNX Runtime: how many threads, now.

On a machine busy with other work, torch's OpenMP threads (and ONNX Runtime's spinning pool) wait for each other at
every barrier while one of them is descheduled: 2 threads on 2 cores beside one CPU-bound process embed ~20 times
slower than 1 thread and the learned detector ran 8.1 fps instead of 17.8 (BENCHMARKS.md), while on an idle machine
2 threads are up to ~1.8 times faster. The fastest count is therefore a property of the moment, and
:class:`ThreadPolicy` measures it: :class:`FreeCores` reads, over a window of wall time, the busy CPU time of the
whole machine (``/proc/stat``) minus this process's own (``os.times``): what the others used; what they did not use,
within this process's CPU affinity, is free for its threads. Results are bit-identical across thread counts (torch's
and ONNX Runtime's CPU kernels split a batch's work by thread count, so a count that followed the machine's load
would make the numbers follow it too: a policy therefore changes speed only, never a number, in one of two ways.
:meth:`ThreadPolicy.map` runs fixed pieces of a batch (an encoder's patches in chunks) on as many threads as are free,
each piece at one intra-op thread: the same bits whatever the count. A detector's pieces are frames: where the
harness has several at once (``detect_frames``, :mod:`mot_bench.detector`) the bundled detectors run them through
:meth:`ThreadPolicy.map`, one frame per free core; a single frame (a tracking episode's step) runs at one thread.

Use it in your own tracker or detector exactly as the bundled ones do::

    from mot_bench.threads import ThreadPolicy

    policy = ThreadPolicy(threads=0)          # 0: adapt to the free cores; N: always N
    outs = policy.map(embed, chunks)          # fixed chunks of a batch on the free cores: the same bits always
    with ThreadPolicy(threads=1).torch():     # torch's thread count for this block, restored after
        out = model(image)
    session = ThreadPolicy(1).onnx_session(path)  # an ONNX Runtime session with that count, spinning off

``threads=0`` measures over a short pause (:data:`MEASURE_S`) at first use and again every :data:`REMEASURE_S`
seconds of use (~1 % of the time), at least 1 thread and at most the process's torch thread count (every core, or
C // N inside a ``--workers N`` pool, so workers never oversubscribe). Where ``/proc/stat`` cannot be read (not Linux)
nothing is measured and the cap is used. A container whose ``/proc/stat`` shows the host's CPUs but whose CPU quota
is smaller is measured as the host.
"""
from __future__ import annotations

import os
import time
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: A core counts as free when at least 1 - MARGIN of it is: one thread too many (spin-waiting) costs far
#: more than one too few (at most the 1.8x of a second core).
MARGIN = 0.25
MEASURE_S = 0.1  # the pause over which free cores are measured ...
REMEASURE_S = 10.0  # ... at first use and then every this many seconds


def _proc_stat() -> tuple[float, int] | None:
    """(busy CPU seconds of the whole machine since boot, number of CPUs), or None where unreadable."""
    try:
        with open("/proc/stat", "rb") as fh:
            lines = fh.read().split(b"\n")
    except OSError:
        return None
    fields = lines[0].split()
    if not fields or fields[0] != b"cpu":
        return None
    ticks = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal
    busy = sum(ticks) - ticks[3] - ticks[4]
    n_cpus = sum(1 for line in lines[1:] if line.startswith(b"cpu"))
    return busy / os.sysconf("SC_CLK_TCK"), max(1, n_cpus)


def _own_cpu_seconds() -> float:
    t = os.times()
    return t.user + t.system


def affinity_cores() -> int:
    """Cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def threads_for(free_cores: float, cap: int) -> int:
    """Threads for ``free_cores`` cores left by the others: the cores at least ``1 - MARGIN`` free, at least 1,
    at most ``cap``."""
    return max(1, min(cap, int(free_cores + MARGIN)))


class FreeCores:
    """Cores left free by other processes, measured over the window since the previous reading."""

    def __init__(self) -> None:
        self._last = self._sample()

    @staticmethod
    def _sample() -> tuple[float, float, float, int] | None:
        stat = _proc_stat()
        if stat is None:
            return None
        return time.perf_counter(), stat[0], _own_cpu_seconds(), stat[1]

    @property
    def available(self) -> bool:
        return self._last is not None

    def elapsed(self) -> float:
        """Wall seconds since the window began (0 where nothing is measured)."""
        return time.perf_counter() - self._last[0] if self._last is not None else 0.0

    def read(self) -> float | None:
        """Free cores (usable by this process) over the window since the last reading, then a new window.

        None where nothing can be measured or the window is too short to count a clock tick.
        """
        now = self._sample()
        last, self._last = self._last, now
        if now is None or last is None:
            return None
        wall = now[0] - last[0]
        if wall < 5.0 / os.sysconf("SC_CLK_TCK"):
            self._last = last  # keep the longer window
            return None
        others = max(0.0, (now[1] - last[1]) - (now[2] - last[2])) / wall
        return max(0.0, min(float(affinity_cores()), now[3] - others))

    def measure_now(self, seconds: float = MEASURE_S) -> float | None:
        """Free cores over a short pause of this process (when it is idle)."""
        self.read()
        time.sleep(seconds)
        return self.read()


def torch_threads() -> int:
    """The process's torch thread count (its cap for a policy), without importing torch when nobody has."""
    import sys

    if "torch" not in sys.modules:
        import torch  # noqa: F401 - loaded here, read below
    return int(sys.modules["torch"].get_num_threads())


class ThreadPolicy:
    """How many threads a torch / ONNX Runtime call gets now: ``threads`` when it is > 0, else the free cores
    (module docstring). One policy per model is enough; it is cheap between measurements (a clock read)."""

    def __init__(self, threads: int = 0) -> None:
        if int(threads) < 0:
            from mot_bench.errors import ConfigError

            raise ConfigError(f"threads must be >= 0 (0: adapt to the free cores), got {threads}")
        self.threads = int(threads)
        self.chosen = 0  # the count of the last adaptive measurement (0 before the first)
        self._meter: FreeCores | None = None
        self._sessions: dict[int, Any] = {}
        self._pool: Any = None  # the map()'s worker threads, made on first use with more than one
        self._pool_size = 0

    def __getstate__(self) -> dict[str, Any]:  # a policy travels to worker processes without its pool or sessions
        return {**self.__dict__, "_meter": None, "_sessions": {}, "_pool": None, "_pool_size": 0}

    def count(self, cap: int | None = None) -> int:
        """Threads to use now, at most ``cap`` (default: the process's torch thread count)."""
        if self.threads:
            return self.threads
        cap = torch_threads() if cap is None else max(1, int(cap))
        if self._meter is None:
            self._meter = FreeCores()
        elif self._meter.elapsed() < REMEASURE_S and self.chosen:
            return min(self.chosen, cap)
        free = self._meter.measure_now(MEASURE_S) if self._meter.available else None
        self.chosen = cap if free is None else threads_for(free, cap)
        return self.chosen

    @contextmanager
    def torch(self) -> Iterator[int]:
        """torch's (global) thread count set to :meth:`count` for the block and restored after; yields the count."""
        import torch

        previous = torch.get_num_threads()
        threads = self.count(previous)
        if threads != previous:
            torch.set_num_threads(threads)
        try:
            yield threads
        finally:
            if threads != previous:
                torch.set_num_threads(previous)

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
        """``[fn(item) for item in items]`` on :meth:`count` threads, each torch op at one intra-op thread.

        Why not one call on N intra-op threads: torch's CPU kernels split a batch's work by thread count, so their
        float results differ in the last bits between counts (an embedding batch of 7 on 1 and 2 threads: 9e-8),
        and a count that follows the machine's load would make a run's numbers follow it too. Given the same
        ``items`` (a fixed split of the batch, e.g. :data:`mot_bench.reid.embed.CHUNK` patches), this returns the
        same bits whatever the count, and runs up to ``count`` items at once (torch releases the GIL in its ops).
        """
        if not items:
            return []
        import torch

        previous = torch.get_num_threads()
        threads = min(self.count(previous), len(items))
        if previous != 1:
            torch.set_num_threads(1)
        try:
            if threads <= 1:
                return [fn(item) for item in items]
            if self._pool is None or self._pool_size < threads:
                from concurrent.futures import ThreadPoolExecutor

                if self._pool is not None:
                    self._pool.shutdown(wait=True)
                self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="mot-bench-threads")
                self._pool_size = threads
            futures = [self._pool.submit(fn, item) for item in items]
            return [f.result() for f in futures]
        finally:
            if previous != 1:
                torch.set_num_threads(previous)

    def onnx_session(self, path: str, providers: list[str] | None = None) -> Any:
        """An ``onnxruntime.InferenceSession`` of ``path`` with :meth:`count` intra-op threads and no spinning
        (a spinning pool steals the core its descheduled peer needs). Sessions are kept per count, so asking
        again at every frame costs a dict lookup."""
        threads = self.count()
        session = self._sessions.get(threads)
        if session is None:
            import onnxruntime as ort

            options = ort.SessionOptions()
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
            options.add_session_config_entry("session.intra_op.allow_spinning", "0")
            options.log_severity_level = 3
            session = ort.InferenceSession(path, sess_options=options, providers=providers or ["CPUExecutionProvider"])
            self._sessions[threads] = session
        return session
