"""The self-play inference server (training/alphazero/inference.py), run on the CPU through the same path a GPU takes.

Tiny tic-tac-toe nets; the server is a real spawned process listening on a Unix socket. Clients
here are `ServerClient`s in threads (the server cannot tell them from worker processes) or the
real `SelfPlayPool` workers.
"""

import multiprocessing
import os
import random
import signal
import threading
import time

import numpy as np
import pytest
import torch

import games
from training.alphazero import selfplay as selfplay_module
from training.alphazero.config import AlphaZeroConfig, load_config
from training.alphazero.inference import SERVER_LOST, Batcher, LocalServer, ServerClient, model_args
from training.alphazero.net import InferenceNet, encode, make_net, resolve_device, state_dict_numpy
from training.alphazero.selfplay import SelfPlayPool

TTT = games.make("tictactoe")
TINY = ["net.channels=8", "net.blocks=1", "net.value_hidden=8", "mcts.sims=6"]


def config(*sets: str) -> AlphaZeroConfig:
    return load_config(None, [*TINY, *sets])


def positions(n: int, seed: int = 0) -> list:
    """`n` distinct non-terminal tic-tac-toe positions from random play."""
    rng, seen, out = random.Random(seed), set(), []
    while len(out) < n:
        s = TTT.initial_state()
        for _ in range(rng.randrange(0, 7)):
            s = s.apply(rng.choice(s.legal_actions()))
            if s.is_terminal():
                break
        if not s.is_terminal() and s.key() not in seen:
            seen.add(s.key())
            out.append(s)
    return out


@pytest.fixture
def weights():
    return state_dict_numpy(make_net(TTT, config().net, seed=0))


@pytest.fixture
def server_of(weights):
    """A factory of started servers (weights loaded), all closed at the end."""
    started = []

    def start(*sets: str) -> LocalServer:
        cfg = config(*sets)
        server = LocalServer(model_args(TTT, cfg, "cpu"), cfg.selfplay.max_wait_ms)
        started.append(server)
        server.load(weights)
        return server

    yield start
    for server in started:
        server.close()


def client(server: LocalServer) -> ServerClient:
    return ServerClient(server.spec.address, server.spec.authkey)


# --- the batching rule, on a hand clock --------------------------------------------------------------


def test_batcher_closes_a_batch_at_max_batch_rows_or_after_max_wait():
    b = Batcher(max_batch=8, max_wait_s=0.010)
    assert b.add("a", 3, now=1.000) == [] and b.timeout(1.004) == pytest.approx(0.006)
    assert not b.due(1.009)
    assert b.add("b", 3, now=1.005) == []  # 6 rows: still open; the wait counts from "a"
    assert b.due(1.010) and b.take() == ["a", "b"] and b.timeout(1.010) is None
    assert b.add("c", 5, now=2.0) == []
    assert b.add("d", 4, now=2.001) == [["c"]]  # 5 + 4 > 8: "c" goes alone, "d" opens the next batch
    assert b.timeout(2.001) == pytest.approx(0.010)  # ... which waits from "d"'s arrival
    assert b.add("e", 4, now=2.002) == [["d", "e"]]  # exactly 8
    assert b.add("f", 20, now=3.0) == [["f"]]  # larger than max_batch: runs at once (split by the model)
    zero = Batcher(max_batch=8, max_wait_s=0.0)
    zero.add("g", 1, now=4.0)
    assert zero.due(4.0)  # max_wait 0: every request runs as soon as it is read


# --- answers ---------------------------------------------------------------------------------------


