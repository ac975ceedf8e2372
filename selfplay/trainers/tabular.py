"""`selfplay train tabular`: MC, TD(0), n-step TD, TD(λ), SARSA, Q-learning; and the `tabular:PATH` agent.

Each method's run goes to OUT/<method>/: config.toml, metrics.jsonl (one exact evaluation
every --eval-every games, with the run's CPU seconds `cpu_s`), checkpoints/table-NNNNNNNN.npz
(the greedy table at each of those measurements) and table.npz (playable as `tabular:OUT/<method>/table.npz`);
one PNG compares the methods' learning curves. A method's folder that already holds a run
is refused before any method trains (choose another --out).
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from games import Game
from selfplay.agents import make_agent
from selfplay.commands.gamearg import add_game_argument
from training import config
from training.run import RunFolder, check_writable
from training.tabular.learn import METHODS, TabularConfig, config_dict, train
from training.tabular.plots import plot_curves
from training.tabular.table import save_table

NAMED_OPPONENTS = ("random", "minimax", "self")


def opponent_policy(spec: str, game: Game, seed: int) -> Any:
    """The names random, minimax and self as they are (training/tabular resolves them), or an agent's policy."""
    if spec in NAMED_OPPONENTS:
        return spec
    agent = make_agent(spec, game, seed)
    if getattr(agent, "policy", None) is None or agent.policy(game.initial_state()) is None:
        raise ValueError(
            f"opponent {spec!r} does not give its policy(state); use random, minimax, self or such an agent"
        )
    return agent.policy


