"""`selfplay train muzero`: the Stochastic MuZero loop (training/muzero/), rated in the arena.

    selfplay train muzero --game tictactoe --out runs/mz-ttt
    selfplay train muzero --game backgammon --out runs/mz-bg --set mcts.sims=32 --resume
    selfplay arena --game tictactoe --agents muzero:runs/mz-ttt/best.pt minimax

Without --config the game's configs/muzero-<game>.toml is used (the dataclass defaults if there is
none); --resume continues the run in --out from its last finished iteration, from its saved config
(a --config file, flags and --set lay over it).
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
from training.muzero.agent import agent_spec
from training.muzero.config import MuZeroConfig, check_resumable
from training.muzero.loop import KIND, train_run
from training.run import RunFolder, check_more_to_do

REPO = Path(__file__).resolve().parents[2]


def default_config(game: str) -> Path | None:
    """configs/muzero-<game>.toml (in the working folder or the repository), if there is one."""
    for root in (Path.cwd(), REPO):
        path = root / "configs" / f"muzero-{game}.toml"
        if path.is_file():
            return path
    return None


def register(sub: argparse._SubParsersAction) -> None:
    """Add `train muzero`."""
    p = sub.add_parser(
        "muzero",
        help="Stochastic MuZero: learned model with afterstates and chance codes, MCTS over it",
        description="Self-play -> train (K-step unroll) -> evaluate iterations into --out; resumable with --resume.",
        epilog=f"Config precedence: {config.PRECEDENCE} (section fields: --set section.field=value).",
    )
    add_game_argument(
        p,
        type=spec_text_game_type,
        what="game (default: the config's, else tictactoe; a bare name keeps the config's options)",
    )
    p.add_argument("--out", required=True, help="run folder, e.g. runs/mz-ttt")
    p.add_argument("--config", default=None, help="TOML config (default configs/muzero-GAME.toml)")
    config.add_flags(p, MuZeroConfig, skip=("game",))
    config.add_set_option(p, "mcts.sims=25")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last finished iteration")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> MuZeroConfig:
    """The run's MuZeroConfig, resolved in the order of config.PRECEDENCE; checked."""
    return searchers.build_config(args, MuZeroConfig, default_config)


def make_evaluator(cfg: MuZeroConfig, out: str | Path, progress: bool = True) -> Any:
    """The arena evaluator of a run: `muzero:PATH,sims=eval.sims` agents, games in eval.db (default OUT/arena.sqlite)."""
    e, out = cfg.eval, Path(out)
    who = "bare prior (argmax)" if e.sims == 0 else f"model + MCTS, {e.sims} simulations"
    return ArenaEvaluator(
        GameSpec.parse(cfg.game), lambda path: agent_spec(path, e.sims), db=Path(e.db) if e.db else out / "arena.sqlite",
        checkpoints=out / "checkpoints", plot=out / "elo.png", title=f"{cfg.game}: Stochastic MuZero run {out.name}",
        label=f"{who}, each iteration", xlabel="iteration", openings=e.openings, workers=e.workers, progress=progress,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Train, print one line per iteration, and say where the model is."""
    RunFolder(args.out).check(args.resume)  # before anything is written
    cfg = build_config(args)
    if args.resume:
        latest = checkpoints.load(Path(args.out) / "latest.pt", kind=KIND, game=GameSpec.parse(cfg.game).name)
        check_resumable(MuZeroConfig.from_dict(latest["config"]), cfg)  # a config clash is said first
        check_more_to_do(args.out, int(latest["step"]), cfg.iterations, "--iterations", "iterations")
    t0 = time.perf_counter()
    evaluate = make_evaluator(cfg, args.out, progress=not args.no_progress)
    rows = train_run(cfg, args.out, resume=args.resume, progress=not args.no_progress, evaluate=evaluate)
    trained = sum(1 for row in rows if row.get("iteration", 0) > 0)
    print(
        f"{trained} iteration{'s' if trained != 1 else ''} in {time.perf_counter() - t0:.1f} s; "
        f"model: muzero:{Path(args.out) / 'best.pt'},sims={cfg.eval.sims or cfg.mcts.sims}"
    )
    return 0
