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

from games import Game, State
from games.backgammon.cube import BEAVER, DOUBLE, DROP, ROLL, TAKE
from games.backgammon.game import Backgammon
from games.backgammon.state import PASS, game_number
from games.base import split_turns

LEFT_WIDTH = 27  # gnubg: "%3d) %-27s " for the left column, so the right one starts at column 33


@dataclass
class MatGame:
    """One game for the file: its start, its steps, and which of our players is the left column."""

    start: State
    actions: Sequence[int]
    left: int  # our player (0/1) written in gnubg's first (left) column
    resigned: tuple[int, int] | None = None  # (winner, points) of a game that ended by resignation: 'Wins N points'

    def end(self) -> tuple[int, int] | None:
        """(winner, points) of the game: played out, dropped or resigned; None for an unfinished game."""
        return _game_end(self.start, self.actions) or self.resigned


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
        view = turn_start.cube
        if view is not None and view.decision is not None:
            cube = view.value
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
    end = game.end()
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
    next_game = game_number(state) != game_number(start)
    if not (state.is_terminal() or next_game):
        return None
    result = None if state.cube is None else state.cube.game_result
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
        end = g.end()
        if end is not None:
            score[0 if end[0] == g.left else 1] += points
    return "\n".join(out) + "\n"


# -- reading ------------------------------------------------------------------------------------

_ROLL_RE = re.compile(r"^([1-6])([1-6]):\s*(.*)$")


def split_columns(line: str) -> tuple[str, str]:
    """A move line's left and right items, split as gnubg's reader splits them (ImportGame)."""
    first = line.find(":")
    second = line.find(":", first + 1) if first >= 0 else -1
    if first >= 0 and second > 3:
        left, right = line[: second - 3], line[second - 2 :]
    elif len(line) > 15 and "  " in line[15:]:
        cut = line.index("  ", 15)
        left, right = line[:cut], line[cut:]
    else:
        left, right = line, ""
    if ")" in left:
        left = left[left.index(")") + 1 :]
    return left.strip(), right.strip()


def _token(text: str) -> str:
    """A checker move as .mat writes it: 'bar/22' -> '25/22', '6/off' -> '6/0', marks dropped."""
    return re.sub(r"[*]|\[\d\]", "", text).replace("bar", "25").replace("off", "0")


def _apply_play(state: State, moves: str, where: str) -> tuple[State, list[int]]:
    actions: list[int] = []
    tokens = [_token(t) for t in moves.split()]
    if not tokens:
        legal = state.legal_actions()
        if legal != [PASS]:
            raise ValueError(f"{where}: an empty play where there is a legal move")
        return state.apply(PASS), [PASS]
    for tok in tokens:
        match = [a for a in state.legal_actions() if _token(state.action_to_string(a)) == tok]
        if not match:
            raise ValueError(f"{where}: {tok} is not a legal move here")
        actions.append(match[0])
        state = state.apply(match[0])
    return state, actions


