"""`selfplay train td` and `selfplay train td-distill`: TD(λ) self-play over afterstates (training/td/), rated in the arena.

A run folder holds config.toml, metrics.jsonl (one evaluation row every eval_every games),
checkpoints/iter-NNNNNNNN.pt (the network evaluated at that row), latest.pt (everything to
resume exactly), best.pt (the best-scoring evaluated network), elo.png, and arena.sqlite with
every evaluation game (--db names another database), so `selfplay ratings` shows the run's Elo.

`--config RECIPE` (a TOML file with [[phase]] tables, e.g. configs/td-backgammon-recipe.toml, the recipe that
made td:builtin) runs a recipe instead (training/td/recipe.py): its TD(λ) phases, the 1-ply distillation, the
export with play defaults (RUN/td-recipe.pt) and the final matches, in one resumable run; `--games N` stops the
training at N games (a chunk), `--resume` goes on, `--set` adds overrides to every phase, and the learning curve
goes to RUN/recipe.png (`--plot PNG`; `--plot-only` draws it from what the run has and runs nothing).

`selfplay train td-distill --init PT --out PT ...` (training/td/distill.py) fits one network's 0-ply outputs to
its own 1-ply values, the recipe's distillation as a standalone experiment: rounds of fresh positions, or one set
of targets (made here or `--load-targets`, saved with `--save-targets`) fitted at each `--fits ALPHA:EPOCHS`.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from games import Game
from games.agent import Number
from games.spec import GameSpec
from selfplay.arena.evaluate import ArenaEvaluator
from selfplay.commands import arena
from selfplay.commands.gamearg import add_game_argument
from training import checkpoints, config
from training.parallel import prepare_backend
from training.run import RunFolder, check_more_to_do, check_writable
from training.td import (
    KIND,
    TDConfig,
    ensemble_networks,
    export_network,
    field_docs,
    label,
    load_checkpoint,
    train,
)
from training.td import recipe as rc
from training.td.distill import (
    OPTIMIZERS,
    distill,
    fit_targets,
    load_targets,
    make_targets,
    network_game,
    parse_fits,
    save_targets,
    write_network,
)
from training.threads import single_threaded

EPILOG = f"Config precedence: {config.PRECEDENCE} (--init: the network's own config in the saved one's place)."


def register(sub: argparse._SubParsersAction) -> None:
    """Add `train td`."""
    docs = field_docs()
    p = sub.add_parser(
        "td",
        help="TD(lambda) self-play over afterstates (TD-Gammon style)",
        description="Train a value network by TD(lambda) self-play; evaluate in the arena every eval_every games.",
        epilog=EPILOG + ' Example: --games 2000 --set \'eval_opponents=["minimax", "random"]\'.',
    )
    add_game_argument(p, default="backgammon")
    p.add_argument("--out", default=None, help="run folder (default runs/td-GAME; with a recipe runs/td-recipe)")
    p.add_argument(
        "--config",
        help="TOML file of TDConfig fields (flags and --set override it), or a recipe of phases, distillation and "
        "export run as one resumable run (e.g. configs/td-backgammon-recipe.toml: the recipe of td:builtin)",
    )
    p.add_argument("--hidden", type=config.widths, help="hidden widths, e.g. 80 or 80,40")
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
    p.add_argument(
        "--plot", metavar="PNG", default=None, help="with a recipe: the learning curve (default OUT/recipe.png)"
    )
    p.add_argument("--plot-only", action="store_true", help="with a recipe: draw the curve from the run, run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    register_distill(sub)


def _weights(text: str) -> list[float]:
    try:
        return [Number(float, low=0)(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers such as 0.5,0.5, got {text!r}") from None


def run_folder(args: argparse.Namespace) -> Path:
    """The run folder: --out, or runs/td-GAME."""
    return Path(args.out or f"runs/td-{args.game.name}")


def build_config(args: argparse.Namespace) -> dict[str, Any]:
    """TDConfig fields, resolved in the order of config.PRECEDENCE."""
    saved = run_folder(args) / "config.toml"
    layers = [config.load_toml(saved)] if args.resume and saved.is_file() else []
    if args.init:
        layers.append(dict(checkpoints.load(args.init, kind=KIND).get("config") or {}))
    if args.config:
        layers.append(config.load_toml(args.config))
    return config.resolve(TDConfig, layers, config.flag_values(args), args.set)


def make_evaluator(game: Game, cfg: Any, out: Path, db: str | Path | None, progress: bool = True) -> Any:
    """The arena evaluator of a TD run: its checkpoints as `td:PATH[,ply=1]`, games in `db` (default OUT/arena.sqlite)."""
    ply = ",ply=1" if cfg.eval_ply else ""
    return ArenaEvaluator(
        GameSpec.of(game), lambda path: f"td:{path}{ply}", db=db or out / "arena.sqlite", checkpoints=out / "checkpoints",
        plot=out / "elo.png", title=f"{game.name}: TD run {out.name}", label=f"td network{ply and ', 1-ply'}",
        xlabel="games", progress=progress, backend=cfg.backend, ray_address=cfg.ray_address or None,
        luck=cfg.eval_luck or None,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Train (or resume) one run, with a tqdm bar of games, games/s and the latest evaluation."""
    single_threaded()
    if args.config and rc.is_recipe(args.config):
        return run_recipe(args)
    if args.plot or args.plot_only:
        raise ValueError("--plot and --plot-only draw a recipe's curve: give --config RECIPE (a file with [[phase]]s)")
    game = args.game.make()
    if args.ensemble or args.ensemble_weights:
        return write_ensemble(args, game)
    out = run_folder(args)
    if args.init and args.resume:
        raise ValueError("--init starts a new run from a network; --resume continues OUT's: give one of them")
    if (args.export_from or args.play_defaults) and not args.export:
        raise ValueError("--export-from and --play-defaults need --export PT")
    RunFolder(out).check(args.resume)  # before anything is written
    for flag, path in (("--db", args.db), ("--export", args.export)):
        if path:
            check_writable(path, flag)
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
        check_more_to_do(out, start, cfg.games, "--games", "games", "exporting" if args.export else "")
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
    if not args.ensemble:
        raise ValueError("--ensemble-weights needs --ensemble PT PT ...")
    if not args.export or args.resume or args.init or args.export_from:
        raise ValueError(
            "--ensemble writes a network from others: give --export PT, and not --resume, --init or --export-from"
        )
    path = ensemble_networks(args.ensemble, args.export, game, args.play_defaults, args.ensemble_weights)
    print(f"exported: {path} (an ensemble of {', '.join(args.ensemble)})")
    return 0