def register(sub: argparse._SubParsersAction) -> None:
    """Add `train tabular`."""

    p = sub.add_parser(
        "tabular",
        help="model-free tabular learning: mc, td0, tdn, tdlambda, sarsa, qlearning",
        description="Learn a table from played games and measure it exactly every --eval-every games.",
        epilog=f"Config precedence: {config.PRECEDENCE}.",
    )
    add_game_argument(p, default="tictactoe")
    p.add_argument(
        "--method",
        default=None,
        help=f"one of {', '.join(METHODS)}; a comma-separated list; or 'all' (default from the config: qlearning)",
    )
    p.add_argument("--config", help="TOML file of TabularConfig fields (flags and --set override it)")
    p.add_argument("--opponent", help="random, minimax, self (self-play), or an agent spec with policy(state)")
    p.add_argument("--alpha", help="step size, or 1/n for the sample average (default 0.1)")
    p.add_argument("--symmetry", action="store_true", default=None, help="learn over symmetry classes")
    config.add_flags(p, TabularConfig, also=("method", "opponent", "alpha", "symmetry"))
    config.add_set_option(p, "epsilon=0.2")
    p.add_argument("--max-states", type=int, default=200_000, help="refuse games with more positions (default 200000)")
    p.add_argument("--out", default=None, help="run folder (default runs/tabular-GAME)")
    p.add_argument("--plot", default=None, help="learning-curve PNG (default OUT/curves.png)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> dict[str, Any]:
    """TabularConfig fields, resolved in the order of config.PRECEDENCE (--alpha 1/n is 0)."""

    layers = [config.load_toml(args.config)] if args.config else []
    values = config.resolve(TabularConfig, layers, config.flag_values(args), args.set)
    if isinstance(values.get("alpha"), str):
        text = values["alpha"].strip()
        try:
            values["alpha"] = 0.0 if text == "1/n" else float(text)
        except ValueError:
            raise ValueError(f"--alpha must be a number or 1/n, got {text!r}") from None
    return values


def run(args: argparse.Namespace) -> int:
    """Train each requested method and write its run folder and the comparison plot."""
    from tqdm import tqdm

    game = args.game.make()
    values = build_config(args)
    method_text = values.pop("method", TabularConfig.method)
    methods = list(METHODS) if method_text == "all" else [m.strip() for m in method_text.split(",") if m.strip()]
    configs = [TabularConfig.from_dict({**values, "method": m}) for m in methods]
    for cfg in configs:
        cfg.check()
    out = Path(args.out or f"runs/tabular-{game.name}")
    folders = {cfg.method: RunFolder(out / cfg.method, marker="table.npz") for cfg in configs}
    for folder in folders.values():  # refuse before any method trains or writes
        folder.check(resume=False, resumable=False)
    check_writable(args.plot or out / "curves.png", "--plot", make_parents=True)
    opponent_spec = configs[0].opponent
    opponent = opponent_policy(opponent_spec, game, configs[0].seed)
    curves = {}
    bar = tqdm(total=sum(c.games for c in configs), disable=args.no_progress, unit="game")
    for cfg in configs:
        with _removed_on_error(folders[cfg.method].path):
            result = _train_method(args, game, cfg, folders[cfg.method], opponent, opponent_spec, bar)
        curves[cfg.method] = result.curve
    bar.close()
    title = f"{game.name}, tabular learners vs {opponent_spec}"
    plot = plot_curves(args.plot or out / "curves.png", curves, title, reference=result.reference)
    print(f"learning curves: {plot}")
    return 0


@contextlib.contextmanager
def _removed_on_error(path: Path) -> Iterator[None]:
    """Remove what a method's run wrote to `path` (and the folders made for it) if the run fails with an error.

    A tabular run cannot be resumed, so a failed one is of no use, and it would block the next try at --out.
    """
    made = [p for p in (path, *path.parents) if not p.exists()]
    before = {p.name for p in path.iterdir()} if path.is_dir() else set()
    try:
        yield
    except Exception:
        if path.is_dir():
            for p in path.iterdir():
                if p.name not in before:
                    shutil.rmtree(p) if p.is_dir() else p.unlink()
        for p in made:  # innermost first
            with contextlib.suppress(OSError):
                p.rmdir()
        raise


def _train_method(
    args: argparse.Namespace, game: Game, cfg: Any, folder: RunFolder, opponent: Any, opponent_spec: str, bar: Any
) -> Any:
    """Train one method into its folder, write its table, print its line; the training result."""
    from tqdm import tqdm

    folder = folder.open(resume=False, resumable=False)
    folder.write_config(config.to_toml(config_dict(cfg)))
    bar.set_description(cfg.method)

    def progress(n: int, row: dict | None) -> None:
        bar.update(n)
        if row:
            bar.set_postfix(optimal=f"{row['optimal_fraction']:.3f}", vs_random=f"{row['random_win']:.3f}")

    def snapshot(games_done: int, space: Any, q: Any, folder: Any = folder, cfg: Any = cfg) -> None:
        folder.checkpoints.mkdir(exist_ok=True)
        meta = {"method": cfg.method, "config": config_dict(cfg), "games": games_done, "opponent": opponent_spec}
        save_table(folder.checkpoints / f"table-{games_done:08d}.npz", space, q, meta)

    t0 = time.perf_counter()
    result = train(
        game,
        cfg,
        opponent=None if isinstance(opponent, str) else opponent,
        metrics_path=folder.metrics,
        progress=progress,
        max_states=args.max_states,
        snapshot=snapshot,
    )
    wall = time.perf_counter() - t0
    last = result.curve[-1]
    meta = {"method": cfg.method, "config": config_dict(cfg), "final": last, "opponent": opponent_spec}
    table = save_table(folder.marker, result.space, result.q, meta)
    tqdm.write(
        f"{cfg.method:<9} {cfg.games} games vs {opponent_spec} in {wall:.1f} s ({cfg.games / wall:,.0f} games/s): "
        f"optimal {last['optimal_fraction']:.3f}; vs random W/D/L {last['random_win']:.3f}/{last['random_draw']:.3f}/"
        f"{last['random_loss']:.3f}; vs minimax W/D/L {last['minimax_win']:.3f}/{last['minimax_draw']:.3f}/"
        f"{last['minimax_loss']:.3f}  -> tabular:{table}"
    )
    return result
