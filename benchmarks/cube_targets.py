"""Issue 19's cube targets: money play with the cube (points per game) and 7-point matches (match wins).

    python benchmarks/cube_targets.py money-cube  --games 1000 --seed 19   # td:builtin vs td:builtin,cube=none
    python benchmarks/cube_targets.py money-gnubg --games 400  --seed 19   # td:builtin vs gnubg:ply=0, money
    python benchmarks/cube_targets.py match-gnubg --games 200  --seed 19   # td:builtin vs gnubg:ply=0, 7-point
    python benchmarks/cube_targets.py money-gnubg-nocube|match-gnubg-nocube ...  # td:builtin,cube=none instead

Games are colour-swapped pairs sharing their dice (selfplay.arena.match.play_match). Money: the
first agent's points per game with the standard error of the pair means (pairs share dice, so
their two games are not independent); matches: its match-winning share with a Wilson 95 % interval.
A line of partial figures every `--report` games; `--out FILE` writes the final figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import games
from selfplay.agents import make_agent
from selfplay.arena.match import play_match

TARGETS = {
    "money-cube": ({"cube": "money"}, "td:builtin", "td:builtin,cube=none"),
    "money-gnubg": ({"cube": "money"}, "td:builtin", "gnubg:ply=0"),
    "match-gnubg": ({"match": 7}, "td:builtin", "gnubg:ply=0"),
    # the same without td's cube model (never double, always take): what the cube handling is worth against gnubg
    "money-gnubg-nocube": ({"cube": "money"}, "td:builtin,cube=none", "gnubg:ply=0"),
    "match-gnubg-nocube": ({"match": 7}, "td:builtin,cube=none", "gnubg:ply=0"),
}


def wilson(wins: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial share."""
    if n == 0:
        return (0.0, 1.0)
    p = wins / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (centre - half, centre + half)


def figures(points: list[float], match: bool) -> dict:
    """The first agent's figures so far: ppg and its pair s.e., or match wins and their interval."""
    n = len(points)
    pairs = [(points[i] + points[i + 1]) / 2 for i in range(0, n - 1, 2)]
    out: dict = {"games": n}
    if match:
        wins = sum(p > 0 for p in points)
        lo, hi = wilson(wins, n)
        out.update(wins=wins, share=wins / n if n else 0.0, ci95=[lo, hi])
    else:
        ppg = sum(points) / n if n else 0.0
        se = statistics.stdev(pairs) / math.sqrt(len(pairs)) if len(pairs) > 1 else float("nan")
        out.update(ppg=ppg, se=se, se_games=statistics.stdev(points) / math.sqrt(n) if n > 1 else float("nan"))
    return out


def main(argv: list[str] | None = None) -> int:
    """Run one target and print its figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("target", choices=sorted(TARGETS))
    ap.add_argument("--games", type=int, default=200)
    ap.add_argument("--seed", type=int, default=19)
    ap.add_argument("--report", type=int, default=50)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    options, spec_a, spec_b = TARGETS[args.target]
    game = games.make("backgammon", **options)
    a, b = make_agent(spec_a, game, seed=args.seed), make_agent(spec_b, game, seed=args.seed + 1)
    match = bool(options.get("match"))
    points: list[float] = []
    start = time.time()

    def progress(record, result) -> None:
        points.append(record.payoffs[result.a_player[-1]])
        if len(points) % args.report == 0:
            print(json.dumps({**figures(points, match), "seconds": round(time.time() - start)}), flush=True)

    try:
        play_match(game, a, b, args.games, args.seed, progress=progress)
    finally:
        a.close()
        b.close()
    final = {
        "target": args.target, "game": repr(game), "a": spec_a, "b": spec_b, "seed": args.seed,
        **figures(points, match), "seconds": round(time.time() - start),
    }  # fmt: skip
    print(json.dumps(final), flush=True)
    if args.out:
        args.out.write_text(json.dumps(final, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
