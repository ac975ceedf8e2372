"""Write a TD start_positions file: the afterstates of an arena database's backgammon games, one per line.

    .venv/bin/python tools/td_start_positions.py --db gnubg-selfplay.sqlite --out starts.txt

Each line is 'POSITION-ID X|O' (the side to roll), the form `Backgammon.parse_position` reads, so
`selfplay train td --set start_positions=starts.txt --set start_share=0.5` opens that share of its self-play
games at positions drawn uniformly from the file: exploring starts from the positions another player's games
visit (gnubg's, say), where self-play alone seldom goes. Duplicates are dropped (first seen kept, in game order);
`--kinds` keeps only some kinds of position, `--agent gnubg` only the games gnubg played. Prints how many of each kind were written.
"""

from __future__ import annotations

import argparse
import collections
import sqlite3
import sys
from pathlib import Path

import games
from games.backgammon.features import POSITION_KINDS, position_kind
from selfplay.analysis.records import chance_afterstates, stored_states
from training.run import atomic_write


def afterstate_lines(dbs: list[Path], kinds: set[str], agent: str = "") -> tuple[list[str], collections.Counter]:
    """The distinct afterstates of the databases' games (with `agent`: those it played) as position lines, and
    how many of each kind."""
    game = games.make("backgammon")
    seen: dict[str, None] = {}
    counts: collections.Counter = collections.Counter()
    for db in dbs:
        for states in stored_states(db, game, agent):
            for s in chance_afterstates(states):
                kind = position_kind(s.boards)  # type: ignore[attr-defined]
                line = f"{s.position_id()} {'XO'[s.turn]}"  # type: ignore[attr-defined]
                if kind in kinds and line not in seen:
                    seen[line] = None
                    counts[kind] += 1
    return list(seen), counts


def main() -> None:
    """Collect, write atomically, report."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--db", type=Path, nargs="+", required=True, help="arena databases with backgammon games")
    p.add_argument("--out", type=Path, required=True, help="the start_positions file to write")
    p.add_argument("--kinds", default=",".join(POSITION_KINDS), help=f"kinds to keep, of {','.join(POSITION_KINDS)}")
    p.add_argument("--agent", default="", help="only the games where one side's spec contains this text")
    args = p.parse_args()
    kinds = {k.strip() for k in args.kinds.split(",") if k.strip()}
    if not kinds or kinds - set(POSITION_KINDS):
        sys.exit(f"--kinds: {args.kinds!r}: give a comma-separated list of {', '.join(POSITION_KINDS)}")
    try:
        lines, counts = afterstate_lines(args.db, kinds, args.agent)
    except (sqlite3.Error, ValueError) as e:
        sys.exit(f"td_start_positions: {e}")
    if not lines:
        sys.exit(f"td_start_positions: no backgammon afterstates of kinds {sorted(kinds)} in {args.db}")
    which = f" played by {args.agent!r}" if args.agent else ""
    header = f"# afterstates of the backgammon games{which} in {', '.join(map(str, args.db))}\n"
    try:
        atomic_write(args.out, header + "\n".join(lines) + "\n")
    except OSError as e:
        sys.exit(f"td_start_positions: cannot write --out {args.out}: {e}")
    total = sum(counts.values())
    shares = ", ".join(f"{k} {counts[k]} ({100 * counts[k] / total:.1f}%)" for k in POSITION_KINDS if k in kinds)
    print(f"{args.out}: {total} distinct afterstates: {shares}")


if __name__ == "__main__":
    main()
