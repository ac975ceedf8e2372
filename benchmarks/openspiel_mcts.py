"""OpenSpiel's Python MCTSBot with RandomRolloutEvaluator: sims/s, to set beside `selfplay bench mcts`.

Run with a scratch venv that has open-spiel (never a project dependency):
    python3 -m venv OSVENV && OSVENV/bin/pip install open-spiel
    OSVENV/bin/python benchmarks/openspiel_mcts.py --game tic_tac_toe --sims 1000 --repeats 5
Same settings as ours: uct_c 1.4, one fresh search from the initial state per repeat (after one
untimed warm-up), `--rollouts` random rollouts per leaf, solver off unless --solve.
This file does not import the project.
"""

import argparse
import importlib.metadata
import random
import statistics
import time

import numpy as np
import pyspiel
from open_spiel.python.algorithms import mcts


def start_state(game, seed: int):
    """The initial state, a leading chance node resolved by a seeded draw (like ours)."""
    state = game.new_initial_state()
    rng = random.Random(seed)
    while state.is_chance_node():
        outcomes, probs = zip(*state.chance_outcomes(), strict=True)
        state.apply_action(rng.choices(outcomes, probs)[0])
    return state


def rates(game, sims: int, rollouts: int, repeats: int, seed: int, solve: bool) -> list[tuple[float, float]]:
    """(wall-clock, CPU-time) simulations/s of `repeats` MCTSBot searches of `sims` simulations."""
    out = []
    for r in [repeats, *range(repeats)]:  # the first, r = repeats, is an untimed warm-up, as in ours
        evaluator = mcts.RandomRolloutEvaluator(n_rollouts=rollouts, random_state=np.random.RandomState(seed + r))
        bot = mcts.MCTSBot(game, 1.4, sims, evaluator, solve=solve, random_state=np.random.RandomState(seed + r))
        state = start_state(game, seed + r)
        t0, c0 = time.perf_counter(), time.process_time()
        root = bot.mcts_search(state)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if r < repeats:
            out.append((root.explore_count / wall, root.explore_count / max(cpu, 1e-9)))
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--game", action="append", help="OpenSpiel game name (default tic_tac_toe)")
    parser.add_argument("--sims", type=int, default=1000)
    parser.add_argument("--rollouts", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--solve", action="store_true", help="MCTSBot's solver on (its default; ours is off)")
    args = parser.parse_args()
    version = importlib.metadata.version("open_spiel")
    print(f"OpenSpiel {version} MCTSBot, median of {args.repeats} searches, solve={args.solve}")
    for name in args.game or ["tic_tac_toe"]:
        r = rates(pyspiel.load_game(name), args.sims, args.rollouts, args.repeats, args.seed, args.solve)
        wall = [w for w, _ in r]
        cpu = [c for _, c in r]
        print(
            f"{name:<12} uct  sims={args.sims} rollouts={args.rollouts}: {statistics.median(cpu):>10,.0f} sims/CPU-s"
            f" {statistics.median(wall):>10,.0f} sims/wall-s   (wall min {min(wall):,.0f}, max {max(wall):,.0f})"
        )
