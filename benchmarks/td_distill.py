"""Distil a td network's 1-ply search into its 0-ply outputs (training/td/distill.py) and write the result.

    .venv/bin/python benchmarks/td_distill.py --init training/data/td-backgammon.pt --out /tmp/distilled.pt \\
        --positions 20000 --rounds 1 --epochs 3 --alpha 0.01 --seed 5

Each round samples --positions afterstates from the network's own greedy self-play, values each by 1-ply
lookahead (every output its own target, exact at finished games and in the bear-off database unless
--no-exact), and fits the network to them (--epochs passes of minibatch SGD at --alpha per position). The
written network keeps its config, game count and play defaults; judge it with benchmarks/td_move_error.py.

--fits A:E,A:E,... (one round) samples and values the positions once, then fits a fresh copy of the network
for each α:epochs pair, shuffled by --fit-seed, writing OUT with "-aA-eE" before its suffix (RESULTS, issue 18:
`--positions 20000 --seed 5 --fits 0.003:3,0.01:3,0.01:10,0.05:5,0.2:5`). --save-targets FILE.npz keeps the
encoded positions and their targets; --load-targets FILE.npz ... fits those (several files are joined) instead
of sampling, so two processes can value positions side by side and the fits be tried again (--targets-only: write
them and stop).

--candidates K --within D: each self-play turn gives its K best afterstates at 0-ply within D of the best (the
chosen one first), not only the chosen one: the alternatives a 0-ply move choice weighs and TD(λ) never learns
from. Each fit also prints the loss of held-out positions (--holdout, the last share of the positions).
--centred fits each turn's targets moved to the network's own mean over that turn (`centred_targets`): only
the differences between a turn's candidates, which decide its move, not the level of the position; such fits
need --optimizer adam. The shipped network was made so (models/README.md):
`--candidates 4 --within 0.1 --centred --optimizer adam --batch 256 --fits 0.001:200` on 120,000 positions.
"""

from __future__ import annotations

import argparse
import random
import time
import zipfile
from pathlib import Path

import numpy as np
from tqdm import tqdm

from games import Game
from games.spec import make_game
from training import checkpoints
from training.td import KIND, load_checkpoint, save_checkpoint
from training.td.config import TDConfig
from training.td.distill import (
    OPTIMIZERS,
    centred_targets,
    choice_agreement,
    distill,
    encode_positions,
    fit,
    lookahead_targets,
    mean_loss,
    sample_turns,
    turn_ids,
)
from training.td.lookahead import outputs
from training.td.network import TDNetwork
from training.threads import single_threaded


