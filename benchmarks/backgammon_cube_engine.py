"""Random-play speed of backgammon cubeless, with the money cube and in a 7-point match (engine steps/s).

python benchmarks/backgammon_cube_engine.py --seconds 3 --repeats 3

A step is one action or chance outcome of `games.testing.random_playout` (uniform decisions, rolls
by probability; random play doubles half the time it may), one core; medians of the repeats.
"""

import argparse
import statistics
import time

import games
from games.testing import random_playout

VARIANTS = ({}, {"cube": "money"}, {"match": 7})


def steps_per_s(game: games.Game, seconds: float) -> float:
    """Steps of seeded random games per second for about `seconds`."""
    t0 = time.perf_counter()
    steps = seed = 0
    while time.perf_counter() - t0 < seconds:
        _, actions = random_playout(game, seed)
        steps += len(actions)
        seed += 1
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    base = None
    for options in VARIANTS:
        game = games.make("backgammon", **options)
        rate = statistics.median(steps_per_s(game, args.seconds) for _ in range(args.repeats))
        base = base or rate
        print(f"{game!r:<70} {rate:>9,.0f} steps/s  {rate / base:.2f}x cubeless")


if __name__ == "__main__":
    main()
