"""An AlphaZero run's Elo by CPU-hour, and the compute at which its trend reaches a target agent.

    .venv/bin/python benchmarks/alphazero_curve.py runs/az-backgammon --target pubeval
    .venv/bin/python benchmarks/alphazero_curve.py runs/az-backgammon --target pubeval --fit-upto 80

One Bradley-Terry fit over the run's in-run arena (RUN/arena.sqlite: every evaluated iteration and the
baselines, anchored at --anchor) rates each iteration; Elo is fitted against log10(CPU hours of the run)
and, for contrast, against CPU hours, and each fit is solved for the target's rating. With --fit-upto the
fits use the iterations up to it and print their predictions for the later ones (a held-out check).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from selfplay.arena.evaluate import ratings_by_step
from selfplay.arena.store import Store
from training.run import RunFolder


def main() -> int:
    """Print the curve's table, both fits and where each reaches the target."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="an AlphaZero run folder (metrics.jsonl and arena.sqlite)")
    p.add_argument("--target", default="pubeval", help="the baseline whose rating the trend is solved for")
    p.add_argument("--anchor", default="random", help="the baseline rated 0 (default random)")
    p.add_argument("--first", type=int, default=5, help="first iteration in the fits (default 5)")
    p.add_argument("--fit-upto", type=int, default=None, help="last iteration in the fits (default all)")
    args = p.parse_args()
    if not (args.run / "arena.sqlite").is_file():
        p.error(f"{args.run} has no arena.sqlite (an AlphaZero run folder with in-run evaluations is needed)")
    rows = {r["iteration"]: r for r in RunFolder(args.run, width=4).read_metrics()}
    with Store(args.run / "arena.sqlite") as store:
        game = next(store.iter_games(), None)
        if game is None:
            p.error(f"{args.run / 'arena.sqlite'} holds no games")
        by_step, others = ratings_by_step(store, game.game, re.compile(r"/iter-(\d+)\.pt"), anchor=args.anchor)
    elo: dict[int | str, tuple[float, float]] = {**by_step, **{a.split("#")[0]: v for a, v in others.items()}}
    if args.target not in elo:
        p.error(f"--target {args.target!r} is not rated in the run (agents: {', '.join(map(str, elo))})")
    evaluated = sorted(k for k in elo if isinstance(k, int) and k >= args.first and k in rows)
    fitted = [i for i in evaluated if args.fit_upto is None or i <= args.fit_upto]
    if len(fitted) < 2:
        p.error(f"need two evaluated iterations from {args.first} to fit, found {len(fitted)}")
    cpu_h = {i: rows[i]["cpu_s"] / 3600 for i in evaluated}
    games, total = {}, 0
    for i in sorted(rows):
        total += rows[i].get("selfplay", {}).get("games", 0)
        games[i] = total
    x = np.array([cpu_h[i] for i in fitted])  # [K]
    y = np.array([elo[i][0] for i in fitted])  # [K]
    b_log, a_log = np.polyfit(np.log10(x), y, 1)
    b_lin, a_lin = np.polyfit(x, y, 1)
    target = elo[args.target][0]
    print("| iteration | self-play games | CPU h (run) | Elo (± 95 %) |")
    print("|---:|---:|---:|---:|")
    for i in evaluated:
        print(f"| {i} | {games[i]:,} | {cpu_h[i]:.2f} | {elo[i][0]:.0f} ± {elo[i][1]:.0f} |")
    print(f"\n{args.target}: {target:.0f} ± {elo[args.target][1]:.0f} ({args.anchor} = 0)")
    reach_log = 10 ** ((target - a_log) / b_log) if b_log > 0 else float("inf")
    reach_lin = (target - a_lin) / b_lin if b_lin > 0 else float("inf")
    print(f"log fit (iterations {fitted[0]}-{fitted[-1]}): Elo = {a_log:.0f} + {b_log:.0f} log10(CPU h); "
          f"reaches {args.target} at {reach_log:.3g} CPU h")  # fmt: skip
    print(f"linear fit: Elo = {a_lin:.0f} + {b_lin:.0f} CPU h; reaches {args.target} at {reach_lin:.3g} CPU h")
    for i in evaluated:
        if i not in fitted:
            c = cpu_h[i]
            print(f"held out {i}: {elo[i][0]:.0f}; log fit {a_log + b_log * np.log10(c):.0f}, "
                  f"linear fit {a_lin + b_lin * c:.0f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
