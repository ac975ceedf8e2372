"""MCTS throughput: UCT simulations/s with random rollouts, and tree overhead per simulation.

`selfplay bench mcts --game tictactoe --sims 1000 --repeats 5`. Every search (after one untimed
warm-up) starts from the game's initial state (after a seeded opening roll where the game opens with chance) with a fresh tree.
- uct: `MCTSConfig(selection="uct", c_uct=1.4)` with `RolloutEvaluator(rollouts)`, one search at a time;
  simulations per second of CPU time (the process's own, unaffected by other load on a shared machine)
  and per second of wall-clock time.
- overhead: PUCT with `UniformEvaluator` (uniform priors, value 0), so the time is the tree's own
  work (selection, expansion with priors, backup) plus building the uniform priors; single search and
  `search_batch` over `--batch` trees, reported as CPU µs per simulation (per tree).
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

import games
from games.base import sample_outcome
from games.spec import GameSpec
from mcts import MCTSConfig, RolloutEvaluator, UniformEvaluator, search, search_batch
from selfplay.commands.gamearg import GAME_METAVAR, game_help, game_type


def start_state(game: games.Game, seed: int) -> games.State:
    """The initial state, with a leading chance node resolved by a seeded draw."""
    state = game.initial_state()
    rng = random.Random(seed)
    while state.is_chance():
        state = state.apply(sample_outcome(state, rng))
    return state


def uct_rate(game: games.Game, sims: int, rollouts: int, repeats: int, seed: int) -> list[tuple[float, float]]:
    """(wall-clock, CPU-time) simulations/s of `repeats` UCT searches of `sims` simulations with random rollouts."""
    config = MCTSConfig(num_simulations=sims, selection="uct", c_uct=1.4)
    search(start_state(game, seed), RolloutEvaluator(rollouts, seed=seed), config, seed=seed)  # warm-up, untimed
    rates = []
    for r in range(repeats):
        state = start_state(game, seed + r)
        evaluator = RolloutEvaluator(rollouts, seed=seed + r)
        t0, c0 = time.perf_counter(), time.process_time()
        result = search(state, evaluator, config, seed=seed + r)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rates.append((result.simulations / wall, result.simulations / max(cpu, 1e-9)))
    return rates


def overhead_us(game: games.Game, sims: int, batch: int, repeats: int, seed: int) -> list[float]:
    """CPU µs per simulation of PUCT with UniformEvaluator: one search (batch 0) or search_batch over `batch` trees."""
    config = MCTSConfig(num_simulations=sims, selection="puct")
    evaluator = UniformEvaluator()
    out = []
    for r in range(repeats):
        if batch == 0:
            state = start_state(game, seed + r)
            t0 = time.process_time()
            search(state, evaluator, config, seed=seed + r)
            out.append((time.process_time() - t0) / sims * 1e6)
        else:
            states = [start_state(game, seed + r * batch + i) for i in range(batch)]
            t0 = time.process_time()
            search_batch(states, evaluator, config, seeds=[seed + r * batch + i for i in range(batch)])
            out.append((time.process_time() - t0) / (sims * batch) * 1e6)
    return out


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench mcts`."""
    p = sub.add_parser("mcts", help="MCTS simulations/s (UCT, random rollouts) and tree overhead per simulation")
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The benchmark's flags."""
    p.add_argument("--game", type=game_type, action="append", metavar=GAME_METAVAR,
                   help=game_help("game (repeatable; default tictactoe)"))  # fmt: skip
    p.add_argument("--sims", type=int, default=1000, help="simulations per search (default 1000)")
    p.add_argument("--rollouts", type=int, default=1, help="random rollouts per leaf for UCT (default 1)")
    p.add_argument("--repeats", type=int, default=5, help="timed searches; the median is reported (default 5)")
    p.add_argument(
        "--batch", type=int, nargs="*", default=[64, 256], help="batch sizes for the overhead rows (default 64 256)"
    )
    p.add_argument("--overhead-sims", type=int, default=200, help="simulations per tree in the overhead rows")
    p.add_argument("--no-overhead", action="store_true", help="only the UCT rollout rate")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def run(args: argparse.Namespace) -> int:
    """Print the table."""
    if args.sims < 1 or args.repeats < 1 or args.rollouts < 1:
        raise ValueError("--sims, --repeats and --rollouts must be >= 1")
    print(f"MCTS, median of {args.repeats} searches, one core")
    for spec in args.game or [GameSpec("tictactoe")]:
        game = spec.make()
        rates = uct_rate(game, args.sims, args.rollouts, args.repeats, args.seed)
        wall = [w for w, _ in rates]
        cpu = [c for _, c in rates]
        print(
            f"{spec:<12} uct  sims={args.sims} rollouts={args.rollouts}: {statistics.median(cpu):>10,.0f} sims/CPU-s"
            f" {statistics.median(wall):>10,.0f} sims/wall-s   (wall min {min(wall):,.0f}, max {max(wall):,.0f})"
        )
        if args.no_overhead:
            continue
        for batch in [0, *args.batch]:
            us = overhead_us(game, args.overhead_sims, batch, args.repeats, args.seed)
            label = "single" if batch == 0 else f"batch {batch}"
            print(
                f"{spec:<12} puct UniformEvaluator sims={args.overhead_sims} {label:<10}: "
                f"{statistics.median(us):>8.1f} CPU-µs/sim"
            )
    return 0
