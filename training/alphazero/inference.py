"""The inference server of AlphaZero self-play: one network on the device, every worker's leaves in one batch.

    server = start_server(backend, game, cfg, device)   # a process of this machine, or a Ray actor
    server.load(weights)                                 # once per iteration (resets the counters)
    evaluator = ServerEvaluator(server.spec.connect(), cache_size)   # in a worker: the mcts evaluator
    server.stats()                                       # ServerStats since the last load
    server.close()

Workers send one request per search round (the encoded leaves of their `parallel_games` trees,
cache misses only: each worker keeps its own evaluation cache). The server collects requests
into a batch (`Batcher`) and runs it when it holds `max_batch` positions or when its first
request has waited `max_wait_ms`; a request that would overflow the batch closes it first, and one
larger than `max_batch` is split. With `fixed_batch` every forward pass is padded to `max_batch`
rows: a position's output then depends only on the position (checked by the tests on CPU), not on
which other workers' leaves shared its pass, so the samples are byte-identical from run to run
whatever the timing. Without padding a row's last bits depend on the batch size (CPU kernels block
by size), and batches form by timing, so runs agree only up to rounding.

- Local processes (`LocalServer`): a spawned process listening on a Unix socket (an
  authenticated `multiprocessing.connection.Listener`); workers connect once and keep the
  connection (`ServerAddress.connect`, cached per process).
- Ray (`RayServer`): an async actor (`InferenceActor`) asking for one GPU when the device is
  cuda (no CPU: it waits on the workers most of the time); the tasks get its handle.
A server that dies is a one-line RuntimeError in every worker waiting on it (`SERVER_LOST`), and
a worker that dies only drops its connection.
"""

from __future__ import annotations

import asyncio
import os
import shutil
import signal
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from multiprocessing import connection, get_context
from typing import Any

import numpy as np
import torch

import games
from games.spec import GameSpec
from training.alphazero.config import AlphaZeroConfig, NetConfig
from training.alphazero.net import CachedEvaluator, InferenceNet, load_numpy_state, make_net, resolve_device
from training.threads import torch_threads

SERVER_LOST = "the self-play inference server stopped ({error}); rerun with --resume (finished iterations are kept)"
START_TIMEOUT_S = 120.0  # spawning the server imports torch: seconds on a loaded machine


# --- the batching rule and one batch's forward passes (shared by the process and the actor) --------


class Batcher:
    """Requests waiting for a forward pass: a batch closes at `max_batch` rows or `max_wait_s` after its first request."""

    def __init__(self, max_batch: int, max_wait_s: float):
        self.max_batch = max_batch
        self.max_wait_s = max_wait_s
        self.pending: list[Any] = []
        self.rows = 0
        self.since = 0.0  # when the first pending request arrived

    def add(self, request: Any, rows: int, now: float) -> list[list[Any]]:
        """Queue a request of `rows` positions; returns the batches this closes (0, 1 or 2), oldest first."""
        closed = []
        if self.pending and self.rows + rows > self.max_batch:
            closed.append(self.take())
        if not self.pending:
            self.since = now
        self.pending.append(request)
        self.rows += rows
        if self.rows >= self.max_batch:
            closed.append(self.take())
        return closed

    def due(self, now: float) -> bool:
        """Whether the pending batch has waited max_wait_s."""
        return bool(self.pending) and now - self.since >= self.max_wait_s

    def timeout(self, now: float) -> float | None:
        """Seconds until the pending batch is due (None when nothing waits)."""
        return None if not self.pending else max(self.since + self.max_wait_s - now, 0.0)

    def take(self) -> list[Any]:
        """The pending requests (emptied)."""
        batch, self.pending, self.rows = self.pending, [], 0
        return batch


@dataclass
class ServerStats:
    """What the server did since its last weights load."""

    requests: int = 0
    passes: int = 0  # forward passes
    positions: int = 0  # rows asked for
    padded: int = 0  # rows added to fill fixed batches
    forward_seconds: float = 0.0
    seconds: float = 0.0  # since the load

    def as_dict(self) -> dict[str, float]:
        """Metrics for metrics.jsonl (server_*)."""
        return {
            "server_requests": self.requests,
            "server_passes": self.passes,
            "server_mean_batch": self.positions / max(self.passes, 1),
            "server_fill": self.positions / max(self.positions + self.padded, 1),
            "server_busy": self.forward_seconds / max(self.seconds, 1e-9),
            "server_forward_s": self.forward_seconds,
        }


