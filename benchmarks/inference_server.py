"""AlphaZero self-play with the inference server next to in-process inference (docs/RESULTS.md, "GPU self-play inference").

    .venv/bin/python benchmarks/inference_server.py --part latency
    .venv/bin/python benchmarks/inference_server.py --part selfplay --repeats 2

latency: one client, one request at a time (max_wait 0, no padding): the round trip through the
server process next to the same forward pass in this process; the difference is the cost of a
request (pickling both ways, two socket hops, the server's loop, and waking a process that then
computes: on a loaded machine the scheduler makes that wait). An empty request (the server's
counters) gives the messaging alone. selfplay: `SelfPlayPool.play` of
one iteration (pools and server warm: one warm-up call first), decisions/s of the wall clock, the
workers' share of time waiting for inference, and the server's batches. On a CPU-only machine the
server runs on the CPU too (`selfplay.inference = "server"`, device cpu): the same code path as cuda.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

import numpy as np
import torch

import games
from training.alphazero.config import load_config
from training.alphazero.inference import LocalServer, ServerClient, model_args
from training.alphazero.net import encode, forward, make_net, state_dict_numpy
from training.alphazero.selfplay import SelfPlayPool
from training.threads import torch_threads


def positions(game: games.Game, n: int, seed: int = 0) -> list:
    """`n` non-terminal positions of random play."""
    rng, out = random.Random(seed), []
    while len(out) < n:
        s = game.initial_state()
        for _ in range(rng.randrange(0, 30)):
            if s.is_terminal():
                break
            s = s.apply(rng.choice(s.legal_actions()))
        if not s.is_terminal():
            out.append(s)
    return out


def latency(config: str, sizes: list[int], repeats: int) -> None:
    cfg = load_config(config, ["selfplay.fixed_batch=false", "selfplay.max_wait_ms=0", "selfplay.max_batch=100000"])
    game = games.make(cfg.game)
    net = make_net(game, cfg.net, seed=0).eval()
    server = LocalServer(model_args(game, cfg, "cpu"), 0.0)
    try:
        server.load(state_dict_numpy(net))
        client = ServerClient(server.spec.address, server.spec.authkey)
        print(f"latency: {config} (net {cfg.net.channels}x{cfg.net.blocks}), {repeats} requests each, medians")
        empty = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            client.request(("stats",))  # no computing on the far side: the messaging alone
            empty.append(time.perf_counter() - t0)
        print(f"  an empty request (the counters): {1e3 * statistics.median(empty):.3f} ms round trip")
        for n in sizes:
            obs, mask = encode(positions(game, n))
            direct, trip = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                forward(net, torch.device("cpu"), obs, mask)
                t1 = time.perf_counter()
                client.infer(obs, mask)
                trip.append(time.perf_counter() - t1)
                direct.append(t1 - t0)
            d, t = statistics.median(direct), statistics.median(trip)
            print(
                f"  {n:4} positions: in-process forward {1e3 * d:7.3f} ms, through the server {1e3 * t:7.3f} ms, "
                f"overhead {1e3 * (t - d):6.3f} ms per request ({1e6 * (t - d) / n:6.1f} us per position)"
            )
    finally:
        server.close()


def selfplay(config: str, sets: list[str], ways: list[tuple[str, int, list[str]]], repeats: int) -> None:
    print(f"self-play: {config} {' '.join(sets)}; medians of {repeats} (after a warm-up call)")
    for name, workers, extra in ways:
        cfg = load_config(config, [*sets, *extra])
        game = games.make(cfg.game)
        weights = state_dict_numpy(make_net(game, cfg.net, seed=0))
        n_chunks = -(-cfg.selfplay.games // cfg.selfplay.parallel_games)
        pool = SelfPlayPool(workers)
        rates, rows = [], []
        try:
            for r in range(repeats + 1):
                t0 = time.perf_counter()
                _, stats = pool.play(game, cfg, weights, seeds=[1000 * r + i for i in range(n_chunks)])
                wall = time.perf_counter() - t0
                if r:
                    rates.append(stats.decisions / wall)
                    rows.append(stats.summary())
        finally:
            pool.close()
        med = {k: statistics.median(row[k] for row in rows) for k in rows[0] if isinstance(rows[0][k], int | float)}
        text = (
            f"  {name:34} {statistics.median(rates):7.1f} decisions/s (runs {', '.join(f'{x:.1f}' for x in rates)}); "
            f"workers wait for inference {100 * med['share_inference']:4.1f} % of their time"
        )
        if "server_passes" in med:
            text += (
                f"; server: {med['server_mean_batch']:.1f} positions/pass, fill {100 * med['server_fill']:.0f} %, "
                f"busy {100 * med['server_busy']:.0f} %, {med['server_requests'] / max(med['server_passes'], 1):.2f} requests/pass"
            )
        print(text, flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--part", choices=("latency", "selfplay", "all"), default="all")
    p.add_argument("--config", default="configs/alphazero-checkers.toml")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--ways", default="", help="self-play: comma list of the ways' indices (default: all six)")
    p.add_argument("--sizes", default="1,16,32,64,256", help="latency: positions per request")
    p.add_argument("--requests", type=int, default=200, help="latency: requests per size")
    p.add_argument(
        "--set",
        action="append",
        default=None,
        help="self-play overrides (default: 32 games of at most 40 decisions, 16 per worker chunk)",
    )
    args = p.parse_args()
    torch_threads(1)
    np.set_printoptions(precision=3)
    if args.part in ("latency", "all"):
        latency(args.config, [int(x) for x in args.sizes.split(",")], repeats=args.requests)
    if args.part in ("selfplay", "all"):
        sets = args.set or ["selfplay.games=32", "selfplay.parallel_games=16", "selfplay.max_decisions=40"]
        w = args.workers
        server = 'selfplay.inference="server"'
        ways = [
            (f"local inference, {w} workers", w, ['selfplay.inference="local"']),
            ("local inference, 1 worker", 1, ['selfplay.inference="local"']),
            (f"server, {w} workers, max_batch 32, fixed", w, [server, "selfplay.max_batch=32"]),
            (f"server, {w} workers, max_batch 32, unpadded", w, [server, "selfplay.max_batch=32", "selfplay.fixed_batch=false"]),
            (f"server, {w} workers, max_batch 256, fixed", w, [server, "selfplay.max_batch=256"]),
            ("server, 1 worker, max_batch 16, unpadded", 1, [server, "selfplay.max_batch=16", "selfplay.fixed_batch=false"]),
        ]  # fmt: skip
        chosen = [ways[int(i)] for i in args.ways.split(",")] if args.ways else ways
        selfplay(args.config, sets, chosen, args.repeats)


if __name__ == "__main__":
    main()
