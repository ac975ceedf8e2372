"""Analyse a game: every turn scored by a strong agent, errors marked, the value curve drawn.

`core` replays and scores (`analyse`), `records` reads the games (record files, arena games),
`report` formats text and JSON, `plot` draws the curve. Method, units and thresholds: docs/analysis.md.
"""

from __future__ import annotations

from selfplay.analysis.core import (
    EQUITY_THRESHOLDS,
    MARKS,
    WIN_PROBABILITY_THRESHOLDS,
    Analysis,
    AnalysisError,
    MoveAnalysis,
    analyse,
    count_turns,
    mark_of,
    roll_luck,
    score_turns,
    thresholds,
)
from selfplay.analysis.records import GameRecord, read_records, sniff_game, stored_record
from selfplay.analysis.report import format_json, format_text
from selfplay.baselines.gnubg import find_gnubg

DEFAULT_AGENTS: dict[str, tuple[str, ...]] = {
    "tictactoe": ("minimax",),
    "checkers": ("alphabeta:depth=8",),
    "backgammon": ("gnubg:ply=2", "td:builtin,ply=1"),  # gnubg where installed
}
DEFAULT_LUCK_AGENTS: tuple[str, ...] = ("gnubg:ply=0", "td:builtin,ply=0")  # gnubg's luck analysis is 0-ply


def default_agent_specs(game_name: str, luck: bool = False) -> tuple[str, ...]:
    """The specs to try, best first, for analysing (or, with `luck`, valuing the rolls of) a game."""

    specs = DEFAULT_LUCK_AGENTS if luck else DEFAULT_AGENTS.get(game_name, ())
    if find_gnubg() is None:
        specs = tuple(s for s in specs if not s.startswith("gnubg"))
    return specs


__all__ = [
    "DEFAULT_AGENTS",
    "DEFAULT_LUCK_AGENTS",
    "EQUITY_THRESHOLDS",
    "MARKS",
    "WIN_PROBABILITY_THRESHOLDS",
    "Analysis",
    "AnalysisError",
    "GameRecord",
    "MoveAnalysis",
    "analyse",
    "count_turns",
    "default_agent_specs",
    "format_json",
    "format_text",
    "mark_of",
    "read_records",
    "roll_luck",
    "score_turns",
    "sniff_game",
    "stored_record",
    "thresholds",
]
