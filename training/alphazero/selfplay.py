"""Self-play: each worker plays G games at once with `mcts.search_batch`, one network call per round.

`play_games(...)` plays a chunk of games and returns its training samples: (observation from
the mover's view, MCTS policy target [A], value target), augmented with `game.symmetries`.
`SelfPlayPool` hands chunks to W workers through `training.parallel` (local processes spawned
once, or Ray tasks) and puts the results back in chunk order, so the samples are the same
whatever W and the backend are. Every game draws from its own seeded generator.

Where the network runs (`selfplay.inference`): `local` — each worker holds a copy on the run's
device (the iteration's weights as numpy arrays go out once per iteration: `Backend.put`);
`server` — one inference server (training/alphazero/inference.py) holds it on the device, gets
the weights once per iteration and batches every worker's leaves; `auto` — the server when the
device is not the CPU (docs/distributed.md, "GPU settings", says why).
"""

from __future__ import annotations

import os
import random
import time
from collections.abc import Callable
from dataclasses import astuple, dataclass, field
from typing import Any

import numpy as np
import torch

import games
from games import State
from games.base import sample_outcome
from games.spec import GameSpec
from mcts import MCTSConfig, SearchQueue, Tree
from training.alphazero.config import AlphaZeroConfig
from training.alphazero.inference import ServerEvaluator, ServerStats, start_server
from training.alphazero.net import (
    CachedEvaluator,
    NetEvaluator,
    PolicyValueNet,
    load_numpy_state,
    make_net,
    resolve_device,
)
from training.parallel import make_backend
from training.threads import torch_threads


@dataclass
class Samples:
    """Training samples: obs [N, *shape], policy [N, A], value [N] (mover's view, in [-1, 1]), legal [N, A],
    outcome [N] (the game's final payoff to the mover, in points: the "levels" value head's target)."""

    obs: np.ndarray
    policy: np.ndarray
    value: np.ndarray
    legal: np.ndarray
    outcome: np.ndarray

    def __len__(self) -> int:
        return len(self.value)

    @classmethod
    def concat(cls, parts: list[Samples], obs_shape: tuple[int, ...], num_actions: int) -> Samples:
        """One Samples of all parts, in order (an empty one if there are none)."""
        if not parts:
            return cls(
                np.zeros((0, *obs_shape), np.float32),
                np.zeros((0, num_actions), np.float32),
                np.zeros(0, np.float32),
                np.zeros((0, num_actions), bool),
                np.zeros(0, np.float32),
            )
        # C order whatever the parts' layout: symmetry views stack into permuted strides, which pickle
        # (local workers) flattens and Ray's zero-copy buffers keep; torch's kernels round by layout.
        return cls(
            np.ascontiguousarray(np.concatenate([p.obs for p in parts])),
            np.ascontiguousarray(np.concatenate([p.policy for p in parts])),
            np.ascontiguousarray(np.concatenate([p.value for p in parts])),
            np.ascontiguousarray(np.concatenate([p.legal for p in parts])),
            np.ascontiguousarray(np.concatenate([p.outcome for p in parts])),
        )

    def take(self, idx: np.ndarray | slice) -> Samples:
        """The samples at `idx`."""
        return Samples(self.obs[idx], self.policy[idx], self.value[idx], self.legal[idx], self.outcome[idx])