def read_mat(
    text: str, game: Game, resigned: list[tuple[int, int, int]] | None = None
) -> tuple[tuple[str, str], list[tuple[State, list[int]]]]:
    """(the two players' names, [(start, steps)] per game) of a .mat file, replayed on `game` (left = player 0).

    Rolls and plays, doubles, takes, drops and beavers become actions; 'Wins' lines are checked by the
    rules, not read. A ValueError names the game and line of anything the rules do not allow. With a
    `resigned` list, a game that ends by resignation (a 'Wins N points' that no play or drop explains, as
    gnubg reads it) is read too and noted there as (game index, winner, points): in money play the next game
    starts afresh, in a match at `game.resign_game`'s opening (the score plus the points, the Crawford rule),
    which the next game's score line must match. Without the list a resignation is refused.
    """

    lines = text.splitlines()
    header = next((k for k, text in enumerate(lines) if re.match(r"^\s*\d+\s+[Pp]oint\s+[Mm]atch", text)), None)
    if header is None:
        raise ValueError("not a .mat file: no 'N point match' line")
    length = int(lines[header].split()[0])
    match_length = 0 if game.cube is None else game.cube.match_length
    if length != match_length:
        raise ValueError(f"the file is a {length}-point match; the game is {match_length}")
    names = ("", "")
    games_: list[tuple[State, list[int]]] = []
    state = game.initial_state()
    steps: list[int] = []
    number = 0
    start = state
    i = header + 1
    while i < len(lines):
        line = lines[i]
        i += 1
        if re.match(r"^\s*Game\s+\d+", line):
            done = False  # whether the game before this one was resigned
            if number:
                games_.append((start, steps))
                done = resigned is not None and any(k == number - 1 for k, _, _ in resigned)
                if not (done or (state.is_terminal() if length == 0 else (state.is_chance() and state.turn < 0))):
                    raise ValueError(f"game {number} does not end where game {number + 1} begins")
                if length == 0:  # money: every game of the session starts afresh
                    state = game.initial_state()
            number += 1
            score_line = lines[i]
            i += 1
            m = re.match(r"^\s*(.*?)\s*:\s*(\d+)\s+(.*?)\s*:\s*(\d+)\s*$", score_line)
            if m is None:
                raise ValueError(f"game {number}: no score line")
            names = (m.group(1), m.group(3))
            view = state.cube
            if done and length and view is not None and (int(m.group(2)), int(m.group(4))) != view.score:
                raise ValueError(f"game {number}: the score line says {m.group(2)}-{m.group(4)}; the games before it, "
                                 f"game {number - 1} resigned, give {view.score[0]}-{view.score[1]}")  # fmt: skip
            start, steps = state, []
            continue
        if not number or not line.strip():
            continue
        for player, item in enumerate(split_columns(line)):
            where = f"game {number}, line {i}"
            if item.lower().startswith("win"):
                over = state.is_terminal() or game_number(state) != game_number(start)
                if not over and resigned is not None:  # gnubg's reading: a 'Wins' no play explains is a resignation
                    m = re.match(r"^wins?\s+(\d+)\s+points?", item.lower())
                    points = int(m.group(1)) if m else 0
                    resigned.append((number - 1, player, points))
                    if length:  # a match goes on at the next game's opening, the points added (`resign_game`)
                        try:
                            state = game.resign_game(state, 1 - player, points) or state
                        except ValueError as e:
                            raise ValueError(f"{where}: game {number} ends by resignation ({item!r}): {e}") from None
                    continue  # money: the next game starts afresh
                if not over:
                    raise ValueError(f"{where}: game {number} ends by resignation ({item!r}), which selfplay's "
                                     "engine has no action for; the games before it read")  # fmt: skip
                continue
            if not item:
                continue
            word = item.split()[0].lower()
            if word.startswith(("double", "take", "drop", "beaver")):
                if state.is_chance() or state.current_player != player:
                    raise ValueError(f"{where}: {item!r} by the player who is not to decide")
                a = next((x for x in state.legal_actions() if state.action_to_string(x) == word.rstrip("s")), None)
                if a is None:
                    raise ValueError(f"{where}: {item!r} is not allowed here")
                state = state.apply(a)
                steps.append(a)
                continue
            m = _ROLL_RE.match(item)
            if m is None:
                raise ValueError(f"{where}: cannot read {item!r}")
            d1, d2 = int(m.group(1)), int(m.group(2))
            if state.cube is not None and state.cube.decision == "double" and state.current_player == player:
                state, steps = state.apply(ROLL), steps + [ROLL]
            if not state.is_chance():
                raise ValueError(f"{where}: a roll where no roll is due")
            if state.turn < 0:  # the opening: the player who moves rolled the higher die
                hi, lo = max(d1, d2), min(d1, d2)
                outcome = (
                    Backgammon.roll_outcome(hi, lo, True) if player == 0 else Backgammon.roll_outcome(lo, hi, True)
                )
            else:
                outcome = Backgammon.roll_outcome(d1, d2)
            state = state.apply(outcome)
            steps.append(outcome)
            if state.current_player != player:
                raise ValueError(f"{where}: player {player + 1} rolls but player {state.current_player + 1} is on roll")
            state, played = _apply_play(state, m.group(3), where)
            steps += played
    if number:
        games_.append((start, steps))
    return names, games_


__all__ = ["MatGame", "game_items", "game_lines", "mat_name", "mat_text", "play_text", "read_mat", "split_columns"]
