"""Parallel self-play with weight averaging.

Each round, every worker copies the current weights, plays its share of the round's games with
learning (its own traces and a seed fixed by the game count), and returns its weights; the new
weights are their mean (`sync_merge = "mean"`), or the start plus the sum of the copies' changes
("sum": each game's update counts in full, as it would for one learner, at the price of workers
learning from weights up to a round old). Seeds depend only on (cfg.seed, games_done, worker), so a resumed run
replays exactly whatever the generator state.
"""

from __future__ import annotations

import random
from dataclasses import asdict
from typing import Any

import numpy as np

import games
from games import Game
from training.parallel import Backend, make_backend
from training.td.config import TDConfig
from training.td.game import self_play_game
from training.td.learner import TDLambda
from training.td.network import TDNetwork, build_network, model_flat, set_model_flat
from training.threads import single_threaded

_WORKER: dict[str, Any] = {}


def worker_pool(game: Game, cfg: TDConfig) -> Backend:
    """The backend of cfg.workers workers (local processes or Ray tasks) for `parallel_round`."""
    return make_backend(cfg.backend, cfg.workers, cfg.ray_address or None)


def worker_setup(game: Game, cfg: TDConfig) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """What a worker builds its game and network from (sent with every round, built once per process)."""
    return game.name, dict(game.options), asdict(cfg)


def worker_init(game_name: str, options: dict[str, Any], cfg_dict: dict[str, Any]) -> None:
    """A worker process's setup: one thread, the game, a network of the run's shape and its traces."""

    single_threaded()
    game = games.make(game_name, **options)
    cfg = TDConfig.from_dict(cfg_dict)
    net, head = build_network(game, cfg)
    _WORKER.clear()
    _WORKER.update(game=game, cfg=cfg, net=net, head=head, td=TDLambda(net, head, cfg.lam, cfg.gamma))


def worker_games(job: tuple[int, list[float]], flat: np.ndarray, setup: tuple) -> tuple[np.ndarray, int]:
    """Play len(alphas) self-play games from weights `flat` with seed `seed`; (the new weights, turns played)."""
    seed, alphas = job
    if _WORKER.get("setup") != setup:
        worker_init(*setup)
        _WORKER["setup"] = setup
    w = _WORKER
    set_model_flat(w["net"], flat)
    rng = random.Random(seed)
    turns = sum(self_play_game(w["game"], w["net"], w["head"], w["td"], w["cfg"], rng, a) for a in alphas)
    return model_flat(w["net"]), turns


def parallel_round(
    pool: Backend, net: TDNetwork, cfg: TDConfig, games_done: int, stop: int, setup: tuple
) -> tuple[int, int]:
    """One round of up to workers × sync_games games (not past `stop`); averages the weights into `net`.

    The round's weights go out once (`Backend.put`); the workers' weights come back in worker order,
    so the mean (hence every bit of the new weights) does not depend on which finished first.
    """
    total = min(stop - games_done, cfg.workers * cfg.sync_games)
    shares = [total // cfg.workers + (1 if w < total % cfg.workers else 0) for w in range(cfg.workers)]
    jobs, start = [], games_done
    for w, n in enumerate(shares):
        if n:
            alphas = [cfg.alpha_at(g) for g in range(start, start + n)]
            jobs.append((cfg.seed * 1_000_003 + games_done * 64 + w, alphas))
            start += n
    start_flat = model_flat(net)  # [P]: the network's weights, then the race network's
    flat = pool.put(start_flat)
    results = [r for _, r in pool.map(worker_games, jobs, shared=(flat, setup), ordered=True)]
    copies = np.stack([flat for flat, _ in results])  # [workers, P]
    if cfg.sync_merge == "sum":
        set_model_flat(net, start_flat + (copies - start_flat).sum(axis=0))  # every copy's change, in full
    else:
        set_model_flat(net, copies.mean(axis=0))
    return total, sum(t for _, t in results)
