"""PDN 3.0 files for English checkers (GameType 21): `read(path)`, `write(games, path)`.

Built on `games.checkers` (moves are replayed in it) and `games.checkers.pdn_text` (the text layout); the
checkers module does not import this one. A file holds games, each a tag section
(`[Event "..."]`, ..., `[GameType "21"]`, optionally `[SetUp "1"]` with `[FEN "B:W21,...:B1,..."]`)
and movetext (`1. 11-15 23-19 2. 8-11 22-17 ... 1-0`). Moves are checked by replaying them, so a
file that reads is a legal game. Results (PDN's: the left score is the first mover's, and Black
moves first in GameType 21): `1-0` Black won, `0-1` White won, `1/2-1/2` a draw, `*` unknown; the
ResultType International forms `2-0`, `0-2`, `1-1` are read as the same, anything else as `*`, and
the Result tag wins over a movetext terminator that disagrees. A GameType whose first mover is White
(`20`, `25`, `26`, or `NN,W,...`) is a different variant and is refused. See docs/checkers.md.
Comments `{...}` (and `;` to the end of the line), variations `(...)`, NAGs `$n` and move marks
`!`/`?` are skipped on reading, and a capture written with '-' (`15-24`) is read as `15x24`.
Malformed input raises ValueError naming the line and the problem.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from games.base import NotationError, State
from games.checkers.pdn_text import RESULTS, SEVEN_TAGS, game_text, syntax_error, tag_value, tokens

if TYPE_CHECKING:  # annotations only: the game reads its records through this module
    from games.checkers.game import Checkers, CheckersState

_MOVE_RE = re.compile(r"^(\d{1,2})([-x]\d{1,2})+[!?]*$")
_NUMBER_RE = re.compile(r"^\d+\.(\.\.)?$")
_NUMBER_MOVE_RE = re.compile(r"^(\d+\.(?:\.\.)?)(\S+)$")
# Who moves first per GameType number (PDN 3.0 doc/gametype.rst), when the tag has no second field.
_FIRST_MOVER = {"20": "W", "21": "B", "23": "B", "25": "W", "26": "W"}


def first_mover(game_type: str) -> str | None:
    """'B' or 'W', who moves first under a GameType value ('21', '20,W,10,10,N2,0'); None if unknown."""
    fields = [f.strip() for f in game_type.split(",")]
    if len(fields) > 1 and fields[1].upper() in ("B", "W"):
        return fields[1].upper()
    return _FIRST_MOVER.get(fields[0])


@dataclass
class PdnGame:
    """One game of `game` (a Checkers): its tags, its moves (one complete turn each, standard notation) and result."""

    game: Checkers = field(repr=False, compare=False)
    tags: dict[str, str] = field(default_factory=dict)
    moves: list[str] = field(default_factory=list)
    result: str = "*"

    def start(self) -> CheckersState:
        """The starting state: the FEN tag's position, or the standard start."""
        fen = self.tags.get("FEN")
        return self.game.from_fen(fen) if fen else self.game.initial_state()

    def actions(self) -> list[int]:
        """The game's decisions (action ids) from its start."""
        state = self.start()
        out: list[int] = []
        for move in self.moves:
            for a in _parse(state, move):
                out.append(a)
                state = state.apply(a)
        return out

    def final_state(self) -> CheckersState:
        """The state after the last move."""
        state = self.start()
        for a in self.actions():
            state = state.apply(a)
        return state

    def winner(self) -> int | None:
        """0 if Black won, 1 if White won, -1 for a draw, None when the result is unknown ('*')."""
        return {"1-0": 0, "0-1": 1, "1/2-1/2": -1}.get(self.result)

    @classmethod
    def from_actions(
        cls,
        game: Checkers,
        actions: Sequence[int],
        start: State | None = None,
        result: str | None = None,
        **tags: str,
    ) -> PdnGame:
        """A game from a decision list, grouped into turns; the result, unless given, from the end."""
        all_tags, moves, result = game.pdn_fields(actions, start, result, tags)
        return cls(game, all_tags, moves, result)


def _parse(state: CheckersState, move: str) -> list[int]:
    """A move's actions; a capture written with '-' (some programs do) is read as with 'x'."""
    try:
        return state.parse_move(move)
    except NotationError:
        if "-" not in move:
            raise
        return state.parse_move(move.replace("-", "x"))


