"""Distil a td network's 1-ply search into its 0-ply outputs (training/td/distill.py) and write the result.

    .venv/bin/python benchmarks/td_distill.py --init training/data/td-backgammon.pt --out /tmp/distilled.pt \\
        --positions 20000 --rounds 1 --epochs 3 --alpha 0.01 --seed 5

Each round samples --positions afterstates from the network's own greedy self-play, values each by 1-ply
lookahead (every output its own target, exact at finished games and in the bear-off database unless
--no-exact), and fits the network to them (--epochs passes of minibatch SGD at --alpha per position). The
written network keeps its config, game count and play defaults; judge it with benchmarks/td_move_error.py.
"""

from __future__ import annotations

import argparse
import time

from tqdm import tqdm

from games.spec import make_game
from training import checkpoints
from training.td import KIND, load_checkpoint, save_checkpoint
from training.td.distill import distill
from training.threads import single_threaded


def main() -> None:
    """Distil, print each round's loss and time, write --out."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--init", required=True, help="a td network (checkpoint or export)")
    p.add_argument("--out", required=True, help="where to write the distilled network")
    p.add_argument("--game", default=None, help="game spec (default: the network's own, e.g. backgammon,features=hand)")
    p.add_argument("--positions", type=int, default=20000)
    p.add_argument("--rounds", type=int, default=1)
    p.add_argument("--epochs", type=int, default=3)
    p.add_argument("--alpha", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-exact", action="store_true", help="no bear-off database values in the targets")
    args = p.parse_args()
    single_threaded()
    payload = checkpoints.load(args.init, kind=KIND)
    options = payload.get("game_options") or {}
    spec = args.game or ",".join([payload["game"], *(f"{k}={v}" for k, v in options.items())])
    game = make_game(spec)
    net, head, cfg, payload = load_checkpoint(args.init, game)
    t0 = time.perf_counter()
    bar = tqdm(total=args.rounds, unit="round")

    def report(row: dict) -> None:
        bar.update(1)
        tqdm.write(
            f"round {row['round']}: {row['positions']} positions, loss {row['loss']:.3g}, {time.perf_counter() - t0:.0f} s"
        )

    distill(game, net, head, args.positions, args.rounds, args.epochs, args.alpha, args.seed, not args.no_exact, report)
    bar.close()
    extra = payload.get("extra") or {}
    path = save_checkpoint(
        args.out, net.encoder or game, net, cfg, int(payload["step"]), int(extra.get("turns", 0)), slim=True,
        play_defaults=extra.get("play_defaults") or {},
    )  # fmt: skip
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