def run_recipe(args: argparse.Namespace) -> int:
    """`--config RECIPE`: the recipe's steps that are not done yet (training/td/recipe.py), then its curve."""
    recipe = rc.load_recipe(args.config)
    others = [f"--{k.replace('_', '-')}" for k in sorted(set(config.flag_values(args)) - {"games"})]
    named = {"--init": args.init, "--export": args.export, "--export-from": args.export_from,
             "--play-defaults": args.play_defaults, "--ensemble": args.ensemble,
             "--ensemble-weights": args.ensemble_weights}  # fmt: skip
    others += [flag for flag, value in named.items() if value]
    if others:
        raise ValueError(f"{', '.join(others)}: a recipe ({args.config}) names its own steps; give config fields "
                         "with --set (every phase), --games N to stop the training at N games")  # fmt: skip
    out = Path(args.out or "runs/td-recipe")
    curve = Path(args.plot) if args.plot else out / rc.CURVE
    if not args.plot_only:
        if args.games is not None and args.games < 1:
            raise ValueError(f"--games {args.games}: give a positive game count (where the training stops)")
        last = recipe.phases[-1].games
        total = last if args.games is None else min(last, args.games)
        done = rc.games_done(out) if args.resume and (out / "latest.pt").exists() else 0
        bar = tqdm(total=total, initial=min(done, total), disable=args.no_progress, unit="game", smoothing=0.05)

        def progress(n: int, row: dict | None) -> None:
            bar.update(n)
            if row:
                bar.set_postfix({k.removesuffix("_score"): f"{v:.3f}" for k, v in row.items() if k.endswith("_score")})
                tqdm.write(json.dumps(row))

        def evaluator_for(game: Game, cfg: Any, run: Path) -> Any:
            return make_evaluator(game, cfg, run, args.db, progress=not args.no_progress)

        try:
            product = rc.run_recipe(recipe, out, resume=args.resume, until=args.games, sets=args.set,
                                    evaluator_for=evaluator_for, play_matches=play_gauntlet, progress=progress,
                                    log=tqdm.write)  # fmt: skip
        finally:
            bar.close()
        if product is None:
            print(f"trained to {rc.games_done(out)} games; run again with --resume (and a larger --games, or none) "
                  "to go on")  # fmt: skip
        else:
            print(f"td:{product} plays as td:builtin would with this network")
    drawn = rc.plot(recipe, out, curve)
    print(f"curve: {drawn}" if drawn else "no evaluated checkpoint yet: no curve")
    return 0


