"""`selfplay analyze FILE | --db DB --game-id N`: every move scored by a strong agent, errors marked, the curve drawn.

Reads a tic-tac-toe record, a checkers PDN (every game in it), a backgammon record (what
`selfplay play`'s `save` writes) or a gnubg .mat file (every game of it), or one stored arena game; prints one line a move (ply, player,
move, best move, loss in the game's unit, mark) and a summary per player, or `--json` the same
as {"moves": [...], "summary": {...}}; `--plot PNG` (or `--out REPORT`, beside it) draws the
value curve from player 0's view. Method, units and thresholds: docs/analysis.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from selfplay.analysis import format_json, format_text, read_records, stored_record
from selfplay.analysis.plot import plot_analysis
from selfplay.analysis.runner import analyse_record
from selfplay.commands.gamearg import add_game_argument
from training.run import atomic_write, check_writable


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `analyze` sub-command."""
    p = sub.add_parser("analyze", help="score every move of a game with a strong agent; mark the errors")
    p.add_argument("file", nargs="?", help="a game record: tic-tac-toe text, checkers PDN, backgammon record or .mat")
    add_game_argument(p, what="the record's game (default: read from it)")
    p.add_argument("--db", default=None, help="an arena database to take the game from (with --game-id)")
    p.add_argument("--game-id", type=int, default=None, help="the stored game's id (selfplay arena export lists them)")
    p.add_argument(
        "--agent",
        default=None,
        help="the analysing agent's spec (default: minimax; alphabeta:depth=8; gnubg:ply=2 where installed,"
        " else td:builtin,ply=1)",
    )
    p.add_argument(
        "--luck-agent",
        default=None,
        help="backgammon: the agent that values rolls (default gnubg:ply=0, else td:builtin)",
    )
    p.add_argument("--out", default=None, help="write the report here (and the curve beside it as .png)")
    p.add_argument("--plot", default=None, help="write the value curve to this PNG")
    p.add_argument("--json", action="store_true", help="print the per-move table and summary as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def plot_paths(base: Path, n: int) -> list[Path]:
    """One PNG per game: base itself for one game, base-game1.png, ... for several."""
    if n == 1:
        return [base]
    return [base.with_name(f"{base.stem}-game{i}{base.suffix or '.png'}") for i in range(1, n + 1)]


def run(args: argparse.Namespace) -> int:
    """Read, analyse, print or write the report and the curve."""

    if (args.file is None) == (args.db is None):
        raise ValueError("give a record FILE or --db DB --game-id N (one of the two)")
    if args.db is not None:
        if args.game_id is None:
            raise ValueError("--db needs --game-id N: the stored game to analyse")
        records = [stored_record(args.db, args.game_id)]
    else:
        if args.game_id is not None:
            raise ValueError("--game-id goes with --db DB")
        records = read_records(args.file, args.game)
    if not any(r.actions for r in records):
        raise ValueError(f"{records[0].label}: the record has no moves to analyse")
    out = Path(args.out) if args.out else None
    plot = Path(args.plot) if args.plot else (out.with_suffix(".png") if out is not None else None)
    for target, flag in ((out, "--out"), (plot, "--plot" if args.plot else "--out")):
        if target is not None:
            check_writable(target, flag)  # before the analysis, which may take minutes
    analyses = [analyse_record(r, args.agent, args.luck_agent, progress=not args.no_progress) for r in records]
    report = format_json(analyses) if args.json else "\n".join(format_text(a) for a in analyses)
    if out is not None:
        atomic_write(out, report)
        print(f"analyze: {out}", file=sys.stderr)
    else:
        sys.stdout.write(report)
    if plot is not None:
        for a, path in zip(analyses, plot_paths(plot, len(analyses)), strict=True):
            print(f"analyze: {plot_analysis(a, path)}", file=sys.stderr)
    return 0
