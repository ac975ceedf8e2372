"""td's cube decisions judged by gnubg: each decision td makes in games against gnubg, next to gnubg's own.

    python benchmarks/cube_audit.py --game backgammon,cube=money --games 100 --seed 19

At every cube decision of `td:builtin` (the spec is --td) the same state is given to gnubg's 0-ply
cube analysis; the table counts td's actions against gnubg's proper ones and the equity td gives
away by gnubg's numbers (points per cube unit for money; match-winning chance for matches).
"""

from __future__ import annotations

import argparse
import collections
import json
import sys

from games.spec import make_game
from selfplay.agents import make_agent
from selfplay.arena.match import pair_seed, play_game
from selfplay.baselines.gnubg import gnubg_cube_words


def main(argv: list[str] | None = None) -> int:
    """Play the games and print the audit as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--game", default="backgammon,cube=money")
    ap.add_argument("--td", default="td:builtin")
    ap.add_argument("--games", type=int, default=100)
    ap.add_argument("--seed", type=int, default=19)
    args = ap.parse_args(argv)
    game = make_game(args.game)
    td, gnubg = make_agent(args.td, game, seed=args.seed), make_agent("gnubg:ply=0", game, seed=args.seed + 1)
    counts: collections.Counter = collections.Counter()
    loss: collections.defaultdict = collections.defaultdict(float)
    original = td.cube_action

    def audited(state):
        action = original(state)
        answer = gnubg.cube_analysis(state)
        nd, dt, dp = (answer["mwc"] if "mwc" in answer else answer["cube"])[1:]
        double, reply = gnubg_cube_words(answer["action"])
        word = state.action_to_string(action)
        if state.cube.decision == "double":
            right = "double" if double else "roll"
            best, got = max(nd, min(dt, dp)), (min(dt, dp) if word == "double" else nd)
        else:
            legal = {state.action_to_string(a) for a in state.legal_actions()}
            right = reply if reply in legal else "take"
            best, got = min(dt, dp), (dp if word == "drop" else dt)
            best, got = -best, -got  # the taker's view
        key = f"{state.cube.decision}: td {word}, gnubg {right}"
        counts[key] += 1
        loss[key] += best - got
        return action

    td.cube_action = audited
    for i in range(args.games):
        seats = (td, gnubg) if i % 2 == 0 else (gnubg, td)
        play_game(game, seats, pair_seed(args.seed, i // 2))
    gnubg.close()
    rows = {k: {"n": n, "loss per decision": round(loss[k] / n, 4)} for k, n in sorted(counts.items())}
    print(json.dumps({"game": args.game, "td": args.td, "games": args.games, "decisions": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
