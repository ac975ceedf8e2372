"""The one execution seam of the parallel paths: local worker processes or Ray tasks.

Arena games (`selfplay.arena.runner.play_tasks`), AlphaZero self-play chunks
(`training.alphazero.selfplay.SelfPlayPool`) and TD self-play rounds (`training.td.workers`)
all run through a `Backend`:

    backend = make_backend("local" | "ray", workers, ray_address=None)
    ref = backend.put(weights)                     # a large payload shared by every task
    for index, result in backend.map(fn, items, shared=(ref,), chunk=4, ordered=False):
        ...                                        # fn(item, *shared) for each item
    backend.close()

`map` yields `(index into items, result)` — as tasks finish, or in `items` order with
`ordered=True`. The callers own the deterministic part: the task list (one seed per task,
fixed by the run's seed and the task's place in the schedule, never by the worker), and
what is done with results (stored by key, or put back in index order). A task's result
depends only on its item and the shared payload, so it cannot depend on the backend, the
number of workers or the chunk size. `fn` must be a module-level function (it travels by
name); worker-side caches (agents, networks) are keyed by what they were built from.

- `LocalBackend`: a spawn pool from `training.processes.spawn_pool` (workers ignore SIGINT),
  started on first use; `put` returns the object itself (pickled with each chunk, as before).
  A worker that dies (killed, out of memory) stops the map with `WORKER_LOST` (a pool would
  replace it and wait forever for its task).
- `RayBackend`: one Ray task per chunk (`num_cpus=1`, `max_retries`: a worker that dies
  mid-task — killed, out of memory, its node lost — has the task run again elsewhere; an
  exception raised by `fn` is not retried), at most `workers` in flight (0: every CPU the
  cluster offers); `put` is `ray.put`, so weights go to the object store once per iteration
  and a node fetches them once. While it waits, the driver checks every second that the head
  node's GCS still answers (`alive`): a dead head node is `RAY_LOST` within seconds, where Ray
  alone would hang a minute and then end the process. The driver connects with `ray.init(address)`: no address
  finds a running local cluster (`RAY_ADDRESS`, or the latest `ray start` on this machine)
  and else starts one on this machine; `auto` requires a running one; `HOST:PORT` names it.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from training.processes import spawn_pool

BACKENDS = ("local", "ray")
RAY_MISSING = "--backend ray needs Ray: pip install 'selfplay[ray]'"
RAY_LOST = "the Ray cluster is gone ({error}); start it again and rerun with --resume (finished work is kept)"
WORKER_LOST = (
    "a worker process died (exit code {code}: killed, or out of memory); rerun with --resume (finished work is kept)"
)
WAIT_POLL_S = 1.0  # how often a waiting driver checks that the head node is there
GCS_PROBE_TIMEOUT_S = 5.0


def check_backend(backend: str) -> None:
    """ValueError for an unknown backend; RuntimeError (the one-line install hint) when Ray is asked for and missing."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray":
        import_ray()


def prepare_backend(backend: str, ray_address: str | None = None) -> None:
    """check_backend, then (ray) connect now: a wrong address stops a command before it writes anything."""
    check_backend(backend)
    if backend == "ray":
        connect_ray(ray_address)


def import_ray() -> Any:
    """The ray module, or RuntimeError naming the extra that installs it."""
    try:
        import ray
    except ImportError:
        raise RuntimeError(RAY_MISSING) from None
    return ray


def _run_chunk(fn: Callable[..., Any], items: Sequence[Any], *shared: Any) -> list[Any]:
    """Worker side: fn(item, *shared) for each item of one chunk."""
    return [fn(item, *shared) for item in items]


def _chunks(items: Iterable[Any], chunk: int) -> Iterator[tuple[int, list[Any]]]:
    """(index of the first item, up to `chunk` items), in order; reads `items` lazily."""
    batch: list[Any] = []
    start = 0
    for i, item in enumerate(items):
        if not batch:
            start = i
        batch.append(item)
        if len(batch) == chunk:
            yield start, batch
            batch = []
    if batch:
        yield start, batch


def _in_order(results: Iterator[tuple[int, Any]]) -> Iterator[tuple[int, Any]]:
    """Results that arrive in any order, yielded by index 0, 1, 2, ..."""
    waiting: dict[int, Any] = {}
    expect = 0
    for index, result in results:
        waiting[index] = result
        while expect in waiting:
            yield expect, waiting.pop(expect)
            expect += 1