def main() -> None:
    """Distil, print each round's loss and time, write --out."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--init", required=True, help="a td network (checkpoint or export)")
    p.add_argument("--out", default=None, help="where to write the distilled network (not with --targets-only)")
    p.add_argument("--game", default=None, help="game spec (default: the network's own, e.g. backgammon,features=hand)")
    p.add_argument("--positions", type=int, default=20000)
    p.add_argument("--rounds", type=int, default=1)
    p.add_argument("--epochs", type=int, default=3)
    p.add_argument("--alpha", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-exact", action="store_true", help="no bear-off database values in the targets")
    p.add_argument("--fits", default=None, help="one round's positions fitted at each ALPHA:EPOCHS, e.g. 0.01:3,0.05:5")
    p.add_argument("--fit-seed", type=int, default=0, help="with --fits: the shuffle's seed")
    p.add_argument(
        "--candidates", type=int, default=1, help="afterstates kept per self-play turn (the best K at 0-ply)"
    )
    p.add_argument(
        "--within", type=float, default=0.0, help="with --candidates: only those within this equity of the best"
    )
    p.add_argument(
        "--save-targets", default=None, help="with --fits: write the encoded positions and targets here (.npz)"
    )
    p.add_argument(
        "--targets-only", action="store_true", help="with --save-targets: stop once they are written (no fit)"
    )
    p.add_argument(
        "--load-targets", nargs="+", default=None, help="with --fits: fit these saved targets (.npz) instead"
    )
    p.add_argument(
        "--holdout", type=float, default=0.05, help="with --fits: the share of positions kept out of the fit"
    )
    p.add_argument("--centred", action="store_true", help="fit only the differences within each turn")
    p.add_argument(
        "--optimizer", choices=sorted(OPTIMIZERS), default="sgd", help="sgd: α per position; adam: its step size"
    )
    p.add_argument("--batch", type=int, default=32, help="positions per minibatch")
    args = p.parse_args()
    if args.candidates < 1 or args.within < 0:
        p.error(f"--candidates {args.candidates} --within {args.within}: give K >= 1 and D >= 0")
    if args.batch < 1:
        p.error(f"--batch {args.batch}: give a positive count")
    if not 0 <= args.holdout < 1:
        p.error(f"--holdout {args.holdout}: give a share in [0, 1)")
    if args.targets_only and not args.save_targets:
        p.error("--targets-only: give --save-targets FILE.npz, where the targets go")
    if args.targets_only and args.load_targets:
        p.error("--targets-only writes new targets; --load-targets reads saved ones: give one of them")
    if not args.targets_only and not args.out:
        p.error("give --out FILE.pt, where the distilled network goes (or --targets-only --save-targets FILE.npz)")
    single_threaded()
    payload = checkpoints.load(args.init, kind=KIND)
    options = payload.get("game_options") or {}
    spec = args.game or ",".join([payload["game"], *(f"{k}={v}" for k, v in options.items())])
    game = make_game(spec)
    net, head, cfg, payload = load_checkpoint(args.init, game)
    t0 = time.perf_counter()
    if args.fits or args.targets_only:
        fits = parse_fits(args.fits) if args.fits else []
        if fits is None:
            p.error(f"--fits {args.fits!r}: give ALPHA:EPOCHS pairs, comma-separated, e.g. 0.01:3,0.05:5")
        exact = not args.no_exact
        if args.load_targets:
            saved = []
            for f in args.load_targets:
                try:
                    with np.load(f) as d:
                        saved.append({k: d[k] for k in ("x", "targets", "turn")})
                except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
                    p.error(f"--load-targets {f}: not a file written by --save-targets ({e})")
            x = np.concatenate([d["x"] for d in saved])
            targets = np.concatenate([d["targets"] for d in saved])
            offsets = np.cumsum([0] + [int(d["turn"].max()) + 1 for d in saved[:-1]])
            turn = np.concatenate([d["turn"] + o for d, o in zip(saved, offsets, strict=True)])
            if x.shape[1] != net.sizes[0] or targets.shape[1] != head.n:
                p.error(
                    f"--load-targets: inputs {x.shape[1]} / outputs {targets.shape[1]}, the network has {net.sizes[0]} / {head.n}"
                )
            print(f"{len(x)} positions loaded")
        else:
            turns = sample_turns(
                game, net, head, args.positions, random.Random(args.seed), exact, args.candidates, args.within
            )  # fmt: skip
            found = [q for t in turns for q in t]
            turn = turn_ids(turns)
            t1 = time.perf_counter()
            targets = lookahead_targets(net, head, found, exact)
            x = encode_positions(net, found)
            t2 = time.perf_counter()
            print(
                f"{len(found)} positions of {len(turns)} turns sampled and valued in {t2 - t0:.0f} s"
                f" (sampled in {t1 - t0:.1f} s, valued in {t2 - t1:.1f} s)"
            )
            if args.save_targets:
                tmp = Path(args.save_targets).with_suffix(".tmp.npz")
                np.savez(tmp, x=x, targets=targets, turn=turn)
                tmp.replace(args.save_targets)
                if args.targets_only:
                    print(f"wrote {args.save_targets}")
                    return
        if args.centred:
            targets = centred_targets(outputs(net.forward_np(x)), targets, turn)
        cut = len(x) - int(args.holdout * len(x))
        cut = int(np.searchsorted(turn, turn[cut])) if cut < len(x) else cut  # at a turn's start
        out = Path(args.out)
        held = (x[cut:], targets[cut:], turn[cut:])
        print(
            f"held-out loss of the network as it was: {mean_loss(net, *held[:2]):.4g},"
            f" its choice agrees with the targets' in {choice_agreement(net, head, *held):.1%} of the turns"
        )
        for alpha, epochs in fits:
            net, head, cfg, payload = load_checkpoint(args.init, game)
            last = fit(
                net, x[:cut], targets[:cut], alpha, epochs, random.Random(args.fit_seed), args.batch, args.optimizer
            )
            dest = out.with_name(f"{out.stem}-a{alpha:g}-e{epochs}{out.suffix}")
            write(dest, net, game, cfg, payload)
            print(
                f"alpha {alpha:g}, {epochs} epochs: loss {last:.4g}, held out {mean_loss(net, *held[:2]):.4g},"
                f" choice agreement {choice_agreement(net, head, *held):.1%} -> {dest}"
            )
        return
    bar = tqdm(total=args.rounds, unit="round")

    def report(row: dict) -> None:
        bar.update(1)
        tqdm.write(
            f"round {row['round']}: {row['positions']} positions, loss {row['loss']:.3g}, {time.perf_counter() - t0:.0f} s"
        )

    distill(
        game, net, head, args.positions, args.rounds, args.epochs, args.alpha, args.seed, not args.no_exact, report,
        args.candidates, args.within, args.centred, args.optimizer, args.batch,
    )  # fmt: skip
    bar.close()
    print(f"wrote {write(Path(args.out), net, game, cfg, payload)}")


def parse_fits(text: str) -> list[tuple[float, int]] | None:
    """[(alpha, epochs)] from "A:E,A:E,..." (alpha > 0, epochs >= 1); None if it does not read so."""
    fits = []
    for pair in text.split(","):
        try:
            a, e = pair.split(":")
            alpha, epochs = float(a), int(e)
        except ValueError:
            return None
        if not (alpha > 0 and epochs >= 1):
            return None
        fits.append((alpha, epochs))
    return fits


def write(dest: Path, net: TDNetwork, game: Game, cfg: TDConfig, payload: dict) -> Path:
    """The fitted network in the shipped form, with the source's counts and play defaults."""
    extra = payload.get("extra") or {}
    return save_checkpoint(
        dest, net.encoder or game, net, cfg, int(payload["step"]), int(extra.get("turns", 0)), slim=True,
        play_defaults=extra.get("play_defaults") or {},
    )  # fmt: skip


if __name__ == "__main__":
    main()
