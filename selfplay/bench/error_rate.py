"""`selfplay bench error-rate`: each backgammon agent's error rate over its own stored games, judged by one agent.

    selfplay bench error-rate --db runs/money.sqlite --judge gnubg:level=world-class \\
        --agents td:builtin pubeval gnubg:ply=0 --games 100

gnubg's "error rate" is its analysis summed over an agent's games: the equity each of its decisions gave away
against the judge's best, per decision. Here every stored game of the database (money play with the cube, or a
match; cubeless games too) in which an agent sat is replayed through `selfplay analyze`'s scoring
(`selfplay.analysis.core.analyse`, the judge valuing every candidate), and that agent's seat is summed:

- **checker play**: the mean loss per unforced play (more than one distinct play), in millipoints of equity per
  cube (money: normalised by the cube's value, mEMG's unit; a match: in thousandths of match-winning chance,
  mMWC), the share of plays with a loss >= gnubg's "bad" (0.08 equity, 0.04 MWC);
- **cube decisions**: per decision (double or roll, take, drop or beaver), the mean loss in the same unit and
  how many were errors (a loss > 0.5 millipoints: equal equities are ties).

Standard errors are cluster-robust over games (one game's decisions are not independent samples:
`selfplay.arena.stats.clustered_mean`). The judge's checker-play values are `analyse`'s: cubeless equities
(money: normalised by the cube; matches: taken to match-winning chances at the score), so a play that only a
cubeful evaluation would prefer is not counted as an error; cube decisions are valued by the judge's own cube
equities. Games are taken in id order, up to `--games` per agent and game kind.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from games import Game
from games.agent import Agent
from games.spec import GameSpec
from selfplay.agents import make_agent
from selfplay.analysis.core import analyse
from selfplay.arena.stats import clustered_mean
from selfplay.arena.store import Store, StoredGame

BAD = {"money": 0.08, "match": 0.04, "cubeless": 0.08}  # gnubg's "bad" threshold in the kind's unit
TIE = 5e-4  # a cube loss below this is a tie, not an error (equities printed to 3 decimals)


@dataclass
class Tally:
    """One agent's decisions in one kind of game: (loss, game id) per unforced play and per cube decision."""

    agent: str
    kind: str  # money, match or cubeless
    games: int = 0
    plays: list[tuple[float, int]] = field(default_factory=list)
    cubes: list[tuple[float, int]] = field(default_factory=list)

    def row(self) -> dict[str, Any]:
        """The table's figures: means in millipoints (or thousandths of MWC) with their standard errors."""
        play, play_se = _mean([x for x, _ in self.plays], [g for _, g in self.plays])
        cube, cube_se = _mean([x for x, _ in self.cubes], [g for _, g in self.cubes])
        return {
            "agent": self.agent,
            "kind": self.kind,
            "games": self.games,
            "plays": len(self.plays),
            "play_rate": 1000 * play,
            "play_rate_se": 1000 * play_se,
            "bad_plays": sum(x >= BAD[self.kind] for x, _ in self.plays),
            "cube_decisions": len(self.cubes),
            "cube_errors": sum(x > TIE for x, _ in self.cubes),
            "cube_rate": 1000 * cube,
            "cube_rate_se": 1000 * cube_se,
        }


def _mean(values: Sequence[float], clusters: Sequence[int]) -> tuple[float, float]:
    """(mean, cluster-robust s.e.); (nan, nan) for no values."""
    return clustered_mean(values, clusters) if values else (math.nan, math.nan)


def game_kind(game: Game) -> str:
    """'money' (the cube, points), 'match' or 'cubeless'."""
    if game.cube is None:
        return "cubeless"
    return "match" if game.cube.match_length > 0 else "money"


def seat_of(stored: StoredGame, agent: str) -> int | None:
    """Which seat `agent` (a spec as stored, with or without its `#identity`) had in the game, if any."""
    for seat, name in enumerate(stored.agents):
        if name == agent or name.split("#")[0] == agent:
            return seat
    return None