def test_server_returns_exactly_what_a_direct_inference_pass_returns(server_of, weights, one_torch_thread):
    states = positions(40)
    obs, mask = encode(states)
    net = make_net(TTT, config().net)
    net.load_state_dict({k: torch.from_numpy(v) for k, v in weights.items()})
    net.eval()
    forward = InferenceNet(net, "cpu")  # the server's arithmetic: batch norm folded, fp32 (the config's precision)
    # unpadded: one request is one forward pass of the same rows
    p, v = client(server_of("selfplay.fixed_batch=false", "selfplay.max_batch=64")).infer(obs, mask)
    ref_p, ref_v = forward(obs, mask)
    assert p.tobytes() == ref_p.tobytes() and v.tobytes() == ref_v.tobytes()
    assert p.dtype == np.float32 and v.dtype == np.float64 and p.shape == (40, TTT.num_actions)
    # padded to max_batch = 16: passes of rows 0-15, 16-31, 32-39 + 8 zero rows
    server = server_of("selfplay.max_batch=16")
    p, v = client(server).infer(obs, mask)
    pad_o = np.concatenate([obs[32:], np.zeros((8, *obs.shape[1:]), np.float32)])
    pad_m = np.concatenate([mask[32:], np.zeros((8, mask.shape[1]), bool)])
    parts = [forward(obs[:16], mask[:16]), forward(obs[16:32], mask[16:32])]
    last = forward(pad_o, pad_m)
    ref_p = np.concatenate([parts[0][0], parts[1][0], last[0][:8]])
    ref_v = np.concatenate([parts[0][1], parts[1][1], last[1][:8]])
    assert p.tobytes() == ref_p.tobytes() and v.tobytes() == ref_v.tobytes()
    stats = server.stats()
    assert (stats.requests, stats.passes, stats.positions, stats.padded) == (1, 3, 40, 8)
    # the priors are a distribution over the legal moves only
    assert np.allclose(p.sum(axis=1), 1.0, atol=1e-5) and (p[~mask] < 1e-6).all()


def rows_computed_alike(rows: int = 32) -> bool:
    """Whether this CPU gives a row of the server's network the same bits wherever it sits in one pass.

    True on the Intel machine the server was built on; on an AMD EPYC machine (2026-12-21) 4 of 32
    positions got other last bits at other rows of one fixed-size pass.
    """
    obs, mask = encode(positions(rows, seed=2))
    for seed in range(3):
        torch.manual_seed(seed)
        forward = InferenceNet(make_net(TTT, config().net).eval(), "cpu")
        p, v = forward(obs, mask)
        for k in range(rows):
            one_o, one_m = np.zeros_like(obs), np.zeros_like(mask)
            one_o[0], one_m[0] = obs[k], mask[k]
            p1, v1 = forward(one_o, one_m)
            if p1[0].tobytes() != p[k].tobytes() or v1[0].tobytes() != v[k].tobytes():
                return False
    return True


def test_a_fixed_batch_answer_does_not_depend_on_what_shares_the_pass(server_of, one_torch_thread):
    # With fixed_batch each pass has max_batch rows, so a position's output is a function of the
    # position alone (to the bit where the CPU computes every row of a pass alike, else to rounding):
    # the ground truth is asking for each position by itself.
    states = positions(30, seed=1)
    obs, mask = encode(states)
    c = client(server_of("selfplay.max_batch=32"))
    alone = [c.infer(obs[i : i + 1], mask[i : i + 1]) for i in range(30)]
    exact = rows_computed_alike()
    for order in (np.arange(30), np.random.default_rng(5).permutation(30)):
        p, v = c.infer(obs[order], mask[order])
        for row, i in enumerate(order):
            assert np.allclose(p[row], alone[i][0], rtol=1e-5, atol=1e-7) and np.allclose(
                v[row], alone[i][1], rtol=1e-5
            )
            if exact:
                assert p[row].tobytes() == alone[i][0].tobytes() and v[row].tobytes() == alone[i][1].tobytes()


def test_new_weights_take_effect_at_load(server_of, one_torch_thread):
    obs, mask = encode(positions(5))
    server = server_of()
    c = client(server)
    before = c.infer(obs, mask)[1]
    other = state_dict_numpy(make_net(TTT, config().net, seed=1))
    server.load(other)
    after = c.infer(obs, mask)[1]
    fresh = LocalServer(model_args(TTT, config(), "cpu"), 2.0)
    try:
        fresh.load(other)
        assert after.tobytes() == client(fresh).infer(obs, mask)[1].tobytes()
    finally:
        fresh.close()
    assert not np.array_equal(before, after)


