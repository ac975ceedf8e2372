"""Batched-engine throughput: `selfplay bench engines --batched` (and `--mcts` for UCT with batched rollouts).

Random play: `games.batched.make(name, n, auto_reset=True)`, then `step(random_actions())` in a
loop for about `--seconds`; every step is n decisions (finished games restart at once), games/s
counts the games that ended. An untimed warm-up first plays until n games have ended, so the
rows are spread over every stage of a game (they all start together). `--mask` picks the actions from `legal_action_mask()` instead (a
uniform draw over the [N, A] mask, the cost an agent reading the mask pays). Rates are per
second of wall-clock time on one core, like `bench engines`; medians of `--repeats` runs.

UCT (`--mcts`): `mcts.search_batch` over `--trees` fresh trees from the initial state with
`leaves_per_round` leaves each, so each evaluator call gets trees x leaves leaves, with
`mcts.batched_rollouts.BatchedRolloutEvaluator`; next to it the one-tree UCT search with the
scalar `RolloutEvaluator` (what `selfplay bench mcts` times). Simulations per CPU-second.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

import numpy as np

import games
import games.batched as gb
from games.base import sample_outcome
from mcts import MCTSConfig, RolloutEvaluator, search, search_batch
from mcts.batched_rollouts import BatchedRolloutEvaluator


def random_play_rate(name: str, n: int, seconds: float, seed: int, mask: bool = False) -> tuple[float, float]:
    """(games/s, decisions/s) of uniformly random play in n positions at once for about `seconds`."""
    env = gb.make(name, n, seed=seed, auto_reset=True)
    rng = np.random.default_rng(seed)

    def actions() -> np.ndarray:
        if not mask:
            return env.random_actions()
        m = env.legal_action_mask()  # [N, A]
        return np.argmax(np.where(m, rng.random(m.shape, dtype=np.float32), np.float32(-1)), axis=1)

    # Warm-up until as many games have ended as there are rows, so that the rows are spread over
    # all stages of a game (all n games start together; counting games from there would undercount).
    ended, t_warm = 0, time.perf_counter()
    while ended < n and time.perf_counter() - t_warm < max(10.0, 3 * seconds):
        ended += int(env.step(actions())[1].sum())
    n_games = n_steps = 0
    t0 = time.perf_counter()
    deadline = t0 + seconds
    while True:
        _, terminated = env.step(actions())
        n_steps += 1
        n_games += int(terminated.sum())
        now = time.perf_counter()
        if now >= deadline:
            return n_games / (now - t0), n_steps * n / (now - t0)


def run_batched(names: list[str], sizes: list[int], seconds: float, repeats: int, seed: int, mask: bool) -> list[dict]:
    """Median games/s and decisions/s over `repeats` runs per game and batch size, with memory per position."""
    rows = []
    for name in names:
        for n in sizes:
            rates = [random_play_rate(name, n, seconds, seed + r, mask) for r in range(repeats)]
            rows.append(
                {
                    "game": name,
                    "n": n,
                    "games_per_s": statistics.median(r[0] for r in rates),
                    "decisions_per_s": statistics.median(r[1] for r in rates),
                    "bytes_per_position": gb.make(name, n, seed=seed).bytes_per_position,
                }
            )
    return rows


def _start(game: games.Game, seed: int) -> games.State:
    state = game.initial_state()
    rng = random.Random(seed)
    while state.is_chance():
        state = state.apply(sample_outcome(state, rng))
    return state


def uct_rates(name: str, sims: int, trees: int, leaves: int, repeats: int, seed: int) -> dict[str, float]:
    """Median sims per CPU-second: one-tree UCT with scalar rollouts, and search_batch with batched rollouts."""
    game = games.make(name)
    one = MCTSConfig(num_simulations=sims, selection="uct", c_uct=1.4)
    many = MCTSConfig(num_simulations=sims, selection="uct", c_uct=1.4, leaves_per_round=leaves)
    scalar, batched = [], []
    for r in [-1, *range(repeats)]:  # r = -1: an untimed warm-up
        s = seed + r + 1
        c0 = time.process_time()
        result = search(_start(game, s), RolloutEvaluator(seed=s), one, seed=s)
        c1 = time.process_time()
        results = search_batch(
            [_start(game, s)] * trees, BatchedRolloutEvaluator(seed=s), many, seeds=[s * 1000 + i for i in range(trees)]
        )
        c2 = time.process_time()
        if r >= 0:
            scalar.append(result.simulations / max(c1 - c0, 1e-9))
            batched.append(sum(x.simulations for x in results) / max(c2 - c1, 1e-9))
    return {"scalar": statistics.median(scalar), "batched": statistics.median(batched)}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of the batched benchmark (added to `bench engines`)."""
    p.add_argument("--batched", action="store_true", help="time the batched engines (games.batched) instead")
    p.add_argument("--n", type=int, nargs="+", default=[1, 64, 1024, 4096], help="--batched: batch sizes")
    p.add_argument("--mask", action="store_true", help="--batched: pick actions from legal_action_mask()")
    p.add_argument("--mcts", action="store_true", help="--batched: UCT sims/s with batched rollouts instead")
    p.add_argument("--sims", type=int, default=1000, help="--mcts: simulations per tree (default 1000)")
    p.add_argument("--trees", type=int, default=256, help="--mcts: trees searched together (default 256)")
    p.add_argument("--leaves", type=int, default=4, help="--mcts: leaves per tree per round (default 4)")


def run(args: argparse.Namespace) -> int:
    """Print the batched table (or the UCT rates with --mcts)."""
    names = args.game or gb.names()
    if args.seconds <= 0 or args.repeats < 1 or min(args.n) < 1:
        raise ValueError("--seconds must be > 0, --repeats >= 1 and every --n >= 1")
    if args.mcts:
        if min(args.sims, args.trees, args.leaves) < 1:
            raise ValueError("--sims, --trees and --leaves must be >= 1")
        print(
            f"UCT (c=1.4, 1 rollout per leaf), sims/CPU-s, median of {args.repeats}: one tree with scalar rollouts;"
            f" {args.trees} trees x {args.leaves} leaves per round with batched rollouts"
        )
        for name in names:
            r = uct_rates(name, args.sims, args.trees, args.leaves, args.repeats, args.seed)
            print(f"{name:<12} scalar {r['scalar']:>10,.0f}   batched {r['batched']:>10,.0f}")
        return 0
    rows = run_batched(names, args.n, args.seconds, args.repeats, args.seed, args.mask)
    how = "legal_action_mask()" if args.mask else "random_actions()"
    print(
        f"{'game':<12} {'n':>5} {'games/s':>12} {'decisions/s':>14} {'bytes/pos':>10}"
        f"   (batched, auto-reset, actions by {how}; median of {args.repeats} x {args.seconds:g} s, one core)"
    )
    for r in rows:
        print(
            f"{r['game']:<12} {r['n']:>5} {r['games_per_s']:>12,.0f} {r['decisions_per_s']:>14,.0f}"
            f" {r['bytes_per_position']:>10,.0f}"
        )
    for name in names:
        best = max((r for r in rows if r["game"] == name), key=lambda r: r["decisions_per_s"])
        print(
            f"best n for {name}: {best['n']} ({best['decisions_per_s']:,.0f} decisions/s, {best['games_per_s']:,.0f} games/s)"
        )
    return 0