class Backend:
    """Runs fn(item, *shared) for many items somewhere else; see the module docstring."""

    name = "?"
    workers = 1

    def put(self, obj: Any) -> Any:
        """A handle for a payload every task of a map receives (pass it in `shared`)."""
        return obj

    def map(
        self,
        fn: Callable[..., Any],
        items: Iterable[Any],
        shared: Sequence[Any] = (),
        chunk: int = 1,
        ordered: bool = False,
    ) -> Iterator[tuple[int, Any]]:
        """(index, fn(item, *shared)) for every item, `chunk` items per task; as finished, or in order."""
        if chunk < 1:
            raise ValueError(f"chunk must be >= 1, got {chunk}")
        results = self._map(fn, items, tuple(shared), chunk)
        return _in_order(results) if ordered else results

    def _map(self, fn: Callable[..., Any], items: Iterable[Any], shared: tuple[Any, ...], chunk: int) -> Iterator:
        raise NotImplementedError

    def close(self) -> None:
        """Stop whatever the backend started (the Ray cluster itself is left running)."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LocalBackend(Backend):
    """`workers` spawned processes of this machine (started on first use, reused until close)."""

    name = "local"

    def __init__(self, workers: int):
        self.workers = workers if workers > 0 else (os.cpu_count() or 1)
        self.pool: Any = None
        self.processes: list[multiprocessing.Process] = []

    def _map(self, fn: Callable[..., Any], items: Iterable[Any], shared: tuple[Any, ...], chunk: int) -> Iterator:
        if self.pool is None:
            before = set(multiprocessing.active_children())
            self.pool = spawn_pool(self.workers)
            self.processes = [p for p in multiprocessing.active_children() if p not in before]
        results = self.pool.imap_unordered(_LocalChunk(fn, shared), _chunks(items, chunk))
        while True:
            try:
                start, chunk_results = results.next(timeout=WAIT_POLL_S)
            except StopIteration:
                return
            except multiprocessing.TimeoutError:
                # The pool replaces a worker that dies but loses its task: waiting would never end.
                dead = [p for p in self.processes if not p.is_alive()]
                if dead:
                    raise RuntimeError(WORKER_LOST.format(code=dead[0].exitcode)) from None
                continue
            for k, result in enumerate(chunk_results):
                yield start + k, result

    def close(self) -> None:
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None


class _LocalChunk:
    """A picklable (start, items) -> (start, results) for the pool."""

    def __init__(self, fn: Callable[..., Any], shared: tuple[Any, ...]):
        self.fn, self.shared = fn, shared

    def __call__(self, job: tuple[int, list[Any]]) -> tuple[int, list[Any]]:
        start, items = job
        return start, _run_chunk(self.fn, items, *self.shared)


def connect_ray(address: str | None = None) -> Any:
    """The ray module, connected: to `address` (`auto`, HOST:PORT), else a running local cluster or a new one."""
    ray = import_ray()
    if not ray.is_initialized():
        try:
            ray.init(address=address or None, log_to_driver=True, configure_logging=False)
        except ConnectionError as e:
            raise RuntimeError(f"cannot reach a Ray cluster at {address or 'the default address'}: {e}") from None
    return ray


class RayBackend(Backend):
    """One Ray task per chunk, at most `workers` (0: the cluster's CPUs) in flight, each retried on worker loss."""

    name = "ray"

    def __init__(self, workers: int, address: str | None = None, max_retries: int = 3):
        self.ray = connect_ray(address)
        self.gcs = self.ray.get_runtime_context().gcs_address  # HOST:PORT of the head node's GCS
        self.check_alive()  # before asking the GCS anything: a call to a dead one hangs
        cpus = int(self.ray.cluster_resources().get("CPU", 1))
        self.workers = workers if workers > 0 else max(cpus, 1)
        self.remote = self.ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(_run_chunk)

    def alive(self) -> bool:
        """Whether the head node's GCS still takes connections (a dead head makes Ray's own calls hang a minute)."""
        host, _, port = self.gcs.rpartition(":")
        try:
            with socket.create_connection((host, int(port)), timeout=GCS_PROBE_TIMEOUT_S):
                return True
        except OSError:
            return False

    def check_alive(self) -> None:
        """RuntimeError (RAY_LOST) when the head node is gone."""
        if not self.alive():
            raise RuntimeError(RAY_LOST.format(error=f"its head node at {self.gcs} does not answer"))

    def get(self, ref: Any) -> Any:
        """ray.get(ref), watching the head node while it waits (RAY_LOST if it goes)."""
        while not self.ray.wait([ref], timeout=WAIT_POLL_S)[0]:
            self.check_alive()
        return self.ray.get(ref)

    def put(self, obj: Any) -> Any:
        self.check_alive()
        return self.ray.put(obj)

    def _map(self, fn: Callable[..., Any], items: Iterable[Any], shared: tuple[Any, ...], chunk: int) -> Iterator:
        ray = self.ray
        pending: dict[Any, int] = {}
        jobs = _chunks(items, chunk)
        try:
            for start, batch in jobs:
                pending[self.remote.remote(fn, batch, *shared)] = start
                while len(pending) >= self.workers:
                    yield from self._collect(pending)
            while pending:
                yield from self._collect(pending)
        finally:
            if pending and self.alive():  # the caller stopped early (SPRT) or something failed
                for ref in pending:
                    ray.cancel(ref, force=True)

    def _collect(self, pending: dict[Any, int]) -> Iterator[tuple[int, Any]]:
        ray = self.ray
        try:
            done: list[Any] = []
            while not done:  # poll, so a dead head node is noticed in seconds (Ray itself waits 60 s, then exits)
                done, _ = ray.wait(list(pending), num_returns=1, timeout=WAIT_POLL_S)
                if not done:
                    self.check_alive()
            start = pending.pop(done[0])
            results = ray.get(done[0])
        except ray.exceptions.RayTaskError as e:  # fn raised: its own exception (ValueError...), not retried
            cause = getattr(e, "cause", None)
            raise (cause if isinstance(cause, Exception) else e.as_instanceof_cause()) from None
        except (ray.exceptions.RayError, ConnectionError) as e:  # retries used up, node or head lost
            raise RuntimeError(RAY_LOST.format(error=str(e).splitlines()[0] if str(e) else type(e).__name__)) from None
        for k, result in enumerate(results):
            yield start + k, result


def make_backend(backend: str, workers: int, ray_address: str | None = None) -> Backend:
    """A backend by name: "local" (spawned processes) or "ray" (tasks on a Ray cluster)."""
    check_backend(backend)
    if backend == "ray":
        return RayBackend(workers, ray_address)
    return LocalBackend(workers)