def tally_games(
    db: str | Path, agents: Sequence[str], judge_spec: str, games_per: int, progress: Any = None
) -> list[Tally]:
    """Analyse up to `games_per` games of each agent and kind in `db` with the judge; one Tally per agent and kind."""
    if not Path(db).is_file():
        raise ValueError(f"--db {db}: no such file (give an arena database of backgammon games)")
    with Store(db, readonly=True) as store:
        stored = sorted((g for g in store.iter_games() if g.game.split(",")[0] == "backgammon"), key=lambda g: g.id)
    tallies: dict[tuple[str, str], Tally] = {}
    judges: dict[str, Agent] = {}
    todo = []
    for agent in agents:
        for g in stored:
            seat = seat_of(g, agent)
            if seat is None:
                continue
            game = GameSpec.parse(g.game).make()
            tally = tallies.setdefault((agent, game_kind(game)), Tally(agent, game_kind(game)))
            if tally.games < games_per:
                tally.games += 1
                todo.append((tally, g, game, seat))
    if not todo:
        raise ValueError(f"{db} has no backgammon game of {', '.join(agents)} (agents are named as stored)")
    analysed: dict[int, Any] = {}  # game id -> its analysis: a game of two listed agents is judged once
    try:
        for tally, g, game, seat in todo:
            analysis = analysed.get(g.id)
            if analysis is None:
                judge = judges.get(g.game)
                if judge is None:
                    judge = judges[g.game] = make_agent(judge_spec, game)
                analysis = analysed[g.id] = analyse(game, game.initial_state(), g.actions, judge)
            for move in analysis.moves:
                if move.player != seat or move.forced:
                    continue
                (tally.cubes if move.cube_action else tally.plays).append((move.loss, g.id))
            if progress is not None:
                progress(1)
    finally:
        for judge in judges.values():
            judge.close()
    return [tallies[k] for k in sorted(tallies, key=lambda k: (agents.index(k[0]), k[1]))]


def table(rows: Sequence[dict[str, Any]], judge: str) -> str:
    """The Markdown table of the rows."""
    out = [
        f"Judge: `{judge}`. Checker play: mean loss per unforced play, in millipoints of equity per cube (money, "
        "cubeless: mEMG) or thousandths of match-winning chance (matches), ± s.e. over games; cube: per decision.",
        "",
        "| agent | games | kind | unforced plays | error rate (± s.e.) | bad plays | cube decisions | cube errors "
        "| cube error rate (± s.e.) |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        cube = f"{r['cube_rate']:.1f} ± {r['cube_rate_se']:.1f}" if r["cube_decisions"] else "—"
        out.append(
            f"| `{r['agent']}` | {r['games']} | {r['kind']} | {r['plays']} | {r['play_rate']:.1f} ± "
            f"{r['play_rate_se']:.1f} | {r['bad_plays']} | {r['cube_decisions']} | {r['cube_errors']} | {cube} |"
        )
    return "\n".join(out) + "\n"


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench error-rate`."""
    p = sub.add_parser(
        "error-rate", help="backgammon agents' error rate (loss per play and per cube decision) over their stored games"
    )
    p.add_argument("--db", type=Path, required=True, help="an arena database of backgammon games")
    p.add_argument("--agents", nargs="+", required=True, metavar="NAME", help="agents as stored (spec, '#id' optional)")
    p.add_argument("--judge", default="gnubg:level=world-class", help="the judging agent (default gnubg World Class)")
    p.add_argument("--games", type=int, default=100, help="games per agent and kind of game (default 100)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON lines instead of the table")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Analyse, print the table."""
    if args.games < 1:
        raise ValueError(f"--games must be >= 1, got {args.games}")
    bar: Any = None
    try:
        if not args.no_progress:
            from tqdm import tqdm

            bar = tqdm(desc="games analysed", unit="game", leave=False, file=sys.stderr)
        tallies = tally_games(args.db, args.agents, args.judge, args.games, bar.update if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    rows = [t.row() for t in tallies]
    if args.json:
        sys.stdout.write("".join(json.dumps(r) + "\n" for r in rows))
    else:
        sys.stdout.write(table(rows, args.judge))
    return 0
