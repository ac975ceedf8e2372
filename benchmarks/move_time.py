"""CPU seconds per move of an agent in real games: median, 99th percentile and the slowest move.

    .venv/bin/python benchmarks/move_time.py --game checkers --agent az:models/az-checkers.pt \\
        --opponent alphabeta:depth=6 --games 8
    .venv/bin/python benchmarks/move_time.py --game backgammon --agent td:builtin --opponent pubeval --games 20

The agent plays --games games against --opponent, colours alternating, from the game's arena
openings (checkers: the 3-move ballots), in this one process with one torch thread. Each of its
decisions is timed in CPU seconds of this process (`time.process_time`), so other jobs on the
machine do not inflate the figure: it is the time the move takes on one free core. Backgammon also
prints seconds per game (the agent's decisions of a game summed), the issue-18 budget's unit.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

import games
from games.base import CHANCE, sample_outcome
from selfplay.agents import make_agent
from selfplay.arena.runner import opening_for, parse_openings
from training.threads import torch_threads


def main() -> None:
    """Play the games, print the figures."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--game", required=True)
    p.add_argument("--agent", required=True, help="the timed agent's spec")
    p.add_argument("--opponent", required=True, help="the other side's spec")
    p.add_argument("--games", type=int, default=8)
    p.add_argument("--openings", default="auto", help="arena openings: auto (the game's book), none, random:K")
    p.add_argument("--seed", type=int, default=7)
    args = p.parse_args()
    torch_threads(1)
    game = games.make(args.game)
    mode, k = parse_openings(args.openings)
    agent, opponent = make_agent(args.agent, game, seed=args.seed), make_agent(args.opponent, game, seed=args.seed)
    rng = random.Random(args.seed)
    moves: list[float] = []
    per_game: list[float] = []
    for g in range(args.games):
        seat = g % 2  # the timed agent's player
        for a in (agent, opponent):
            a.reseed(args.seed + g)
        state = game.initial_state()
        for action in opening_for(game, mode, k, args.seed, 0, g // 2):
            state = state.apply(action)
        spent = 0.0
        while not state.is_terminal():
            if state.current_player == CHANCE:
                state = state.apply(sample_outcome(state, rng))
                continue
            mover = agent if state.current_player == seat else opponent
            t0 = time.process_time()
            action = mover.act(state)
            if mover is agent:
                dt = time.process_time() - t0
                moves.append(dt)
                spent += dt
            state = state.apply(action)
        per_game.append(spent)
    moves.sort()
    print(
        f"{args.agent} vs {args.opponent}, {args.games} games, {len(moves)} moves: CPU s per move median "
        f"{statistics.median(moves):.3f}, p99 {moves[min(len(moves) - 1, int(0.99 * len(moves)))]:.3f}, "
        f"max {moves[-1]:.3f}; per game median {statistics.median(per_game):.2f}, max {max(per_game):.2f}"
    )


if __name__ == "__main__":
    main()