def play_gauntlet(
    game: str, agent: str, opponents: list[str], games: int, db: Path, workers: int, resume: bool
) -> None:
    """`selfplay arena --gauntlet AGENT --agents OPPONENTS ...` into `db`: a recipe's final matches."""
    argv = ["arena", "run", "--game", game, "--gauntlet", agent, "--agents", *opponents, "--games", str(games),
            "--db", str(db), "--no-progress", "--workers", str(workers), *(["--resume"] if resume else [])]  # fmt: skip
    parser = argparse.ArgumentParser(prog="selfplay")
    arena.register(parser.add_subparsers())
    arena_args = parser.parse_args(argv)
    arena_args.func(arena_args)


# -- selfplay train td-distill ------------------------------------------------------------------------------------


def register_distill(sub: argparse._SubParsersAction) -> None:
    """Add `train td-distill`."""
    p = sub.add_parser(
        "td-distill",
        help="fit a td network's 0-ply outputs to its own 1-ply values (its search distilled into it)",
        description="Each round samples --positions afterstates from the network's own greedy self-play, values "
        "each by 1-ply lookahead (every output its own target, exact at finished games and in the bear-off database "
        "unless --no-exact) and fits the network to them (--epochs passes of minibatch SGD at --alpha per position); "
        "the written network keeps its config, game count and play defaults. --fits A:E,A:E,... (one round) samples "
        "and values the positions once, then fits a fresh copy of the network for each alpha:epochs pair, writing "
        "OUT with -aA-eE before its suffix; --save-targets / --load-targets keep and reuse the targets (several "
        "files are joined), so processes can value positions side by side. --candidates K --within D: each turn "
        "gives its K best afterstates at 0-ply within D of the best, not only the chosen one; --centred fits only "
        "the differences within each turn (with --optimizer adam). The recipe that made td:builtin "
        "(configs/td-backgammon-recipe.toml, [distill]) runs this as one of its steps.",
        epilog="Example (the recipe's distillation, by hand): td-distill --init RUN/checkpoints/iter-00400000.pt "
        "--out D.pt --positions 60000 --seed 31 --candidates 4 --within 0.1 --targets-only --save-targets t31.npz "
        "(and --seed 32), then td-distill --init ... --out D.pt --load-targets t31.npz t32.npz --candidates 4 "
        "--within 0.1 --centred --optimizer adam --batch 256 --fits 0.001:200 (writes D-a0.001-e200.pt).",
    )
    p.add_argument("--init", required=True, help="a td network (checkpoint or export)")
    p.add_argument("--out", default=None, help="where to write the distilled network (not with --targets-only)")
    p.add_argument("--game", default=None, help="game spec (default: the network's own, e.g. backgammon,features=hand)")
    p.add_argument("--positions", type=int, default=20000, help="positions per round (default 20000)")
    p.add_argument("--rounds", type=int, default=1, help="rounds of fresh positions, each fitted (default 1)")
    p.add_argument("--epochs", type=int, default=3, help="passes over a round's positions (default 3)")
    p.add_argument(
        "--alpha", type=Number(float, above=0).flag(), default=0.01, help="step size per position (default 0.01)"
    )
    p.add_argument("--seed", type=int, default=0, help="self-play seed of the positions (default 0)")
    p.add_argument("--no-exact", action="store_true", help="no bear-off database values in the targets")
    p.add_argument("--fits", default=None, help="one round's positions fitted at each ALPHA:EPOCHS, e.g. 0.01:3,0.05:5")
    p.add_argument("--fit-seed", type=int, default=0, help="with --fits: the shuffle's seed")
    p.add_argument(
        "--candidates", type=int, default=1, help="afterstates kept per self-play turn (the best K at 0-ply)"
    )
    p.add_argument(
        "--within",
        type=Number(float, low=0).flag(),
        default=0.0,
        help="with --candidates: only those within this equity of the best",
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
        "--holdout",
        type=Number(float, low=0, below=1).flag(),
        default=0.05,
        help="with --fits: the share of positions kept out of the fit",
    )
    p.add_argument("--centred", action="store_true", help="fit only the differences within each turn")
    p.add_argument(
        "--optimizer", choices=sorted(OPTIMIZERS), default="sgd", help="sgd: alpha per position; adam: its step size"
    )
    p.add_argument("--batch", type=int, default=32, help="positions per minibatch (default 32)")
    p.set_defaults(func=run_distill)


