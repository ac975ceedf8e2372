"""Engine throughput: uniformly random play on one core, games/s and decisions/s per game."""

from __future__ import annotations

import argparse
import random
import statistics
import time

import games
from games.agent import Number
from games.base import sample_outcome
from games.spec import GameSpec
from selfplay.bench import batched
from selfplay.commands.gamearg import GAME_METAVAR, game_help, game_type


def random_play_rate(game: games.Game, seconds: float, seed: int) -> tuple[float, float]:
    """(games/s, decisions/s) of uniformly random play for about `seconds`."""
    rng = random.Random(seed)
    start = game.initial_state()
    n_games = n_decisions = 0
    t0 = time.perf_counter()
    deadline = t0 + seconds
    while True:
        state = start
        while not state.is_terminal():
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
            else:
                state = state.apply(rng.choice(state.legal_actions()))
                n_decisions += 1
        n_games += 1
        now = time.perf_counter()
        if now >= deadline:
            return n_games / (now - t0), n_decisions / (now - t0)


def run_engines(specs: list[GameSpec], seconds: float, repeats: int, seed: int) -> list[dict]:
    """Median games/s and decisions/s over `repeats` runs of `seconds` for each game."""
    rows = []
    for spec in specs:
        game = spec.make()
        rates = [random_play_rate(game, seconds, seed + r) for r in range(repeats)]
        rows.append(
            {
                "game": str(spec),
                "games_per_s": statistics.median(r[0] for r in rates),
                "decisions_per_s": statistics.median(r[1] for r in rates),
                "repeats": repeats,
                "seconds": seconds,
            }
        )
    return rows


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench engines`."""
    p = sub.add_parser("engines", help="random-play games/s and decisions/s per game (one core)")
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The benchmark's flags."""
    p.add_argument("--game", type=game_type, action="append", metavar=GAME_METAVAR,
                   help=game_help("game to time (repeatable; default all)"))  # fmt: skip
    p.add_argument("--seconds", type=Number(float).flag(), default=2.0, help="seconds per timed run (default 2)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per game; the median is reported (default 3)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    batched.add_arguments(p)  # --batched and its options (selfplay/bench/batched.py)


def run(args: argparse.Namespace) -> int:
    """Print the table."""
    if getattr(args, "batched", False):
        return batched.run(args)
    if args.seconds <= 0 or args.repeats < 1:
        raise ValueError("--seconds must be > 0 and --repeats >= 1")
    rows = run_engines(args.game or [GameSpec(name) for name in games.names()], args.seconds, args.repeats, args.seed)
    print(
        f"{'game':<12} {'games/s':>12} {'decisions/s':>14}   (median of {args.repeats} x {args.seconds:g} s, one core)"
    )
    for r in rows:
        print(f"{r['game']:<12} {r['games_per_s']:>12,.0f} {r['decisions_per_s']:>14,.0f}")
    return 0
