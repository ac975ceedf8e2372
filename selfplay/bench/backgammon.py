"""Backgammon benchmarks: afterstate enumeration speed, pubeval self-play speed, strength matches.

    selfplay bench backgammon                                  # speed (one core)
    selfplay bench backgammon --match pubeval random --games 1000
    selfplay bench backgammon --match gnubg:ply=0 pubeval --games 1000

Speed: `state.plays()` (every distinct afterstate of a roll) timed on turn starts met in seeded
random games, in microseconds per turn; and pubeval-vs-pubeval games/s through the arena's
`play_game`. Strength: `play_match` in colour-swapped pairs with shared dice; prints the first
agent's wins, win %, points per game (gammons 2, backgammons 3) and results by colour.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

import games
from games.agent import Number
from games.backgammon import BackgammonState
from games.base import sample_outcome
from selfplay.agents import make_agent
from selfplay.arena.match import play_game, play_match


def turn_starts(n: int, seed: int) -> list[BackgammonState]:
    """`n` decision states at the start of a turn (fresh roll), met in uniformly random games."""
    game = games.make("backgammon")
    rng = random.Random(seed)
    out: list[BackgammonState] = []
    while len(out) < n:
        state = game.initial_state()
        while not state.is_terminal() and len(out) < n:
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
                if not state.is_chance():
                    out.append(state)  # type: ignore[arg-type]
            else:
                state = state.apply(rng.choice(state.legal_actions()))
    return out


def enumeration_us(states: list[BackgammonState], seconds: float) -> tuple[float, float]:
    """(µs per `plays()` call, mean distinct plays per turn) cycling over `states` for about `seconds`."""
    calls = total = 0
    t0 = time.perf_counter()
    deadline = t0 + seconds
    while True:
        for s in states:
            total += len(s.plays())
        calls += len(states)
        now = time.perf_counter()
        if now >= deadline:
            return (now - t0) / calls * 1e6, total / calls


def pubeval_games_per_s(seconds: float, seed: int) -> float:
    """pubeval-vs-pubeval games per second through `play_game` for about `seconds`."""
    game = games.make("backgammon")
    agents = [make_agent("pubeval", game), make_agent("pubeval", game)]
    n = 0
    t0 = time.perf_counter()
    while True:
        play_game(game, agents, seed=seed + n)
        n += 1
        now = time.perf_counter()
        if now - t0 >= seconds:
            return n / (now - t0)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench backgammon`."""
    p = sub.add_parser("backgammon", help="backgammon: afterstate enumeration, pubeval speed, strength matches")
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The benchmark's flags."""
    p.add_argument("--seconds", type=Number(float).flag(), default=3.0, help="seconds per timed run (default 3)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs; the median is reported (default 3)")
    p.add_argument("--positions", type=int, default=2000, help="turn starts to time plays() on (default 2000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--match", nargs=2, metavar=("A", "B"), help="play a strength match between two agent specs")
    p.add_argument("--games", type=int, default=1000, help="games in a --match, colour-swapped pairs (default 1000)")
    p.add_argument("--scoring", choices=("gammons", "winloss"), default="gammons", help="payoffs (default gammons)")


def run_match(spec_a: str, spec_b: str, n_games: int, seed: int, scoring: str) -> str:
    """Play the match and return the report lines."""
    game = games.make("backgammon", scoring=scoring)
    a, b = make_agent(spec_a, game, seed=seed), make_agent(spec_b, game, seed=seed + 1)
    t0 = time.perf_counter()
    try:
        result = play_match(game, a, b, n_games, seed)
    finally:
        for agent in (a, b):
            getattr(agent, "close", lambda: None)()
    elapsed = time.perf_counter() - t0
    colour = result.by_colour()
    gammons = sum(abs(r.payoffs[0]) >= 2 for r in result.records)
    lines = [
        result.summary(),
        f"{spec_a}: win {100 * result.wins / result.n_games:.1f}%, points/game {result.points / result.n_games:+.3f}",
        f"  as player 0 (X): +{colour[0][0]} -{colour[0][2]}   as player 1 (O): +{colour[1][0]} -{colour[1][2]}",
        f"  gammons or backgammons: {gammons} of {result.n_games}; {elapsed:.0f} s",
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the figures."""
    if args.seconds <= 0 or args.repeats < 1 or args.games < 1 or args.positions < 1:
        raise ValueError("--seconds must be > 0, --repeats, --games and --positions >= 1")
    if args.match:
        print(run_match(args.match[0], args.match[1], args.games, args.seed, args.scoring))
        return 0
    states = turn_starts(args.positions, args.seed)
    enum = [enumeration_us(states, args.seconds) for _ in range(args.repeats)]
    rates = [pubeval_games_per_s(args.seconds, args.seed + 1000 * r) for r in range(args.repeats)]
    print(f"backgammon, one core, median of {args.repeats} x {args.seconds:g} s")
    print(
        f"afterstate enumeration (plays()): {statistics.median(e[0] for e in enum):,.1f} µs per turn "
        f"({enum[0][1]:.1f} distinct plays per turn on average, {len(states)} turn starts from random games)"
    )
    print(f"pubeval vs pubeval: {statistics.median(rates):,.1f} games/s")
    return 0
