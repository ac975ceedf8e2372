"""How often cubeful checker play chooses another play than cubeless play, and how far apart they are.

    python benchmarks/cubeful_choices.py --game backgammon,match=7 --games 12 --seed 5
    python benchmarks/cubeful_choices.py --game backgammon,cube=money --games 60 --seed 5

The cubeful player (--cubeful, default `td:builtin,ply=0,plays=cubeful`) plays both sides, cube
decisions included; at each checker decision with more than one distinct play the cubeless player
(--cubeless) is asked too. Counted: decisions that differ, those that differ by more than a tie of
cubeless equities, and the cubeless equity the cubeful choice gives up (median, mean, share < 0.05, max).
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys

from games.base import apply_all, sample_outcome
from games.spec import make_game
from selfplay.agents import make_agent


def main(argv: list[str] | None = None) -> int:
    """Play the games and print the counts as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--game", default="backgammon,match=7")
    ap.add_argument("--cubeful", default="td:builtin,ply=0,plays=cubeful")
    ap.add_argument("--cubeless", default="td:builtin,ply=0")
    ap.add_argument("--games", type=int, default=12)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args(argv)
    game = make_game(args.game)
    cubeful, cubeless = make_agent(args.cubeful, game, seed=0), make_agent(args.cubeless, game, seed=0)
    rng = random.Random(args.seed)
    decisions, differ, gaps = 0, 0, []  # gaps: cubeless equity given up where the choices differ beyond a tie
    for _ in range(args.games):
        state = game.initial_state()
        while not state.is_terminal():
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
            elif state.cube is not None and state.cube.decision is not None:
                state = state.apply(cubeful.cube_action(state))
            else:
                chosen = cubeful.choose(state)[0]
                turns, eq = cubeless.equities(state)
                if len(turns) > 1:
                    decisions += 1
                    differ += chosen.afterstate.key() != cubeless.choose(state)[0].afterstate.key()
                    value = {t.afterstate.key(): float(e) for t, e in zip(turns, eq, strict=True)}
                    gap = float(max(eq)) - value[chosen.afterstate.key()]
                    if gap > 1e-7:
                        gaps.append(gap)
                state = apply_all(state, chosen.actions)
    out = {
        "game": args.game, "games": args.games, "seed": args.seed, "decisions": decisions, "differ": differ,
        "differ_beyond_tie": len(gaps),
        "gap_median": statistics.median(gaps) if gaps else 0.0, "gap_mean": statistics.mean(gaps) if gaps else 0.0,
        "gap_share_below_0.05": sum(g < 0.05 for g in gaps) / len(gaps) if gaps else 0.0,
        "gap_max": max(gaps, default=0.0),
    }  # fmt: skip
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
