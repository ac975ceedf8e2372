"""OpenSpiel's random-play throughput, for side-by-side comparison with `selfplay bench engines`.

Run with a scratch venv that has open-spiel (never a project dependency):
    python3 -m venv OSVENV && OSVENV/bin/pip install open-spiel
    OSVENV/bin/python benchmarks/openspiel_random.py --game tic_tac_toe --seconds 3 --repeats 3
This file does not import the project; the project never imports pyspiel.
"""

import argparse
import importlib.metadata
import random
import statistics
import time

import pyspiel


def rate(game, seconds: float, seed: int) -> tuple[float, float]:
    """(games/s, decisions/s) of uniformly random play, chance sampled by probability."""
    rng = random.Random(seed)
    n_games = n_decisions = 0
    t0 = time.perf_counter()
    while True:
        state = game.new_initial_state()
        while not state.is_terminal():
            if state.is_chance_node():
                outcomes, probs = zip(*state.chance_outcomes(), strict=True)
                state.apply_action(rng.choices(outcomes, probs)[0])
            else:
                state.apply_action(rng.choice(state.legal_actions()))
                n_decisions += 1
        n_games += 1
        now = time.perf_counter()
        if now - t0 >= seconds:
            return n_games / (now - t0), n_decisions / (now - t0)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--game", action="append", help="OpenSpiel game name (default tic_tac_toe, checkers, backgammon)"
    )
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(
        f"{'game':<12} {'games/s':>12} {'decisions/s':>14}   (OpenSpiel {importlib.metadata.version('open_spiel')}, median of {args.repeats})"
    )
    for name in args.game or ["tic_tac_toe", "checkers", "backgammon"]:
        game = pyspiel.load_game(name)
        rates = [rate(game, args.seconds, r) for r in range(args.repeats)]
        gps = statistics.median(r[0] for r in rates)
        dps = statistics.median(r[1] for r in rates)
        print(f"{name:<12} {gps:>12,.0f} {dps:>14,.0f}")
