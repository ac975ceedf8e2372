"""`selfplay train dqn|reinforce|ppo`: the deep-RL learners (training/dqn/, training/pg/), rated in the arena.

    selfplay train dqn --game tictactoe --out runs/dqn-ttt
    selfplay train ppo --game tictactoe --out runs/ppo-ttt --games 40000 --resume
    selfplay arena --game tictactoe --gauntlet dqn:runs/dqn-ttt/best.pt --agents minimax --games 200

Without --config the game's configs/LEARNER-GAME.toml is used (the dataclass defaults if there is
none); --resume continues the run in --out exactly from its last evaluation, from its saved
config (a --config file, flags and --set lay over it; --games is the new total). A run folder
holds config.toml, metrics.jsonl (one row per evaluation), checkpoints/iter-NNNNNNNN.pt,
latest.pt, best.pt, arena.sqlite (every evaluation game; --db names another) and elo.png.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from games.spec import GameSpec
from selfplay.arena.evaluate import ArenaEvaluator
from selfplay.commands.gamearg import add_game_argument, name_only_game_type
from training import checkpoints, config, dqn, pg
from training.dqn import DQNConfig
from training.dqn.config import check_resumable as dqn_resumable
from training.pg import PGConfig
from training.pg.config import check_resumable as pg_resumable
from training.run import RunFolder, check_more_to_do, check_writable

REPO = Path(__file__).resolve().parents[2]

# learner (also the agent kind and the checkpoint kind) -> its help line
LEARNERS = {
    "dqn": "DQN self-play: masked Q, negamax n-step targets, double Q, dueling head, prioritised replay",
    "reinforce": "REINFORCE with a learned baseline, self-play against the current net and a league of snapshots",
    "ppo": "PPO: clipped objective, GAE, entropy bonus; self-play against the current net and a league of snapshots",
}


def config_class(learner: str) -> type:
    """DQNConfig or PGConfig."""
    if learner == "dqn":
        return DQNConfig

    return PGConfig


def default_config(learner: str, game: str) -> Path | None:
    """configs/LEARNER-GAME.toml (in the working folder or the repository), if there is one."""
    for root in (Path.cwd(), REPO):
        path = root / "configs" / f"{learner}-{game}.toml"
        if path.is_file():
            return path
    return None


def register(sub: argparse._SubParsersAction) -> None:
    """Add `train dqn`, `train reinforce` and `train ppo`."""
    for learner, text in LEARNERS.items():
        cls = config_class(learner)
        docs = config.field_docs(cls)
        p = sub.add_parser(
            learner, help=text, description=f"{text}. Evaluated in the arena every eval_every games; resumable.",
            epilog=f"Config precedence: {config.PRECEDENCE}. Example: --set 'eval_opponents=[\"minimax\"]'.",
        )  # fmt: skip
        add_game_argument(p, type=name_only_game_type(learner), what="game (default: the config's, else tictactoe)")
        p.add_argument("--out", required=True, help="run folder, e.g. runs/" + learner + "-ttt")
        p.add_argument("--config", default=None, help=f"TOML config (default configs/{learner}-GAME.toml)")
        p.add_argument("--hidden", type=config.widths, help="hidden widths, e.g. 128,128")
        p.add_argument(
            "--eval-opponents", type=lambda s: [x for x in s.split(";") if x],
            help=f"{docs['eval_opponents']}, ';'-separated",
        )  # fmt: skip
        skip = ("game", "algorithm")
        config.add_flags(p, cls, skip=skip, also=("hidden", "eval_opponents"))
        config.add_set_option(p, "lr=0.0005")
        p.add_argument(
            "--resume", action="store_true", help="continue OUT/latest.pt exactly (--games is the new total)"
        )
        p.add_argument("--db", default=None, help="arena database for the evaluation games (default OUT/arena.sqlite)")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.set_defaults(func=run, learner=learner)


def build_config(args: argparse.Namespace) -> Any:
    """The run's config, resolved in the order of config.PRECEDENCE; checked."""
    cls = config_class(args.learner)
    saved = Path(args.out) / "config.toml"
    resuming = args.resume and saved.is_file()
    layers = [config.load_toml(saved)] if resuming else []
    path = args.config or (None if resuming else default_config(args.learner, args.game or "tictactoe"))
    if path is not None:
        layers.append(config.load_toml(path))
        if args.game and args.config and layers[-1].get("game", cls.game) != args.game:
            raise ValueError(f"{args.config} is a config for {layers[-1].get('game')!r}, not --game {args.game!r}")
    flags = config.flag_values(args)
    if args.game and not resuming:
        flags["game"] = args.game
    if args.learner != "dqn":
        flags["algorithm"] = args.learner
    cfg = cls.from_dict(config.resolve(cls, layers, flags, args.set))
    if args.game and cfg.game != args.game:
        raise ValueError(f"the run in {args.out} is for {cfg.game!r}, not --game {args.game!r}")
    cfg.check()
    return cfg


def make_evaluator(learner: str, cfg: Any, out: Path, db: str | Path | None, progress: bool = True) -> Any:
    """The arena evaluator of a run: its checkpoints as `LEARNER:PATH` (greedy), games in `db` (default OUT/arena.sqlite)."""

    return ArenaEvaluator(
        GameSpec.parse(cfg.game), lambda path: f"{learner}:{path.as_posix()}", db=db or out / "arena.sqlite",
        checkpoints=out / "checkpoints", plot=out / "elo.png", title=f"{cfg.game}: {learner} run {out.name}",
        label=f"{learner} (greedy)", xlabel="games", progress=progress, luck=cfg.eval_luck or None,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Train (or resume) one run, with a tqdm bar of games and a line per evaluation."""
    from tqdm import tqdm

    train = dqn.train if args.learner == "dqn" else pg.train

    out = Path(args.out)
    RunFolder(out).check(args.resume)  # before anything is written
    if args.db:
        check_writable(args.db, "--db")
    cfg = build_config(args)
    kind = args.learner
    latest = checkpoints.load(out / "latest.pt", kind=kind, game=cfg.game) if args.resume else None
    start = int(latest["step"]) if latest is not None else 0
    if latest is not None:
        (dqn_resumable if kind == "dqn" else pg_resumable)(latest["config"], cfg)  # a config clash is said first
        check_more_to_do(out, start, cfg.games, "--games", "games")
    bar = tqdm(total=cfg.games, initial=min(start, cfg.games), disable=args.no_progress, unit="game", smoothing=0.05)

    def progress(n: int, row: dict | None) -> None:
        bar.update(n)
        if row:
            post = {k.removesuffix("_score"): f"{v:.3f}" for k, v in row.items() if k.endswith("_score")}
            if "argmax_optimal" in row:
                post["optimal"] = f"{100 * row['argmax_optimal']:.1f}%"
            bar.set_postfix(post)
            tqdm.write(json.dumps(row))

    t0 = time.perf_counter()
    evaluate = make_evaluator(kind, cfg, out, args.db, progress=not args.no_progress)
    last = train(cfg, out, resume=args.resume, evaluate=evaluate, progress=progress)
    bar.close()
    print(f"{cfg.game}: {last['games']} games in {time.perf_counter() - t0:.1f} s -> "
          f"{kind}:{out / 'latest.pt'} (best: {kind}:{out / 'best.pt'})")  # fmt: skip
    return 0