def run_distill(args: argparse.Namespace) -> int:
    """Distil, print each round's (or fit's) loss and time, write --out."""
    if args.candidates < 1 or args.within < 0:
        raise ValueError(f"--candidates {args.candidates} --within {args.within}: give K >= 1 and D >= 0")
    if args.batch < 1:
        raise ValueError(f"--batch {args.batch}: give a positive count")
    if not 0 <= args.holdout < 1:
        raise ValueError(f"--holdout {args.holdout}: give a share in [0, 1)")
    if args.targets_only and not args.save_targets:
        raise ValueError("--targets-only: give --save-targets FILE.npz, where the targets go")
    if args.targets_only and args.load_targets:
        raise ValueError("--targets-only writes new targets; --load-targets reads saved ones: give one of them")
    if not args.targets_only and not args.out:
        raise ValueError(
            "give --out FILE.pt, where the distilled network goes (or --targets-only --save-targets FILE.npz)"
        )
    for flag, path in (("--out", args.out), ("--save-targets", args.save_targets)):
        if path:
            check_writable(path, flag)
    fits = parse_fits(args.fits) if args.fits else []
    if fits is None:
        raise ValueError(f"--fits {args.fits!r}: give ALPHA:EPOCHS pairs, comma-separated, e.g. 0.01:3,0.05:5")
    single_threaded()
    game = network_game(args.init, args.game)
    net, head, cfg, payload = load_checkpoint(args.init, game)
    t0 = time.perf_counter()
    if args.fits or args.targets_only:
        if args.load_targets:
            targets = load_targets(args.load_targets, net.sizes[0], head.n)
            print(f"{len(targets.x)} positions loaded")
        else:
            targets = make_targets(game, net, head, args.positions, args.seed, not args.no_exact, args.candidates,
                                   args.within)  # fmt: skip
            turns = int(targets.turn.max()) + 1 if len(targets.turn) else 0
            print(f"{len(targets.x)} positions of {turns} turns sampled and valued in {time.perf_counter() - t0:.0f} s")
            if args.save_targets:
                save_targets(args.save_targets, targets)
                if args.targets_only:
                    print(f"wrote {args.save_targets}")
                    return 0
        fit_targets(args.init, game, targets, fits, args.out, args.fit_seed, args.holdout, args.centred,
                    args.optimizer, args.batch)  # fmt: skip
        return 0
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
    print(f"wrote {write_network(Path(args.out), net, game, cfg, payload)}")
    return 0
