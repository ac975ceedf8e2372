"""How often each kind of backgammon position comes up: in an agent's greedy self-play (with exploring starts) or in recorded games.

    .venv/bin/python benchmarks/td_position_kinds.py --agent td:builtin,ply=0 --games 150 --random-start 0 10
    .venv/bin/python benchmarks/td_position_kinds.py --db runs/pos60.sqlite

Counts the afterstates of plays (the other side to roll) by `games.backgammon.features.position_kind`
(contact, backgame, race). Self-play: the agent plays both sides, each game opened the way a TD run
with `random_start = k` opens it (0..k uniformly random plays, `training.td.game.random_start`),
the random plays' afterstates not counted. A network learns the values of the positions its
self-play visits: this shows which kinds it seldom sees next to how often a real match meets them.
"""

from __future__ import annotations

import argparse
import collections
import random
import sqlite3
from pathlib import Path

import games
from games.backgammon.features import POSITION_KINDS, position_kind
from games.base import CHANCE, sample_outcome
from selfplay.agents import make_agent
from selfplay.analysis.records import chance_afterstates, stored_states
from training.td.config import TDConfig
from training.td.game import random_start
from training.threads import torch_threads


def self_play_kinds(spec: str, n_games: int, k: int, seed: int) -> collections.Counter:
    """Kinds of the afterstates of `n_games` greedy self-play games of `spec`, opened with 0..k random plays."""
    game = games.make("backgammon")
    agent = make_agent(spec, game, seed=seed)
    rng = random.Random(seed)
    counts: collections.Counter = collections.Counter()
    for _ in range(n_games):
        state = random_start(game, TDConfig(random_start=k), rng)
        while not state.is_terminal():
            if state.current_player == CHANCE:
                state = state.apply(sample_outcome(state, rng))
                continue
            state = state.apply(agent.act(state))
            if state.current_player == CHANCE:
                counts[position_kind(state.boards)] += 1
    return counts


def recorded_kinds(db: Path) -> collections.Counter:
    """Kinds of the afterstates of every play in an arena database's backgammon games."""
    return collections.Counter(
        position_kind(b.boards)  # type: ignore[attr-defined]
        for states in stored_states(db, games.make("backgammon"))
        for b in chance_afterstates(states)
    )


def line(label: str, counts: collections.Counter) -> str:
    """One row: the label, the number of afterstates and each kind's share."""
    total = sum(counts.values())
    return f"{label:55s} {total:8d} " + " ".join(f"{100 * counts[k] / max(total, 1):9.1f}%" for k in POSITION_KINDS)


def main() -> None:
    """Count and print."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agent", default="td:builtin,ply=0", help="the self-play agent's spec")
    p.add_argument("--games", type=int, default=150)
    p.add_argument("--random-start", type=int, nargs="*", default=[0], help="exploring starts k to count")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--db", type=Path, default=None, help="count an arena database's games instead")
    args = p.parse_args()
    torch_threads(1)
    print(f"{'games':55s} {'plays':>8s} " + " ".join(f"{k:>10s}" for k in POSITION_KINDS))
    if args.db is not None:
        if not args.db.is_file():
            p.error(f"--db {args.db}: no such file (give an arena database of backgammon games)")
        try:
            print(line(str(args.db), recorded_kinds(args.db)))
        except (sqlite3.Error, ValueError) as e:
            p.error(f"--db {args.db}: {e}")
        return
    if any(k < 0 for k in args.random_start):
        p.error(f"--random-start {args.random_start}: give each k >= 0")
    for k in args.random_start:
        try:
            counts = self_play_kinds(args.agent, args.games, k, args.seed)
        except ValueError as e:  # AgentSpecError, CheckpointError
            p.error(f"--agent {args.agent}: {e}")
        print(line(f"{args.agent} self-play, random_start {k}", counts))


if __name__ == "__main__":
    main()