@dataclass
class Stats:
    """Counts and timings of a chunk of self-play (summed over chunks)."""

    games: int = 0
    decisions: int = 0  # every decision played (searched, fast or forced)
    searched: int = 0  # decisions with a full search (the ones that became samples)
    samples: int = 0  # after augmentation
    wins: list[int] = field(default_factory=lambda: [0, 0])  # games won by player 0 / player 1
    draws: int = 0
    adjudicated: int = 0  # games stopped at max_decisions (scored as draws)
    resigned: int = 0
    resign_checks: int = 0  # no-resign games in which some player would have resigned
    false_resigns: int = 0  # ... and that player did not lose
    seconds: float = 0.0
    net_seconds: float = 0.0
    encode_seconds: float = 0.0
    evaluations: int = 0
    net_calls: int = 0  # network calls (the positions of one call are one batch)
    game_length_sum: int = 0
    server: ServerStats | None = None  # the inference server's counters (set once per iteration, not summed)

    def add(self, other: Stats) -> None:
        """Accumulate another chunk's stats."""
        for name in self.__dataclass_fields__:
            if name == "server":
                continue
            a, b = getattr(self, name), getattr(other, name)
            setattr(self, name, [x + y for x, y in zip(a, b, strict=True)] if isinstance(a, list) else a + b)

    def summary(self) -> dict[str, float]:
        """Metrics for metrics.jsonl."""
        tree = max(self.seconds - self.net_seconds - self.encode_seconds, 0.0)
        total = self.seconds or 1.0
        summary = {
            "games": self.games,
            "decisions": self.decisions,
            "samples": self.samples,
            "p0_win": self.wins[0] / max(self.games, 1),
            "p1_win": self.wins[1] / max(self.games, 1),
            "draw": self.draws / max(self.games, 1),
            "adjudicated": self.adjudicated,
            "resigned": self.resigned,
            "resign_checks": self.resign_checks,
            "false_resign_rate": self.false_resigns / self.resign_checks if self.resign_checks else 0.0,
            "mean_length": self.game_length_sum / max(self.games, 1),
            "worker_seconds": self.seconds,
            "decisions_per_worker_s": self.decisions / total,
            "share_inference": self.net_seconds / total,
            "share_encode": self.encode_seconds / total,
            "share_tree_engine": tree / total,
            "evaluations": self.evaluations,
            "mean_batch": self.evaluations / max(self.net_calls, 1),
        }
        if self.server is not None:
            summary.update(self.server.as_dict())
        return summary


@dataclass
class Slot:
    """One game in progress."""

    state: State
    rng: random.Random
    may_resign: bool
    tree: Tree | None = None
    decisions: int = 0
    history: list[tuple[np.ndarray, np.ndarray, np.ndarray, int, float, int]] = field(
        default_factory=list
    )  # obs, pi, legal, player, v, index in `trail`
    trail: list[tuple[int, float]] = field(default_factory=list)  # (mover, root value) of every searched decision
    would_resign: list[bool] = field(default_factory=lambda: [False, False])
    full: bool = True  # whether the running search is a full one (its result becomes a sample)


def search_config(cfg: AlphaZeroConfig, sims: int, noise: bool = True) -> MCTSConfig:
    """The PUCT config of self-play (or of play, with noise=False)."""
    m = cfg.mcts
    gumbel = m.root_selection == "gumbel"
    return MCTSConfig(
        num_simulations=sims,
        selection="puct",
        c_puct=m.c_puct,
        dirichlet_alpha=m.dirichlet_alpha,
        dirichlet_epsilon=m.dirichlet_epsilon if noise and not gumbel else 0.0,
        leaves_per_round=m.leaves_per_round,
        root_selection=m.root_selection,
        gumbel_k=m.gumbel_k,
        gumbel_noise=noise,
        forced_playouts=m.forced_playouts if noise else 0.0,
        **fpu_options(m.__dict__),
    )


def fpu_options(mcts: dict) -> dict[str, object]:
    """MCTSConfig's first-play-urgency fields from a run's [mcts] table (a run before fpu was a field: absolute)."""
    if mcts.get("fpu", "absolute") == "parent":
        return {"fpu": "parent", "fpu_reduction": float(mcts.get("fpu_reduction", 0.2))}
    return {"fpu": "absolute", "fpu_value": 0.0}


