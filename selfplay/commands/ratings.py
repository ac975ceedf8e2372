"""`selfplay ratings`: Elo ratings with 95 % intervals from every stored game, and a plot over time.

`--pairs --luck [--luck-agent SPEC]` adds, per backgammon pair, the luck-adjusted ppg (match share in matches) with
its standard error beside the raw one (selfplay/arena/luck.py); the luck is cached in the database (schema v5).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from tqdm import tqdm

from games.spec import GameSpec
from selfplay.agents import AgentSpec
from selfplay.arena import ratings
from selfplay.arena.evaluate import format_head_to_head, head_to_head
from selfplay.arena.luck import (
    DEFAULT_AGENT,
    format_luck,
    is_backgammon,
    luck_head_to_head,
    make_evaluator,
    stored_lucks,
)
from selfplay.arena.store import Store, StoredGame
from selfplay.commands.gamearg import add_game_argument
from training.run import check_writable


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `ratings` sub-command."""
    p = sub.add_parser("ratings", help="Elo ratings (Bradley-Terry, 95%% intervals) from the arena database")
    add_game_argument(p, what="only this game and its options (default: every game in the database)")
    p.add_argument("--db", default="arena.sqlite", help="arena database (default arena.sqlite)")
    p.add_argument("--anchor", default=None, help="the agent rated 0 (default random; else the first by name)")
    p.add_argument(
        "--exclude-crashes",
        action="store_true",
        help="leave out games an agent forfeited by raising an error (a bug in code, not a move or time loss)",
    )
    p.add_argument("--first-move-advantage", action="store_true", help="fit a first-player advantage too")
    p.add_argument(
        "--pairs",
        action="store_true",
        help="also print each pair of agents' head-to-head result: W/D/L, win %%, points per game ± error",
    )
    p.add_argument(
        "--luck",
        action="store_true",
        help="with --pairs: each backgammon pair's luck-adjusted ppg (match share in matches) ± error beside the raw"
        " one; the luck of each game is computed once and cached in the database (which is written: schema v5)",
    )
    p.add_argument(
        "--luck-agent",
        default=None,
        metavar="SPEC",
        help=f"the reference evaluator of the luck (default {DEFAULT_AGENT}; its static values where it has them)",
    )
    p.add_argument("--plot", metavar="PNG", help="draw each agent's rating over time (needs --game)")
    p.add_argument(
        "--only",
        nargs="+",
        metavar="PATTERN",
        help="list and draw only the agents matching these globs, e.g. 'alphabeta*' '*iter-0050*' (ratings still use every game)",
    )
    p.set_defaults(func=run)


def check_plot_path(path: str) -> None:
    """ValueError unless `path` names a file whose folder exists (nothing is created to find out)."""
    target = Path(path)
    if target.is_dir():
        raise ValueError(f"--plot {path} is a directory; give a file name such as {target / 'ratings.png'}")
    if not target.parent.is_dir():
        raise ValueError(f"--plot {path}: the folder {target.parent} does not exist")
    check_writable(path, "--plot")  # before any game is played or rated


def check_luck_flags(args: argparse.Namespace) -> None:
    """ValueError with one line for --luck and --luck-agent given without what they need."""
    if args.luck_agent is not None and not args.luck:
        raise ValueError("--luck-agent needs --luck")
    if args.luck and not args.pairs:
        raise ValueError("--luck needs --pairs (it adds to the head-to-head table)")
    if args.luck and args.game and not is_backgammon(str(args.game)):
        raise ValueError(f"--luck is for backgammon; --game is {args.game}")
    if args.luck:
        AgentSpec.parse(args.luck_agent or DEFAULT_AGENT)  # a malformed spec, before any game is read


def luck_table(db: str, name: str, stored: list[StoredGame], spec: str) -> str:
    """The luck-adjusted head-to-head lines of one game's stored games (luck valued where the cache lacks it)."""
    evaluator = make_evaluator(spec, GameSpec.parse(name).make())
    writable = os.access(db, os.W_OK) and os.access(Path(db).resolve().parent, os.W_OK)
    if not writable:
        print(f"(luck not cached: {db} is read-only)", file=sys.stderr)
    with tqdm(desc=f"luck by {spec}", unit="game", leave=False, disable=None) as bar:  # None: a terminal's only
        lucks = stored_lucks(evaluator, stored, db if writable else None, bar.update, lambda n: bar.reset(total=n))
    return format_luck(luck_head_to_head(stored, lucks), evaluator.identity or spec)


def run(args: argparse.Namespace) -> int:
    """Print one table per game."""
    if not Path(args.db).is_file():
        raise ValueError(f"no arena database at {args.db} (run `selfplay arena` first)")
    check_luck_flags(args)
    if args.plot and not args.game:
        raise ValueError("--plot needs --game")
    if args.plot:
        check_plot_path(args.plot)
    with Store(args.db, readonly=True) as store:
        names = [str(args.game)] if args.game else store.game_names()
        if not names or (args.game and not store.games(game=names[0])):
            raise ValueError(f"{args.db} has no games{' of ' + names[0] if args.game else ''}")
        for i, name in enumerate(names):
            stored = [g for g in store.games(game=name) if not (args.exclude_crashes and g.forfeit_kind == "crash")]
            agents = sorted({a for g in stored for a in g.agents})
            anchor = args.anchor or "random"
            if args.anchor is not None and args.anchor not in agents:
                raise ValueError(
                    f"--anchor {args.anchor!r} is not an agent of {name} in {args.db}; agents: {', '.join(agents)}"
                )
            table = ratings.fit(
                store, name, anchor=anchor, first_move_advantage=args.first_move_advantage, games=stored
            )
            if i:
                print()
            print(f"{name}: {sum(r.games for r in table.ratings) // 2} games")
            if args.only and not any(ratings.matches(r.agent, args.only) for r in table.ratings):
                raise ValueError(f"no agent of {name} matches --only {' '.join(args.only)}")
            print(ratings.format_table(table, args.only))
            if args.pairs:
                shown = {
                    k: t
                    for k, t in head_to_head(stored).items()
                    if ratings.matches(k[0], args.only) or ratings.matches(k[1], args.only)
                }
                print(format_head_to_head(shown))
                if args.luck and is_backgammon(name):
                    kept = [g for g in stored if any(ratings.matches(a, args.only) for a in g.agents)]
                    print(luck_table(args.db, name, kept, args.luck_agent or DEFAULT_AGENT))
        if args.plot:
            ratings.plot_history(store, str(args.game), args.plot, anchor=table.anchor, only=args.only, games=stored)
            print(f"plot: {args.plot}")
    return 0
