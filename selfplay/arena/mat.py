"""Backgammon matches and money sessions as gnubg `.mat` text (the JellyFish match format).

The layout is gnubg 1.07's `export match mat` (ExportGameJF), which its `import mat` reads back:

    ; [Player 1 "td:builtin"]              comment lines (gnubg keeps them as the match comment)
     7 point match                          " 0 point match" for a money session

     Game 1
     td_builtin : 0                 gnubg_ply=0 : 0        the score before the game
      1)                             31: 8/5 6/5           the left player's column, then the right's
      2) 52: 13/8 24/22              Doubles => 2          (a roll and its checker moves, one per die)
      3)  Takes                      ...
          Wins 1 point

Each item is one decision: a roll with its play (`25` is the bar, `0` off, `*` a hit; an empty play
when there is none), ` Doubles => N`, ` Takes`, ` Drops`, ` Beavers => N` (a beaver: take and redouble).
A ROLL action (no double) writes nothing: the roll that follows is the item. Names lose the
characters gnubg's reader splits on (`:` and spaces become `_`); the full agent specs are in the
comment lines. gnubg infers the Crawford game from the scores and takes Jacoby/beavers from its own
settings (the file has no field for them), so the comment lines name them for a money session.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from games import State
from games.backgammon import BEAVER, DOUBLE, DROP, PASS, ROLL, TAKE
from games.base import split_turns

LEFT_WIDTH = 27  # gnubg: "%3d) %-27s " for the left column, so the right one starts at column 33


@dataclass
class MatGame:
    """One game for the file: its start, its steps, and which of our players is the left column."""

    start: State
    actions: Sequence[int]
    left: int  # our player (0/1) written in gnubg's first (left) column


def mat_name(name: str) -> str:
    """A player name gnubg's .mat reader keeps whole: no ':' (it ends the name) and no spaces."""
    return re.sub(r"[\s:]+", "_", name.strip()) or "player"


def play_text(state: State, actions: Sequence[int]) -> str:
    """A checker play as gnubg's .mat writes it: one 'from/to' per die, 25 the bar, 0 off, '*' a hit."""
    parts = []
    for a in actions:
        if a == PASS:
            continue
        text = re.sub(r"\[\d\]$", "", state.action_to_string(a)).replace("bar", "25").replace("off", "0")
        parts.append(text)
        state = state.apply(a)
    # gnubg ends each move with a space except the fourth (FormatMovePlain); the reader ignores spacing
    return " ".join(parts) + (" " if 0 < len(parts) < 4 else "")


def game_items(start: State, actions: Sequence[int]) -> list[tuple[int, str]]:
    """(player, item text) of every decision of one game, in order; ROLL (no double) writes nothing."""
    items: list[tuple[int, str]] = []
    for turn_start, turn in split_turns(start, actions):
        if turn_start.is_chance():
            continue
        mover, first = turn_start.current_player, turn[0]
        decision = getattr(turn_start, "cube_decision", None)
        if decision is not None:
            cube = turn_start.cube_value
            text = {ROLL: None, DOUBLE: f" Doubles => {2 * cube}", TAKE: " Takes", DROP: " Drops",
                    BEAVER: f" Beavers => {4 * cube}"}[first]  # fmt: skip
            if text is not None:
                items.append((mover, text))
            continue
        d1, d2 = turn_start.dice[0], turn_start.dice[-1]
        items.append((mover, f"{max(d1, d2)}{min(d1, d2)}: {play_text(turn_start, turn)}"))
    return items


def game_lines(game: MatGame, names: tuple[str, str], score: tuple[int, int], number: int) -> tuple[list[str], int]:
    """The lines of one game block (names and score in column order) and the points the game scored."""
    lines = [f" Game {number}", f" {f'{names[0]} : {score[0]}':<31}{names[1]} : {score[1]}"]
    i, line = 0, ""
    for player, text in game_items(game.start, game.actions):
        column = 0 if player == game.left else 1
        if i == 0 and column == 1:
            line, i = "  1)" + " " * 29, 1
        if column != (i & 1):  # a column skipped (not in gnubg's files): leave its slot empty
            line = line if i & 1 else f"{i // 2 + 1:3d}) {'':<{LEFT_WIDTH}} "
            if i & 1:
                lines.append(line)
                line = ""
            i += 1
        if i & 1:
            lines.append(line + text)
            line = ""
        else:
            line = f"{i // 2 + 1:3d}) {text:<{LEFT_WIDTH}} "
        i += 1
    end = _game_end(game.start, game.actions)
    points = 0
    if end is not None:
        winner, points = end
        wins = f"Wins {points} point{'s' if points != 1 else ''}"
        if line and winner != game.left:  # gnubg: after the left column's drop, on its line
            line, wins = line.ljust(34) + wins, ""
        if line:
            lines.append(line)
            line = ""
        if wins:
            lines.append(("      " if winner == game.left else " " * 34) + wins)
    if line:
        lines.append(line)
    lines.append("")
    return lines, points


def _game_end(start: State, actions: Sequence[int]) -> tuple[int, int] | None:
    """(winner, points) of a game that ended within `actions`, else None (a forfeit, an unfinished game).

    A match's game ends at the match's end or where the next game's opening comes (`game_number` grows);
    the state there names the game just ended (`game_result`).
    """
    state = start
    for a in actions:
        state = state.apply(a)
    next_game = getattr(state, "game_number", 0) != getattr(start, "game_number", 0)
    if not (state.is_terminal() or next_game):
        return None
    result = getattr(state, "game_result", None)
    if result is not None:
        return int(result.winner), int(result.points)
    r = state.returns()  # the cubeless game: its payoff
    return ((0 if r[0] > r[1] else 1), int(abs(r[0]))) if r[0] != r[1] else None


def mat_text(
    games_: Sequence[MatGame],
    names: tuple[str, str],
    match_length: int,
    tags: dict[str, str] | None = None,
    start_score: tuple[int, int] = (0, 0),
) -> str:
    """A whole .mat file: comment tags, ' N point match', then each game with the score before it.

    `names` are the left and right players' names as given (sanitised here); `match_length` 0 is money.
    """
    shown = (mat_name(names[0]), mat_name(names[1]))
    out = [f'; [{k} "{v}"]' for k, v in (tags or {}).items()]
    out += ["", f" {match_length} point match", ""]
    score = list(start_score)
    for number, g in enumerate(games_, 1):
        lines, points = game_lines(g, shown, (score[0], score[1]), number)
        out += lines
        end = _game_end(g.start, g.actions)
        if end is not None:
            score[0 if end[0] == g.left else 1] += points
    return "\n".join(out) + "\n"


__all__ = ["MatGame", "game_items", "game_lines", "mat_name", "mat_text", "play_text"]