def augment(
    game: games.Game, obs: np.ndarray, policy: np.ndarray, legal: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(observation, policy [A], legal [A]) under every symmetry of the game; identity first."""
    pairs = game.symmetries(obs, policy)
    masks = game.symmetries(obs, legal.astype(np.float32))
    return [(o, p, m > 0.5) for (o, p), (_, m) in zip(pairs, masks, strict=True)]


def lambda_returns(
    trail: list[tuple[int, float]], returns: tuple[float, ...], max_payoff: float, lam: float
) -> list[float]:
    """The λ-return of each decision of `trail` ((mover, root value), in play order), in its mover's view, in [-1, 1].

    G_last = outcome; G_t = (1 - λ) v_{t+1} + λ G_{t+1}, each term turned to the mover at t (negated when the
    next decision is the other player's: two-player zero-sum). λ = 1 gives every decision the outcome.
    """
    out = [0.0] * len(trail)
    following = None  # (mover, value, return) of the next decision
    for t in range(len(trail) - 1, -1, -1):
        player, _ = trail[t]
        if following is None:
            g = returns[player] / max_payoff
        else:
            sign = 1.0 if following[0] == player else -1.0
            g = sign * ((1.0 - lam) * following[1] + lam * following[2])
        out[t] = g
        following = (player, trail[t][1], g)
    return out


def play_games(
    game: games.Game,
    net: PolicyValueNet | CachedEvaluator,
    cfg: AlphaZeroConfig,
    n_games: int,
    seed: int,
    on_game: Callable[[], None] | None = None,
) -> tuple[Samples, Stats]:
    """Play `n_games` (G = cfg.selfplay.parallel_games at once) and return their samples and stats.

    `net` is a network (evaluated here, on the device its weights are on) or a fresh evaluator
    (an inference server's `ServerEvaluator`).
    """
    sp, m = cfg.selfplay, cfg.mcts
    master = random.Random(seed)
    if isinstance(net, CachedEvaluator):
        evaluator = net
    else:
        device = str(next(net.parameters()).device)
        evaluator = NetEvaluator(net, device, cache_size=sp.cache_size, precision=sp.precision)
    full = search_config(cfg, m.sims)
    fast = search_config(cfg, m.fast_sims, noise=False) if m.fast_sims > 0 else None
    stats = Stats()
    parts: list[Samples] = []
    started = 0
    t_start = time.perf_counter()

    book = game.opening_book() if sp.opening_starts > 0 else []

    def new_slot() -> Slot:
        rng = random.Random(master.getrandbits(63))
        slot = Slot(game.initial_state(), rng, may_resign=rng.random() >= sp.resign_disabled_fraction)
        if book and rng.random() < sp.opening_starts:  # a ballot opening: its moves are played, not learned
            for action in rng.choice(book):
                slot.state = slot.state.apply(action)
        return slot

    def finish(slot: Slot, returns: tuple[float, float], how: str) -> None:
        stats.games += 1
        stats.game_length_sum += slot.decisions
        if returns[0] > returns[1]:
            stats.wins[0] += 1
        elif returns[1] > returns[0]:
            stats.wins[1] += 1
        else:
            stats.draws += 1
        stats.adjudicated += how == "adjudicated"
        stats.resigned += how == "resigned"
        if not slot.may_resign and any(slot.would_resign):
            stats.resign_checks += 1
            stats.false_resigns += any(w and returns[p] >= returns[1 - p] for p, w in enumerate(slot.would_resign))
        obs_l, pol_l, val_l, leg_l, out_l = [], [], [], [], []
        mix = sp.value_target_mix
        g = lambda_returns(slot.trail, returns, game.max_payoff, sp.value_lambda)
        for obs, pi, legal, player, v, at in slot.history:
            target = (1.0 - mix) * g[at] + mix * v
            for o, p, lg in augment(game, obs, pi, legal) if sp.augment else [(obs, pi, legal)]:
                obs_l.append(o)
                pol_l.append(p)
                leg_l.append(lg)
                val_l.append(target)
                out_l.append(returns[player])
        if obs_l:
            f32 = np.float32
            parts.append(
                Samples(
                    np.stack(obs_l), np.stack(pol_l), np.asarray(val_l, f32), np.stack(leg_l), np.asarray(out_l, f32)
                )
            )
            stats.samples += len(obs_l)
        if on_game is not None:
            on_game()

    queue = SearchQueue(evaluator)
    slots: dict[int, Slot] = {}  # the games in progress, by the key of their search in the queue

    def next_search(key: int, slot: Slot) -> None:
        """Pass chance nodes (dice) and forced moves, then start the slot's next search, or end its game."""
        while not slot.state.is_terminal():
            if slot.state.is_chance():
                action = sample_outcome(slot.state, slot.rng)
            else:
                legal = slot.state.legal_actions()
                if len(legal) > 1:
                    break
                action = legal[0]
                slot.decisions += 1
                stats.decisions += 1
            slot.tree = slot.tree.advance(action) if slot.tree is not None else None
            slot.state = slot.state.apply(action)
        if slot.state.is_terminal():
            finish(slot, slot.state.returns(), "played")
        elif sp.max_decisions and slot.decisions >= sp.max_decisions:
            finish(slot, (0.0, 0.0), "adjudicated")
        else:
            # Playout-cap randomisation: a fast search (no sample) or a full one.
            slot.full = fast is None or slot.rng.random() < m.full_search_prob
            config = full if slot.full or fast is None else fast
            tree = slot.tree if m.reuse_tree else None
            queue.start(key, slot.state, config, seed=slot.rng.getrandbits(63), tree=tree)
            slots[key] = slot

    # A game's next search starts in the round its last one ended, so every network call holds a leaf
    # of every game in progress, whatever their simulation counts (full, fast) and game lengths.
    while started < n_games or slots:
        while len(slots) < sp.parallel_games and started < n_games:
            next_search(started, new_slot())
            started += 1
        if not queue:
            continue
        for key, result in queue.step():
            slot = slots.pop(key)
            player = slot.state.current_player
            value = result.value  # mover's view
            slot.trail.append((player, value))
            if slot.full:
                stats.searched += 1
                if result.improved is None and result.pruned is None:
                    visits = result.visit_counts()  # [A]
                    target = visits / visits.sum()
                else:
                    target = result.policy_target()  # [A]: Gumbel's improved policy, or the pruned visits
                legal = np.zeros(game.num_actions, dtype=bool)  # [A]
                legal[result.actions] = True
                slot.history.append((slot.state.observation(player), target, legal, player, value, len(slot.trail) - 1))
            if value < sp.resign_threshold:
                if slot.may_resign:
                    loss = (-1.0, 1.0) if player == 0 else (1.0, -1.0)  # a single game's loss
                    stats.decisions += 1
                    slot.decisions += 1
                    finish(slot, loss, "resigned")
                    continue
                slot.would_resign[player] = True
            temperature = 1.0 if slot.decisions < sp.temperature_moves else 0.0
            action = result.select_action(temperature, slot.rng)
            slot.tree = result.tree.advance(action) if m.reuse_tree else None
            slot.state = slot.state.apply(action)
            slot.decisions += 1
            stats.decisions += 1
            next_search(key, slot)
    stats.seconds = time.perf_counter() - t_start
    stats.net_seconds = evaluator.net_seconds
    stats.encode_seconds = evaluator.encode_seconds
    stats.evaluations = evaluator.evaluated
    stats.net_calls = evaluator.calls
    return Samples.concat(parts, game.observation_shape, game.num_actions), stats


# --- workers (local processes or Ray tasks, training/parallel.py) --------------------------

_worker_net: dict[tuple, PolicyValueNet] = {}


def play_chunk(task: tuple, shared: dict[str, np.ndarray] | Any) -> tuple[Samples, Stats]:
    """Worker entry: (chunk index, game spec, config dict, n_games, seed) and the iteration's weights -> samples.

    `shared` is the weights (a network in this worker, on the run's device when this machine has it)
    or an inference server's address (`connect()`: this worker's leaves go there).
    """
    _, game_name, cfg_dict, n_games, seed = task
    torch_threads(1)
    cfg = AlphaZeroConfig.from_dict(cfg_dict)
    game = GameSpec.parse(game_name).make()
    if hasattr(shared, "connect"):
        return play_games(game, ServerEvaluator(shared.connect(), cfg.selfplay.cache_size), cfg, n_games, seed)
    device = resolve_device(cfg.device)
    key = (game_name, *astuple(cfg.net), device)
    net = _worker_net.get(key)
    if net is None:
        net = _worker_net[key] = make_net(game, cfg.net).to(device)
    load_numpy_state(net, shared)
    return play_games(game, net, cfg, n_games, seed)


def chunk_sizes(n_games: int, chunk: int) -> list[int]:
    """Split n games into chunks of at most `chunk`."""
    return [min(chunk, n_games - i) for i in range(0, n_games, chunk)]


class SelfPlayPool:
    """This process (local, W = 1) or a backend's W workers (local processes, Ray tasks) playing chunks of games."""

    def __init__(self, workers: int, backend: str = "local", ray_address: str | None = None):
        self.backend: Any = None
        self.server: Any = None
        if backend == "local" and workers == 0:
            workers = os.cpu_count() or 1
        if backend == "local" and workers == 1:
            self.workers = 1
        else:
            self.backend = make_backend(backend, workers, ray_address)
            self.workers = self.backend.workers

    def play(
        self,
        game: games.Game,
        cfg: AlphaZeroConfig,
        weights: dict[str, np.ndarray],
        seeds: list[int],
        progress: Callable[[int], None] | None = None,
    ) -> tuple[Samples, Stats]:
        """cfg.selfplay.games games in chunks of parallel_games (one seed each), samples in chunk order.

        The weights travel once per call: to the inference server (`cfg.uses_server`; started on
        the first call, on the run's device), or to the workers (`Backend.put`: the Ray object
        store), not once per chunk.
        """
        sizes = chunk_sizes(cfg.selfplay.games, cfg.selfplay.parallel_games)
        if len(seeds) < len(sizes):
            raise ValueError(f"{len(sizes)} chunks need as many seeds, got {len(seeds)}")
        tasks = [(i, str(GameSpec.of(game)), cfg.to_dict(), n, seeds[i]) for i, n in enumerate(sizes)]
        out: dict[int, tuple[Samples, Stats]] = {}
        payload: Any = weights
        if cfg.uses_server(resolve_device(cfg.device)):
            if self.server is None:
                self.server = start_server(self.backend, game, cfg, resolve_device(cfg.device))
            self.server.load(weights)
            payload = self.server.spec
        if self.backend is None:
            threads = torch.get_num_threads()
            try:
                for t in tasks:
                    out[t[0]] = play_chunk(t, payload)
                    if progress:
                        progress(t[3])
            finally:
                torch_threads(threads)
        else:
            shared = self.backend.put(payload) if payload is weights else payload
            for i, r in self.backend.map(play_chunk, tasks, shared=(shared,)):
                out[i] = r
                if progress:
                    progress(sizes[i])
        parts = [out[i] for i in range(len(tasks))]  # chunk order, however they finished
        total = Stats()
        for _, s in parts:
            total.add(s)
        if self.server is not None and payload is not weights:
            total.server = self.server.stats()
        return Samples.concat([s for s, _ in parts], game.observation_shape, game.num_actions), total

    def close(self) -> None:
        """Stop the workers and the inference server."""
        if self.server is not None:
            self.server.close()
            self.server = None
        if self.backend is not None:
            self.backend.close()
            self.backend = None
