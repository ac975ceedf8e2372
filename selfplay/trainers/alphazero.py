"""`selfplay train alphazero`: the AlphaZero loop (training/alphazero/), rated in the arena.

    selfplay train alphazero --game tictactoe --out runs/ttt
    selfplay train alphazero --game checkers --out runs/ck --set mcts.sims=64 --resume
    selfplay arena --game tictactoe --agents az:runs/ttt/best.pt,sims=50 minimax

Without --config the game's configs/alphazero-<game>.toml is used (the dataclass defaults if
there is none); --resume continues the run in --out from its last finished iteration, from its
saved config (a --config file, flags and --set lay over it).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from games.spec import GameSpec
from selfplay.arena.evaluate import ArenaEvaluator
from selfplay.commands.gamearg import add_game_argument, spec_text_game_type
from selfplay.trainers import searchers
from training import checkpoints, config
from training.alphazero.agent import agent_spec, export_network, parse_play_defaults
from training.alphazero.config import AlphaZeroConfig, check_resumable
from training.alphazero.loop import KIND, train_run
from training.parallel import prepare_backend
from training.run import RunFolder, check_more_to_do, check_writable

REPO = Path(__file__).resolve().parents[2]


def default_config(game: str) -> Path | None:
    """configs/alphazero-<game>.toml (in the working folder or the repository), if there is one."""
    for root in (Path.cwd(), REPO):
        path = root / "configs" / f"alphazero-{game}.toml"
        if path.is_file():
            return path
    return None


def register(sub: argparse._SubParsersAction) -> None:
    """Add `train alphazero`."""

    p = sub.add_parser(
        "alphazero",
        help="AlphaZero: residual net, batched-MCTS self-play, replay window, arena evaluation",
        description="Self-play -> train -> evaluate iterations into --out; resumable with --resume.",
        epilog=f"Config precedence: {config.PRECEDENCE} (section fields: --set section.field=value).",
    )
    add_game_argument(
        p,
        type=spec_text_game_type,
        what="game (default: the config's, else tictactoe; a bare name keeps the config's options)",
    )
    p.add_argument("--out", required=True, help="run folder, e.g. runs/ttt")
    p.add_argument("--config", default=None, help="TOML config (default configs/alphazero-GAME.toml)")
    config.add_flags(p, AlphaZeroConfig, skip=("game", "device"))
    config.add_set_option(p, "mcts.sims=64")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last finished iteration")
    p.add_argument(
        "--device", choices=("cpu", "cuda", "mps"), default=None,
        help="training and self-play inference device (cpu if this machine lacks it)",
    )  # fmt: skip
    p.add_argument(
        "--export",
        metavar="PT",
        help="afterwards, write one network alone (no optimiser state) to PT, the shipped form",
    )
    p.add_argument(
        "--export-from", metavar="CHECKPOINT", default=None,
        help="with --export: the checkpoint to export (default OUT/best.pt), e.g. OUT/checkpoints/iter-0100.pt",
    )  # fmt: skip
    p.add_argument(
        "--play-defaults", metavar="OPTIONS", default="",
        help="with --export: az agent options the exported network plays with by default, e.g. sims=800",
    )  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> Any:
    """The run's AlphaZeroConfig, resolved in the order of config.PRECEDENCE; checked."""
    return searchers.build_config(args, AlphaZeroConfig, default_config, {"device": args.device} if args.device else {})


def make_evaluator(cfg: Any, out: str | Path, progress: bool = True) -> Any:
    """The arena evaluator of a run: `az:PATH,sims=eval.sims` agents, games in eval.db (default OUT/arena.sqlite)."""

    e, out = cfg.eval, Path(out)
    who = "bare network (argmax)" if e.sims == 0 else f"network + MCTS, {e.sims} simulations"
    return ArenaEvaluator(
        GameSpec.parse(cfg.game), lambda path: agent_spec(path, e.sims), db=Path(e.db) if e.db else out / "arena.sqlite",
        checkpoints=out / "checkpoints", plot=out / "elo.png", title=f"{cfg.game}: AlphaZero run {out.name}",
        label=f"{who}, each iteration", xlabel="iteration", openings=e.openings, workers=e.workers, progress=progress,
        backend=cfg.backend, ray_address=cfg.ray_address or None, luck=e.luck or None,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Train, print one line per iteration, and say where the network is."""

    RunFolder(args.out).check(args.resume)  # before anything is written
    if (args.export_from or args.play_defaults) and not args.export:
        raise ValueError("--export-from and --play-defaults need --export PT")
    if args.export:
        parse_play_defaults(args.play_defaults)  # a bad option fails before hours of training
        check_writable(args.export, "--export")
    cfg = build_config(args)
    if args.resume:
        latest = checkpoints.load(Path(args.out) / "latest.pt", kind=KIND, game=GameSpec.parse(cfg.game).name)
        check_resumable(AlphaZeroConfig.from_dict(latest["config"]), cfg)  # a config clash is said first
        done = int(latest["step"])
        check_more_to_do(args.out, done, cfg.iterations, "--iterations", "iterations", "exporting" * bool(args.export))
    prepare_backend(cfg.backend, cfg.ray_address or None)
    t0 = time.perf_counter()
    evaluate = make_evaluator(cfg, args.out, progress=not args.no_progress)
    rows = train_run(cfg, args.out, resume=args.resume, progress=not args.no_progress, evaluate=evaluate)
    wall = time.perf_counter() - t0
    if args.export:
        src = args.export_from or Path(args.out) / "best.pt"
        print(
            f"exported: {export_network(src, args.export, GameSpec.parse(cfg.game).make(), args.play_defaults)} (from {src})"
        )
    trained = sum(1 for row in rows if row.get("iteration", 0) > 0)  # not the initial network's row (iteration 0)
    print(
        f"{trained} iteration{'s' if trained != 1 else ''} in {wall:.1f} s; best network: az:{Path(args.out) / 'best.pt'},sims={cfg.eval.sims or cfg.mcts.sims}"
    )
    return 0