# --- batching across workers and the wait --------------------------------------------------------


def test_requests_of_several_workers_share_one_forward_pass(server_of, one_torch_thread):
    # max_batch = the three requests' rows: the pass runs when the third arrives (max_wait 60 s is a guard).
    obs, mask = encode(positions(12))
    server = server_of("selfplay.max_batch=12", "selfplay.max_wait_ms=60000")
    clients = [client(server) for _ in range(3)]
    answers = [None] * 3

    def ask(k):
        answers[k] = clients[k].infer(obs[4 * k : 4 * k + 4], mask[4 * k : 4 * k + 4])

    threads = [threading.Thread(target=ask, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    stats = server.stats()
    assert (stats.requests, stats.passes, stats.positions, stats.padded) == (3, 1, 12, 0)
    together = clients[0].infer(obs, mask)  # the same 12 rows in one request: the same pass
    for k in range(3):
        assert answers[k][0].tobytes() == together[0][4 * k : 4 * k + 4].tobytes()


def test_a_lone_request_waits_max_wait_then_runs_alone(server_of, one_torch_thread):
    obs, mask = encode(positions(3))
    server = server_of("selfplay.max_batch=256", "selfplay.max_wait_ms=300")
    c = client(server)
    t0 = time.perf_counter()
    c.infer(obs, mask)
    assert time.perf_counter() - t0 >= 0.3  # nothing else came, so it waited the whole max_wait
    stats = server.stats()
    assert (stats.requests, stats.passes) == (1, 1)
    eager = server_of("selfplay.max_batch=256", "selfplay.max_wait_ms=0")
    c = client(eager)
    for _ in range(3):
        c.infer(obs, mask)
    assert eager.stats().passes == 3  # max_wait 0: one pass per request, nobody waits for company


# --- faults and shutdown ---------------------------------------------------------------------------


def test_a_dead_server_is_a_one_line_error_in_its_clients(server_of):
    server = server_of()
    c = client(server)
    obs, mask = encode(positions(2))
    c.infer(obs, mask)
    os.kill(server.process.pid, signal.SIGKILL)
    server.process.join(30)
    with pytest.raises(RuntimeError) as err:
        c.infer(obs, mask)
    message = str(err.value)
    assert "\n" not in message and message.startswith("the self-play inference server stopped (")
    assert message.endswith(SERVER_LOST.split("}")[-1])
    with pytest.raises(RuntimeError, match="cannot connect"):
        client(server)


def test_a_client_that_dies_drops_only_its_own_connection(server_of):
    server = server_of()
    obs, mask = encode(positions(2))
    gone = client(server)
    gone.conn.send(("infer", obs, mask))
    gone.close()  # like a worker killed while its request waits
    assert client(server).infer(obs, mask)[0].shape == (2, TTT.num_actions)


def kill_server_when_it_serves(server: LocalServer, killed: list) -> None:
    watcher = client(server)
    deadline = time.monotonic() + 120  # a guard against a hung test, not a speed target
    while watcher.request(("stats",)).requests == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(server.process.pid, signal.SIGKILL)
    killed.append(True)


@pytest.mark.parametrize("workers", [1, 2])
def test_selfplay_stops_with_one_line_when_the_server_dies_mid_iteration(workers, weights):
    cfg = config('selfplay.inference="server"', "selfplay.games=400", "selfplay.parallel_games=4", "mcts.sims=30")
    pool = SelfPlayPool(workers)
    killed: list = []
    try:
        pool.play(TTT, config('selfplay.inference="server"', "selfplay.games=1"), weights, seeds=[1])  # start it
        threading.Thread(target=kill_server_when_it_serves, args=(pool.server, killed), daemon=True).start()
        with pytest.raises(RuntimeError) as err:
            pool.play(TTT, cfg, weights, seeds=list(range(100)))
    finally:
        pool.close()
    assert killed
    message = str(err.value)
    assert "\n" not in message and message.startswith("the self-play inference server stopped")


def test_close_stops_the_server_and_leaves_no_process(weights):
    cfg = config('selfplay.inference="server"', "selfplay.games=4", "selfplay.parallel_games=2")
    before = set(multiprocessing.active_children())
    pool = SelfPlayPool(2)
    pool.play(TTT, cfg, weights, seeds=[1, 2])
    server = pool.server
    assert server.process.is_alive() and os.path.exists(server.spec.address)
    started = set(multiprocessing.active_children()) - before
    assert server.process in started and len(started) == 3  # the server and two workers
    pool.close()
    assert not server.process.is_alive() and server.process.exitcode == 0  # asked to stop, not killed
    assert not os.path.exists(server.folder)
    assert not any(p.is_alive() for p in started)
    assert set(multiprocessing.active_children()) - before == set()


# --- self-play through the server --------------------------------------------------------------------


def test_server_selfplay_samples_are_the_same_with_one_or_two_workers(weights, one_torch_thread):
    # fixed_batch: the workers' requests meet in the server in whatever order they arrive, and the
    # samples still match byte for byte.
    cfg = config('selfplay.inference="server"', "selfplay.games=6", "selfplay.parallel_games=2")
    results = {}
    for workers in (1, 2):
        pool = SelfPlayPool(workers)
        try:
            results[workers] = pool.play(TTT, cfg, weights, seeds=[11, 12, 13])
        finally:
            pool.close()
    (a, sa), (b, sb) = results[1], results[2]
    assert sa.games == sb.games == 6 and sa.decisions == sb.decisions
    for field in ("obs", "policy", "value", "legal"):
        assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), field
    assert sb.server is not None and sb.server.requests >= sb.server.passes >= 1
    row = sb.summary()
    assert row["server_requests"] == sb.server.requests and 0 < row["server_fill"] <= 1


def test_the_server_gets_the_weights_once_per_iteration_and_the_workers_never(weights, monkeypatch):
    loads, payloads = [], []
    real_load = LocalServer.load
    monkeypatch.setattr(LocalServer, "load", lambda self, w: (loads.append(w), real_load(self, w)))
    real_chunk = selfplay_module.play_chunk
    monkeypatch.setattr(selfplay_module, "play_chunk", lambda t, p: (payloads.append(p), real_chunk(t, p))[1])
    cfg = config('selfplay.inference="server"', "selfplay.games=6", "selfplay.parallel_games=2")  # 3 chunks
    pool = SelfPlayPool(1)
    try:
        for _ in range(2):  # two iterations
            pool.play(TTT, cfg, weights, seeds=[1, 2, 3])
    finally:
        pool.close()
    assert len(loads) == 2 and all(w is weights for w in loads)
    assert len(payloads) == 6 and all(p == payloads[0] for p in payloads)
    assert not any(isinstance(p, dict) for p in payloads)  # chunks carry the server's address, not weights


def test_auto_inference_is_local_on_the_cpu_and_the_server_elsewhere():
    cfg = AlphaZeroConfig()
    assert cfg.selfplay.inference == "auto"
    assert not cfg.uses_server("cpu") and cfg.uses_server("cuda") and cfg.uses_server("mps")
    assert config('selfplay.inference="server"').uses_server("cpu")
    assert not config('selfplay.inference="local"').uses_server("cuda")
    with pytest.raises(ValueError, match="selfplay.inference must be one of auto, local, server, got 'gpu'"):
        config('selfplay.inference="gpu"')
    with pytest.raises(ValueError, match="selfplay.max_batch must be >= 1"):
        config("selfplay.max_batch=0")


def test_a_device_this_machine_lacks_falls_back_to_the_cpu(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("cuda") == "cpu" and resolve_device("cpu") == "cpu"
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert resolve_device("cuda") == "cuda"
    assert config().device == "cpu" and load_config(None, ['device="mps"']).device == "mps"
