"""`selfplay train td`: TD(λ) self-play over afterstates (training/td/), rated in the arena.

A run folder holds config.toml, metrics.jsonl (one evaluation row every eval_every games),
checkpoints/iter-NNNNNNNN.pt (the network evaluated at that row), latest.pt (everything to
resume exactly), best.pt (the best-scoring evaluated network), elo.png, and arena.sqlite with
every evaluation game (--db names another database), so `selfplay ratings` shows the run's Elo.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from games import Game
from games.spec import game_spec, make_game
from selfplay.commands.gamearg import add_game_argument
from training import config

EPILOG = f"Config precedence: {config.PRECEDENCE} (--init: the network's own config in the saved one's place)."


def register(sub: argparse._SubParsersAction) -> None:
    """Add `train td`."""
    from training.td import TDConfig, field_docs

    docs = field_docs()
    p = sub.add_parser(
        "td",
        help="TD(lambda) self-play over afterstates (TD-Gammon style)",
        description="Train a value network by TD(lambda) self-play; evaluate in the arena every eval_every games.",
        epilog=EPILOG + ' Example: --games 2000 --set \'eval_opponents=["minimax", "random"]\'.',
    )
    add_game_argument(p, default="backgammon")
    p.add_argument("--out", default=None, help="run folder (default runs/td-GAME)")
    p.add_argument("--config", help="TOML file of TDConfig fields (flags and --set override it)")
    p.add_argument("--hidden", type=lambda s: [int(x) for x in s.split(",")], help="hidden widths, e.g. 80 or 80,40")
    p.add_argument(
        "--eval-opponents",
        type=lambda s: [x for x in s.split(";") if x],
        help=f"{docs['eval_opponents']}, ';'-separated",
    )
    config.add_flags(p, TDConfig, also=("hidden", "eval_opponents"))
    config.add_set_option(p, "lam=0.8")
    p.add_argument("--resume", action="store_true", help="continue OUT/latest.pt exactly (--games is the new total)")
    p.add_argument(
        "--init",
        metavar="PT",
        default=None,
        help="a new run forked from this td network (its config and game count; fresh traces, dice from --seed), "
        "e.g. training/data/td-backgammon.pt; --games is the total",
    )
    p.add_argument("--db", default=None, help="arena database for the evaluation games (default OUT/arena.sqlite)")
    p.add_argument("--export", metavar="PT", help="afterwards, write the final network alone (no traces) to PT")
    p.add_argument(
        "--export-from",
        metavar="CHECKPOINT",
        default=None,
        help="with --export: the checkpoint to export (default OUT/latest.pt), e.g. OUT/checkpoints/iter-00350000.pt",
    )
    p.add_argument(
        "--play-defaults",
        metavar="OPTIONS",
        default="",
        help="with --export: td agent options the exported network plays with by default, e.g. ply=2,exact=true",
    )
    p.add_argument(
        "--ensemble",
        metavar="PT",
        nargs="+",
        default=None,
        help="with --export, instead of training: write one network averaging these td networks' output logits "
        "(hidden layers side by side), e.g. training/data/td-backgammon.pt RUN/checkpoints/iter-00325000.pt",
    )
    p.add_argument(
        "--ensemble-weights",
        metavar="W,W,...",
        type=_weights,
        default=None,
        help="with --ensemble: one weight per network, summing to 1 (default equal)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _weights(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers such as 0.5,0.5, got {text!r}") from None


def run_folder(args: argparse.Namespace) -> Path:
    """The run folder: --out, or runs/td-GAME."""
    return Path(args.out or f"runs/td-{args.game.split(',')[0]}")


def build_config(args: argparse.Namespace) -> dict[str, Any]:
    """TDConfig fields, resolved in the order of config.PRECEDENCE."""
    from training.td import TDConfig

    saved = run_folder(args) / "config.toml"
    layers = [config.load_toml(saved)] if args.resume and saved.is_file() else []
    if args.init:
        from training import checkpoints
        from training.td import KIND

        layers.append(dict(checkpoints.load(args.init, kind=KIND).get("config") or {}))
    if args.config:
        layers.append(config.load_toml(args.config))
    return config.resolve(TDConfig, layers, config.flag_values(args), args.set)


def make_evaluator(game: Game, cfg: Any, out: Path, db: str | Path | None, progress: bool = True) -> Any:
    """The arena evaluator of a TD run: its checkpoints as `td:PATH[,ply=1]`, games in `db` (default OUT/arena.sqlite)."""
    from selfplay.arena.evaluate import ArenaEvaluator

    ply = ",ply=1" if cfg.eval_ply else ""
    return ArenaEvaluator(
        game_spec(game), lambda path: f"td:{path}{ply}", db=db or out / "arena.sqlite", checkpoints=out / "checkpoints",
        plot=out / "elo.png", title=f"{game.name}: TD run {out.name}", label=f"td network{ply and ', 1-ply'}",
        xlabel="games", progress=progress, backend=cfg.backend, ray_address=cfg.ray_address or None,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Train (or resume) one run, with a tqdm bar of games, games/s and the latest evaluation."""
    from tqdm import tqdm

    from training import checkpoints
    from training.parallel import prepare_backend
    from training.run import RunFolder
    from training.td import KIND, TDConfig, export_network, label, train
    from training.threads import single_threaded

    single_threaded()
    game = make_game(args.game)
    if args.ensemble or args.ensemble_weights:
        return write_ensemble(args, game)
    out = run_folder(args)
    if args.init and args.resume:
        raise ValueError("--init starts a new run from a network; --resume continues OUT's: give one of them")
    if (args.export_from or args.play_defaults) and not args.export:
        raise ValueError("--export-from and --play-defaults need --export PT")
    RunFolder(out).check(args.resume)  # before anything is written
    cfg = TDConfig.from_dict(build_config(args))
    cfg.check()
    prepare_backend(cfg.backend, cfg.ray_address or None)
    start = 0
    if args.resume:
        latest = checkpoints.load(out / "latest.pt", kind=KIND, game=game.name)
        if dict(latest.get("game_options") or {}) != dict(game.options):
            raise ValueError(f"the run in {out} is for {game.name} with options {latest.get('game_options')}, "
                             f"not --game {args.game}")  # fmt: skip
        start = int(latest["step"])
    if args.init:
        start = int(checkpoints.load(args.init, kind=KIND, game=game.name)["step"])  # its fit: train's fork_network
    bar = tqdm(total=cfg.games, initial=min(start, cfg.games), disable=args.no_progress, unit="game", smoothing=0.05)
    keys = [f"{label(s)}_score" for s in cfg.eval_opponents]

    def progress(n: int, row: dict | None) -> None:
        bar.update(n)
        if row:
            post = {k.removesuffix("_score"): f"{row[k]:.3f}" for k in keys if k in row}
            if row.get("turns_per_s"):
                post["turns/s"] = f"{row['turns_per_s']:.0f}"
            bar.set_postfix(post)
            tqdm.write(json.dumps(row))

    evaluate = make_evaluator(game, cfg, out, args.db, progress=not args.no_progress)
    last = train(game, cfg, out, resume=args.resume, evaluate=evaluate, progress=progress, init=args.init)
    bar.close()
    if args.export:
        src = args.export_from or out / "latest.pt"
        print(f"exported: {export_network(src, args.export, game, args.play_defaults)} (from {src})")
    print(
        f"{game.name}: {last['games']} games, {last.get('turns', 0)} turns, "
        f"{last.get('turns_per_s', 0):.0f} turns/s -> td:{out / 'latest.pt'} (best: td:{out / 'best.pt'})"
    )
    return 0


def write_ensemble(args: argparse.Namespace, game: Game) -> int:
    """`--ensemble A B ... --export DEST`: one network from several, nothing trained."""
    from training.td import ensemble_networks

    if not args.ensemble:
        raise ValueError("--ensemble-weights needs --ensemble PT PT ...")
    if not args.export or args.resume or args.init or args.export_from:
        raise ValueError(
            "--ensemble writes a network from others: give --export PT, and not --resume, --init or --export-from"
        )
    path = ensemble_networks(args.ensemble, args.export, game, args.play_defaults, args.ensemble_weights)
    print(f"exported: {path} (an ensemble of {', '.join(args.ensemble)})")
    return 0