def reads(text: str, game: Checkers, source: str = "<pdn>") -> list[PdnGame]:
    """The games of `game` in PDN text; ValueError naming the line and problem for malformed input."""
    games_out: list[PdnGame] = []
    current: PdnGame | None = None
    state = None
    in_moves = False
    tag_line = 0
    fen_line = 0

    def finish(lineno: int) -> None:
        nonlocal current, state, in_moves
        if current is not None:
            tag_result = current.tags.get("Result")
            if tag_result is not None:  # the tag is the result; a terminator that disagrees is ignored
                current.result = RESULTS.get(tag_result.strip(), "*")
            else:
                current.tags["Result"] = current.result
            games_out.append(current)
        current, state, in_moves = None, None, False

    for lineno, kind, tok in tokens(text, source):
        if kind == "tag":
            if in_moves:
                raise syntax_error(
                    source,
                    lineno,
                    "a tag inside movetext: the previous game has no result token (1-0, 0-1, 1/2-1/2 or *)",
                )
            if current is None:
                current = PdnGame(game)
                tag_line = lineno
            name, value = tag_value(tok)
            current.tags[name] = value
            if name == "FEN":
                fen_line = lineno
            if name == "GameType" and first_mover(value) == "W":
                raise syntax_error(
                    source,
                    lineno,
                    f"GameType {value!r} has White moving first: a different variant from English draughts"
                    " (GameType 21, Black first)",
                )
            if name == "GameType" and value.split(",")[0].strip() != "21":
                raise syntax_error(source, lineno, f"GameType {value!r} is not 21 (English draughts)")
            continue
        if current is None:
            current = PdnGame(game)
            tag_line = lineno
        if state is None:
            try:
                state = current.start()
            except ValueError as e:
                raise syntax_error(source, fen_line or tag_line, f"bad FEN tag: {e}") from None
        in_moves = True
        if tok in RESULTS:
            current.result = RESULTS[tok]
            finish(lineno)
            continue
        if _NUMBER_RE.match(tok) or tok.startswith("$"):
            continue
        m = _NUMBER_MOVE_RE.match(tok)
        if m and _MOVE_RE.match(m.group(2)):
            tok = m.group(2)
        if not _MOVE_RE.match(tok):
            raise syntax_error(
                source,
                lineno,
                f"cannot read {tok!r}: expected a move like 11-15 or 15x22x29, a move number or a result",
            )
        move = tok.rstrip("!?")
        try:
            actions = _parse(state, move)
        except (NotationError, ValueError) as e:
            raise syntax_error(source, lineno, f"move {move!r} is not legal here ({e})") from None
        mover = state.current_player
        for a in actions:
            state = state.apply(a)
        if state.current_player == mover and not state.is_terminal():
            ways = [move + rest[rest.index("x") :] for rest in state.turn_texts()]
            raise syntax_error(
                source,
                lineno,
                f"move {move!r} stops in the middle of a multi-jump: it must continue: {' or '.join(ways)}",
            )
        current.moves.append(move)
    if current is not None:
        if in_moves:
            raise syntax_error(
                source, len(text.splitlines()), "the last game has no result token (1-0, 0-1, 1/2-1/2 or *)"
            )
        finish(len(text.splitlines()))
    return games_out


def read(path: str | Path, game: Checkers) -> list[PdnGame]:
    """The games of `game` in a PDN file."""
    p = Path(path)
    return reads(p.read_text(encoding="utf-8", errors="replace"), game, source=str(p))


def writes(games: Iterable[PdnGame], width: int = 79) -> str:
    """PDN text for `games`: the seven standard tags, GameType 21, FEN when set up, movetext."""
    blocks = []
    for g in games:
        tags = dict(g.tags)
        tags["Result"] = g.result
        tags["GameType"] = "21"
        blocks.append(game_text(tags, g.moves, g.result, g.start().mover == 0, width))
    return "\n".join(blocks)


def write(games: Iterable[PdnGame], path: str | Path) -> None:
    """Write `games` to a PDN file (UTF-8)."""
    Path(path).write_text(writes(games), encoding="utf-8")


__all__ = ["RESULTS", "SEVEN_TAGS", "PdnGame", "first_mover", "read", "reads", "write", "writes"]