class Model:
    """The server's network on its device, run on batches of requests (obs [n, *shape], mask [n, A])."""

    def __init__(
        self, game_name: str, net: dict[str, Any], device: str, max_batch: int, fixed_batch: bool, precision: str
    ):
        game = GameSpec.parse(game_name).make()
        self.device = torch.device(resolve_device(device))
        self.net = make_net(game, NetConfig(**net)).to(self.device).eval()
        self.precision = precision
        self.inference = InferenceNet(self.net, str(self.device), precision)
        self.max_batch, self.fixed_batch = max_batch, fixed_batch
        self.stats = ServerStats()
        self.loaded = time.perf_counter()

    def load(self, weights: dict[str, np.ndarray]) -> None:
        """New weights (a new iteration); the counters start again."""
        load_numpy_state(self.net, weights)  # copied onto the device
        self.net.eval()
        self.inference = InferenceNet(self.net, str(self.device), self.precision)
        self.stats = ServerStats()
        self.loaded = time.perf_counter()

    def run(self, requests: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
        """(priors [n, A], values [n]) for each request, from forward passes of at most max_batch rows."""
        obs = np.concatenate([o for o, _ in requests])  # [N, *shape]
        mask = np.concatenate([m for _, m in requests])  # [N, A]
        n, b = len(obs), self.max_batch
        priors, values = [], []
        t0 = time.perf_counter()
        for start in range(0, n, b):
            o, m = obs[start : start + b], mask[start : start + b]
            rows = len(o)
            if self.fixed_batch and rows < b:  # zero rows, nothing legal: a uniform prior, discarded below
                o = np.concatenate([o, np.zeros((b - rows, *o.shape[1:]), o.dtype)])
                m = np.concatenate([m, np.zeros((b - rows, m.shape[1]), m.dtype)])
                self.stats.padded += b - rows
            p, v = self.inference(o, m)
            priors.append(p[:rows])
            values.append(v[:rows])
            self.stats.passes += 1
        self.stats.forward_seconds += time.perf_counter() - t0
        self.stats.requests += len(requests)
        self.stats.positions += n
        p_all, v_all = np.concatenate(priors), np.concatenate(values)
        out, start = [], 0
        for o, _ in requests:
            out.append((p_all[start : start + len(o)], v_all[start : start + len(o)]))
            start += len(o)
        return out

    def current_stats(self) -> ServerStats:
        """The counters, with the time since the last load."""
        self.stats.seconds = time.perf_counter() - self.loaded
        return self.stats


def model_args(game: games.Game, cfg: AlphaZeroConfig, device: str) -> tuple:
    """The picklable arguments of `Model` for a run."""
    sp = cfg.selfplay
    return (str(GameSpec.of(game)), asdict(cfg.net), device, sp.max_batch, sp.fixed_batch, sp.precision)


# --- workers' side ----------------------------------------------------------------------------------


class ServerEvaluator(CachedEvaluator):
    """The mcts evaluator whose network calls go to an inference server (`client.infer`); caches like NetEvaluator."""

    def __init__(self, client: Any, cache_size: int = 0):
        super().__init__(cache_size)
        self.client = client

    def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Priors [N, A], values [N] from the server."""
        return self.client.infer(obs, mask)


_clients: dict[str, ServerClient] = {}  # this process's connections, by server address


@dataclass(frozen=True)
class ServerAddress:
    """Where a local server listens (picklable: workers receive it with their task)."""

    address: str
    authkey: bytes

    def connect(self) -> ServerClient:
        """This process's connection to the server (made once, then reused)."""
        client = _clients.get(self.address)
        if client is None or client.closed:
            client = _clients[self.address] = ServerClient(self.address, self.authkey)
        return client


class ServerClient:
    """One connection to a local server: request -> reply, server loss as one RuntimeError."""

    def __init__(self, address: str, authkey: bytes):
        self.closed = False
        try:
            self.conn = connection.Client(address, family="AF_UNIX", authkey=authkey)
        except (OSError, EOFError, connection.AuthenticationError) as e:
            self.closed = True
            raise RuntimeError(SERVER_LOST.format(error=f"cannot connect: {e}")) from None

    def request(self, message: tuple) -> Any:
        """Send one message, return the server's answer."""
        try:
            self.conn.send(message)
            status, payload = self.conn.recv()
        except (OSError, EOFError) as e:
            self.close()
            raise RuntimeError(
                SERVER_LOST.format(error=f"{type(e).__name__}: {e}" if str(e) else type(e).__name__)
            ) from None
        if status == "error":
            raise RuntimeError(f"the self-play inference server failed: {payload}")
        return payload

    def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Priors [N, A], values [N] for encoded states."""
        return self.request(("infer", obs, mask))

    def close(self) -> None:
        """Drop the connection."""
        if not self.closed:
            self.closed = True
            self.conn.close()


# --- a local server process -------------------------------------------------------------------------


def _serve(address: str, authkey: bytes, args: tuple, max_wait_ms: float, ready: Any, parent: int) -> None:
    """The server process: accept connections, batch their requests, answer each with its rows."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's; it stops us
    torch_threads(1)
    try:
        model = Model(*args)
        listener = connection.Listener(address, family="AF_UNIX", authkey=authkey)
    except Exception as e:  # reported to the driver as its one line
        ready.send(f"{type(e).__name__}: {e}")
        return
    ready.send("ok")
    wake_r, wake_w = get_context("spawn").Pipe(duplex=False)
    fresh: list[Any] = []
    lock = threading.Lock()
    stopping = threading.Event()

    def accept() -> None:
        while not stopping.is_set():
            try:
                conn = listener.accept()
            except (OSError, EOFError, connection.AuthenticationError):
                continue  # a failed handshake; or the listener closed, and `stopping` is set
            with lock:
                fresh.append(conn)
            wake_w.send(b"")

    threading.Thread(target=accept, daemon=True).start()
    batcher = Batcher(model.max_batch, max_wait_ms / 1000.0)
    conns: list[Any] = []

    def flush(batch: list[tuple[Any, np.ndarray, np.ndarray]]) -> None:
        try:
            results = model.run([(o, m) for _, o, m in batch])
            replies = [("ok", r) for r in results]
        except Exception as e:  # a bad request: every client of the batch hears why
            replies = [("error", f"{type(e).__name__}: {e}")] * len(batch)
        for (conn, _, _), reply in zip(batch, replies, strict=True):
            try:
                conn.send(reply)
            except OSError:
                pass  # that worker is gone; its connection drops at the next wait

    running = True
    while running:
        now = time.perf_counter()
        wait = batcher.timeout(now)
        for conn in connection.wait([wake_r, *conns], timeout=1.0 if wait is None else min(wait, 1.0)):
            if conn is wake_r:
                wake_r.recv()
                with lock:
                    conns.extend(fresh)
                    fresh.clear()
                continue
            try:
                message = conn.recv()
            except (OSError, EOFError):  # a worker finished or died: drop its connection
                conns.remove(conn)
                conn.close()
                continue
            kind = message[0]
            if kind == "infer":
                for batch in batcher.add((conn, message[1], message[2]), len(message[1]), time.perf_counter()):
                    flush(batch)
            elif kind == "load":
                try:
                    model.load(message[1])
                    conn.send(("ok", None))
                except Exception as e:
                    conn.send(("error", f"cannot load the weights: {type(e).__name__}: {e}"))
            elif kind == "stats":
                conn.send(("ok", model.current_stats()))
            elif kind == "stop":
                conn.send(("ok", None))
                running = False
        if batcher.due(time.perf_counter()):
            flush(batcher.take())
        if os.getppid() != parent:  # the driver died without stopping us
            running = False
    stopping.set()
    listener.close()


class LocalServer:
    """A server process of this machine (`_serve`), started now; `spec` is what the workers connect to."""

    def __init__(self, args: tuple, max_wait_ms: float):
        self.folder = tempfile.mkdtemp(prefix="selfplay-inference-")
        ctx = get_context("spawn")
        theirs, ours = ctx.Pipe(duplex=False)
        self.spec = ServerAddress(os.path.join(self.folder, "socket"), os.urandom(16))
        self.process = ctx.Process(
            target=_serve,
            args=(self.spec.address, self.spec.authkey, args, max_wait_ms, ours, os.getpid()),
            daemon=True,
            name="selfplay-inference",
        )
        self.process.start()
        ours.close()
        try:
            deadline = time.monotonic() + START_TIMEOUT_S
            while not theirs.poll(0.2):
                if not self.process.is_alive() or time.monotonic() > deadline:
                    raise RuntimeError(SERVER_LOST.format(error="it did not start"))
            try:
                status = theirs.recv()
            except EOFError:  # it died before answering (its own stderr says why)
                raise RuntimeError(SERVER_LOST.format(error="it did not start")) from None
            if status != "ok":
                raise RuntimeError(f"the self-play inference server cannot start: {status}")
            self.client = ServerClient(self.spec.address, self.spec.authkey)
        except BaseException:
            self.close()
            raise

    def load(self, weights: dict[str, np.ndarray]) -> None:
        """New weights for every worker (once per iteration)."""
        self.client.request(("load", weights))

    def stats(self) -> ServerStats:
        """What the server did since the last load."""
        return self.client.request(("stats",))

    def close(self) -> None:
        """Stop the process (asked, then terminated) and remove its socket folder."""
        client = getattr(self, "client", None)
        if client is not None and not client.closed:
            try:
                client.request(("stop",))
            except RuntimeError:
                pass
            client.close()
        stale = _clients.pop(self.spec.address, None)  # this process's own worker-side connection (W = 1)
        if stale is not None:
            stale.close()
        self.process.join(5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        shutil.rmtree(self.folder, ignore_errors=True)


# --- a Ray actor ------------------------------------------------------------------------------------


class InferenceActor:
    """The Ray twin of `_serve`: async `infer` calls from the tasks, batched by the same `Batcher`."""

    def __init__(self, args: tuple, max_wait_ms: float):
        torch_threads(1)
        self.model = Model(*args)
        self.batcher = Batcher(self.model.max_batch, max_wait_ms / 1000.0)
        self.timer: asyncio.TimerHandle | None = None

    def load(self, weights: dict[str, np.ndarray]) -> None:
        """New weights (once per iteration)."""
        self.model.load(weights)

    def stats(self) -> ServerStats:
        """What the actor did since the last load."""
        return self.model.current_stats()

    async def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Priors [N, A], values [N], answered when this request's batch has run."""
        loop = asyncio.get_running_loop()
        done = loop.create_future()
        for batch in self.batcher.add((done, obs, mask), len(obs), time.perf_counter()):
            self._run(batch)
        self._arm(loop)
        return await done

    def _arm(self, loop: asyncio.AbstractEventLoop) -> None:
        if self.batcher.pending and self.timer is None:
            self.timer = loop.call_later(self.batcher.timeout(time.perf_counter()) or 0.0, self._due, loop)

    def _due(self, loop: asyncio.AbstractEventLoop) -> None:
        self.timer = None
        if self.batcher.due(time.perf_counter()):
            self._run(self.batcher.take())
        self._arm(loop)

    def _run(self, batch: list[tuple[asyncio.Future, np.ndarray, np.ndarray]]) -> None:
        try:
            results = self.model.run([(o, m) for _, o, m in batch])
        except Exception as e:
            for done, _, _ in batch:
                done.set_exception(RuntimeError(f"the self-play inference server failed: {type(e).__name__}: {e}"))
            return
        for (done, _, _), r in zip(batch, results, strict=True):
            done.set_result(r)


@dataclass(frozen=True)
class ActorAddress:
    """A Ray actor's handle (picklable into tasks)."""

    handle: Any

    def connect(self) -> ActorClient:
        """A client of the actor."""
        return ActorClient(self.handle)


class ActorClient:
    """Calls to the actor, its loss as one RuntimeError."""

    def __init__(self, handle: Any, get: Any = None):
        self.handle = handle
        self.get = get  # the driver's: RayBackend.get, which notices a dead head node

    def call(self, method: str, *args: Any) -> Any:
        """ray.get of one actor method call."""
        import ray

        try:
            return (self.get or ray.get)(getattr(self.handle, method).remote(*args))
        except ray.exceptions.RayActorError as e:
            raise RuntimeError(
                SERVER_LOST.format(error=str(e).splitlines()[0] if str(e) else "the actor died")
            ) from None
        except ray.exceptions.RayTaskError as e:
            cause = getattr(e, "cause", None)
            raise (cause if isinstance(cause, Exception) else RuntimeError(str(e).splitlines()[0])) from None

    def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Priors [N, A], values [N] for encoded states."""
        return self.call("infer", obs, mask)


class RayServer:
    """An `InferenceActor` on the cluster: one GPU when the device is cuda and the cluster has one."""

    def __init__(self, backend: Any, args: tuple, max_wait_ms: float):
        self.backend = backend
        ray = self.ray = backend.ray
        device = args[2]
        gpus = 1 if device == "cuda" and ray.cluster_resources().get("GPU", 0) >= 1 else 0
        if gpus == 0 and device == "cuda":
            args = (*args[:2], "cpu", *args[3:])
        actor = ray.remote(num_cpus=0, num_gpus=gpus, max_restarts=0, max_concurrency=1000)(InferenceActor)
        self.handle = actor.remote(args, max_wait_ms)
        self.spec = ActorAddress(self.handle)
        self.client = ActorClient(self.handle, backend.get)

    def load(self, weights: dict[str, np.ndarray]) -> None:
        """New weights (once per iteration)."""
        self.client.call("load", weights)

    def stats(self) -> ServerStats:
        """What the actor did since the last load."""
        return self.client.call("stats")

    def close(self) -> None:
        """End the actor."""
        if self.backend.alive():  # else the cluster is gone, and the actor with it
            self.ray.kill(self.handle)


def start_server(backend: Any, game: games.Game, cfg: AlphaZeroConfig, device: str) -> LocalServer | RayServer:
    """The inference server of a run: a Ray actor on a Ray backend, else a local process."""
    args = model_args(game, cfg, device)
    if backend is not None and backend.name == "ray":
        return RayServer(backend, args, cfg.selfplay.max_wait_ms)
    return LocalServer(args, cfg.selfplay.max_wait_ms)
