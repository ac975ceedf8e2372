"""Self-play throughput of each AlphaZero config: decisions per CPU-second in one worker and where the time goes.

    .venv/bin/python benchmarks/alphazero_selfplay.py --games 8            # every configs/alphazero-*.toml
    .venv/bin/python benchmarks/alphazero_selfplay.py --config configs/alphazero-checkers.toml --games 64 \\
        --checkpoint models/az-checkers.pt --set selfplay.parallel_games=32 --repeat 3

One process, one thread (as a self-play worker runs), the config's initial network (or --checkpoint).
Throughput is decisions per CPU-second of this process (robust to other jobs on the machine; wall
time is printed too), the median of --repeat runs of the same seeded games. "Inference" is the
network's forward pass; "encode" builds observations and legal masks; "tree + engine" is everything
else (selection, backup, move generation, state copies). To compare with an older commit, run this
file with that commit's checkout first on PYTHONPATH (its play_games takes the same arguments; drop
--set fields it does not know).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import games
from training.alphazero.config import load_config
from training.alphazero.net import make_net
from training.alphazero.selfplay import play_games
from training.threads import torch_threads


def main() -> None:
    """Print one line per config."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", action="append", help="config file(s) (default: every configs/alphazero-*.toml)")
    p.add_argument("--games", type=int, default=8, help="games per config (default 8)")
    p.add_argument("--set", action="append", default=[], help="override, e.g. mcts.sims=64")
    p.add_argument("--checkpoint", help="an alphazero checkpoint to play with instead of the initial network")
    p.add_argument("--repeat", type=int, default=1, help="runs of the same games; the median is printed (default 1)")
    args = p.parse_args()
    torch_threads(1)
    paths = args.config or sorted(str(x) for x in Path("configs").glob("alphazero-*.toml"))
    for path in paths:
        overrides = (
            args.set
            if any(s.startswith("selfplay.parallel_games=") for s in args.set)
            else [
                *args.set,
                f"selfplay.parallel_games={min(args.games, 32)}",
            ]
        )
        cfg = load_config(path, overrides)
        game = games.make(cfg.game)
        net = make_net(game, cfg.net, seed=0)
        if args.checkpoint:
            from training import checkpoints

            net.load_state_dict(checkpoints.load(args.checkpoint, kind="alphazero", game=game.name)["model"])
        runs = []
        for _ in range(args.repeat):
            w0, c0 = time.perf_counter(), time.process_time()
            _, stats = play_games(game, net, cfg, args.games, seed=1)
            runs.append((stats.decisions / (time.process_time() - c0), time.perf_counter() - w0, stats))
        rate, wall, stats = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
        s = stats.summary()
        batch = stats.evaluations / max(getattr(stats, "net_calls", 0), 1) if hasattr(stats, "net_calls") else None
        print(
            f"{path}: {stats.games} games, {stats.decisions} decisions: {rate:.1f} decisions per CPU-second "
            f"(median of {len(runs)}: {', '.join(f'{r[0]:.1f}' for r in runs)}; {wall:.1f} s wall) "
            f"({s['mean_length']:.0f} per game; sims {cfg.mcts.sims}, fast {cfg.mcts.fast_sims} "
            f"at p={1 - cfg.mcts.full_search_prob:.2f}); {stats.evaluations} leaf evaluations"
            + (f", mean batch {batch:.1f}" if batch is not None else "")
            + f"; time: inference {100 * s['share_inference']:.0f} %, encode {100 * s['share_encode']:.0f} %, "
            f"tree + engine {100 * s['share_tree_engine']:.0f} %"
        )


if __name__ == "__main__":
    main()
