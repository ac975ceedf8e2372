"""English draughts (American checkers) on an 8x8 board.

Rules, exactly as implemented:

- The 32 dark squares are numbered 1-32 in the standard way: 1-4 on Black's back row (the top
  row of the diagram), 29-32 on White's back row; square 1 is b8, 4 is h8, 29 is a1, 32 is g1.
  Black (player 0) starts on 1-12 and moves first; White (player 1) starts on 21-32.
- Men move one square diagonally forward (Black towards higher numbers, White towards lower);
  kings move one square diagonally in any direction (no flying kings).
- Capturing is mandatory. Any capture sequence may be chosen (no majority rule), but a sequence
  once begun must be completed: while the jumping piece can jump again, the same player acts
  again and only the continuations of that jump are legal. Men capture forward only; kings in all
  four directions. A jumped piece is removed at once, so no piece can be jumped twice.
- A man reaching the far row is crowned and the move ends there, even if the new king could
  jump on.
- A player with no legal move (no pieces, or all blocked) loses.
- Draws: (1) threefold repetition: the same position (pieces, kings and side to move) occurs for
  the third time at the start of a turn; (2) the no-progress rule: 40 moves by each side, i.e. 80
  consecutive plies (complete turns) with no capture and no man move (crowning is a man move).
  A player with no legal move loses even if a draw condition is also met on that turn.
  Captures and man moves are irreversible, so only the positions since the last of them can
  repeat. Games are finite under these rules, so there is no cap on the length: a game has at
  most 168 man steps and 23 captures, each followed by at most 80 non-progress plies, hence at
  most `MAX_DECISIONS` = 191 + 192 * 80 = 15551 decisions.

Actions are single decisions (one step, or one single jump of a multi-jump), in the mover's
frame: for White the board is turned, square s <-> 33 - s, so both colours move "forward" towards
higher numbers. id = (source - 1) * 4 + direction, 128 ids, where source is the (turned) square
and the direction is, in that frame:
    0: forward to the lower-numbered square of the next row
    1: forward to the higher-numbered square of the next row
    2: backward to the lower-numbered square of the row behind (kings only)
    3: backward to the higher-numbered square of the row behind (kings only)
A jump has the direction of its first diagonal step. For Black: 9-13 is direction 0 (id 32),
9-14 direction 1 (id 33), 9x18 (over 14) direction 1, a king's 14-9 direction 2 and 14-10
direction 3. White's 22-18 is, turned, 11-15: direction 0, id (11 - 1) * 4 + 0 = 40. A White
move's id is always 127 minus the id the same move would have in Black's (absolute) frame.

Notation (absolute, standard): steps `11-15`, jumps `22x15`, multi-jumps `15x22x29`.
`parse_move` also accepts a capture written from-to only (`15x29`) when exactly one jump path
connects the squares (a direct single jump takes precedence), and names the paths when several do.

Observation: float32 [7, 8, 8] from the given player's view (board turned for White, so that
player's men always move towards higher rows): planes 0 own men, 1 own kings, 2 opponent men,
3 opponent kings, 4 the piece that must continue a jump (if any), 5 the no-progress count
(plies / 80, the whole plane), 6 the earlier occurrences of the current position / 2 (0 the
first time, 0.5 the second; the whole plane). Row 0 is the player's own back row, columns as in the diagram
(for Black, column 0 is file a).

Internally the board is three bitboards (Black's pieces, White's pieces, kings) on a 35-bit
layout with ghost bits 8, 17 and 26, where the four diagonal steps are the constant shifts +4,
+5, -5 and -4, and turning the board is bit i <-> bit 34 - i.
"""

from __future__ import annotations

import math
import re
from collections.abc import Hashable, Sequence
from importlib import resources
from typing import Any

import numpy as np

import games.checkers.pdn as pdn
import games.checkers.view as view
from games.base import TERMINAL, Game, IllegalActionError, NotationError, State, as_action, turns
from games.checkers.geometry import (
    BIT_OF_SQUARE,
    CROWN,
    DIRECTION_SHIFT,
    SQUARE_OF_BIT,
    VALID,
    on_board,
    square_row_col,
    squares_of,
)
from games.checkers.pdn_text import DEFAULT_TAGS, game_text
from games.render import paint, reverse

NUM_SQUARES = 32
NUM_ACTIONS = 128
NO_PROGRESS_LIMIT = 80  # plies without capture or man move -> draw
MAX_DECISIONS = 191 + 192 * NO_PROGRESS_LIMIT

# --- move tables (the board layout is games.checkers.geometry) -----------------------------

MAN_DIRS = ((0, 1), (2, 3))  # absolute directions a man of each colour moves in
KING_DIRS = (0, 1, 2, 3)


# Per absolute action id (source - 1) * 4 + direction, as Black's frame numbers it.
_STEP_DST: list[int] = [0] * 128  # destination bit index, or -1
_JUMP_OVER: list[int] = [0] * 128  # jumped bit index, or -1
_JUMP_LAND: list[int] = [0] * 128  # landing bit index, or -1
for _a in range(128):
    _src = BIT_OF_SQUARE[_a // 4 + 1]
    _d = DIRECTION_SHIFT[_a % 4]
    _STEP_DST[_a] = _src + _d if on_board(_src + _d) else -1
    _ok = on_board(_src + _d) and on_board(_src + 2 * _d)
    _JUMP_OVER[_a] = _src + _d if _ok else -1
    _JUMP_LAND[_a] = _src + 2 * _d if _ok else -1

# _BASE[player][bit_length] = the frame id of direction 0 from that bit (Black adds d, White subtracts).
_BASE0 = [0] * 36
_BASE1 = [0] * 36
for _i in range(35):
    if SQUARE_OF_BIT[_i]:
        _BASE0[_i + 1] = (SQUARE_OF_BIT[_i] - 1) * 4
        _BASE1[_i + 1] = 127 - (SQUARE_OF_BIT[_i] - 1) * 4

# Jumps from each bit index, per piece kind: (absolute id, over bit, land bit, land index).
_JUMPS: dict[tuple[int, ...], list[tuple[tuple[int, int, int, int], ...]]] = {}
for _dirs in (MAN_DIRS[0], MAN_DIRS[1], KING_DIRS):
    table = []
    for _i in range(35):
        entries = []
        if SQUARE_OF_BIT[_i]:
            for _dd in _dirs:
                _a = (SQUARE_OF_BIT[_i] - 1) * 4 + _dd
                if _JUMP_LAND[_a] >= 0:
                    entries.append((_a, 1 << _JUMP_OVER[_a], 1 << _JUMP_LAND[_a], _JUMP_LAND[_a]))
        table.append(tuple(entries))
    _JUMPS[_dirs] = table
_MAN_JUMPS = (_JUMPS[MAN_DIRS[0]], _JUMPS[MAN_DIRS[1]])
_KING_JUMPS = _JUMPS[KING_DIRS]

# Observation: cell (row * 8 + col) of each square's bit in each player's view.
_OBS_BITS = np.array([BIT_OF_SQUARE[s] for s in range(1, 33)], dtype=np.int64)  # [32] bit index per square
_OBS_CELLS = []
for _player in (0, 1):
    cells = []
    for _s in range(1, 33):
        _r, _c = square_row_col(_s if _player == 0 else 33 - _s)
        cells.append(_r * 8 + _c)
    _OBS_CELLS.append(np.array(cells, dtype=np.int64))  # [32]


def _or_list(items: Sequence[str]) -> str:
    """'a', 'a or b', 'a, b or c'."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def _code(black: int, white: int, kings: int, player: int) -> int:
    return black | white << 35 | kings << 70 | player << 105


# --- move generation on raw bitboards ----------------------------------------------------------


def _gen(black: int, white: int, kings: int, player: int) -> tuple[list[int], bool]:
    """(sorted frame ids, whether they are jumps) at the start of a turn."""
    empty = VALID ^ (black | white)
    if player == 0:
        me, opp = black, white
        mk = me & kings
        m0 = me & (opp >> 4) & (empty >> 8)
        m1 = me & (opp >> 5) & (empty >> 10)
        m2 = mk & (opp << 5) & (empty << 10)
        m3 = mk & (opp << 4) & (empty << 8)
        jump = bool(m0 | m1 | m2 | m3)
        if not jump:
            m0 = me & (empty >> 4)
            m1 = me & (empty >> 5)
            m2 = mk & (empty << 5)
            m3 = mk & (empty << 4)
        base = _BASE0
        ids = []
        while m0:
            low = m0 & -m0
            ids.append(base[low.bit_length()])
            m0 ^= low
        while m1:
            low = m1 & -m1
            ids.append(base[low.bit_length()] + 1)
            m1 ^= low
        while m2:
            low = m2 & -m2
            ids.append(base[low.bit_length()] + 2)
            m2 ^= low
        while m3:
            low = m3 & -m3
            ids.append(base[low.bit_length()] + 3)
            m3 ^= low
    else:
        me, opp = white, black
        mk = me & kings
        m0 = mk & (opp >> 4) & (empty >> 8)
        m1 = mk & (opp >> 5) & (empty >> 10)
        m2 = me & (opp << 5) & (empty << 10)
        m3 = me & (opp << 4) & (empty << 8)
        jump = bool(m0 | m1 | m2 | m3)
        if not jump:
            m0 = mk & (empty >> 4)
            m1 = mk & (empty >> 5)
            m2 = me & (empty << 5)
            m3 = me & (empty << 4)
        base = _BASE1
        ids = []
        while m0:
            low = m0 & -m0
            ids.append(base[low.bit_length()])
            m0 ^= low
        while m1:
            low = m1 & -m1
            ids.append(base[low.bit_length()] - 1)
            m1 ^= low
        while m2:
            low = m2 & -m2
            ids.append(base[low.bit_length()] - 2)
            m2 ^= low
        while m3:
            low = m3 & -m3
            ids.append(base[low.bit_length()] - 3)
            m3 ^= low
    ids.sort()
    return ids, jump


def _continuations(me: int, opp: int, empty: int, idx: int, table: list) -> list[int]:
    """Absolute ids of the jumps available to the piece on bit `idx`."""
    return [a for a, ob, lb, _ in table[idx] if opp & ob and empty & lb]


def _jump_count(me: int, opp: int, kings: int, idx: int, player: int, is_king: bool) -> int:
    """Number of complete jump paths from the piece on bit `idx` (which must be able to jump)."""
    table = _KING_JUMPS if is_king else _MAN_JUMPS[player]
    crown = CROWN[player]
    empty = VALID ^ (me | opp)
    n = 0
    bit = 1 << idx
    for _, ob, lb, li in table[idx]:
        if opp & ob and empty & lb:
            if not is_king and lb & crown:
                n += 1
                continue
            me2 = me ^ bit ^ lb
            opp2 = opp ^ ob
            empty2 = empty ^ bit ^ lb ^ ob
            if any(opp2 & ob2 and empty2 & lb2 for _, ob2, lb2, _ in table[li]):
                n += _jump_count(me2, opp2, kings, li, player, is_king)
            else:
                n += 1
    return n


def _jump_ends(me: int, opp: int, kings: int, idx: int, player: int, is_king: bool, out: list) -> None:
    """Append (me, opp, kings) after every complete jump path from bit `idx`."""
    table = _KING_JUMPS if is_king else _MAN_JUMPS[player]
    crown = CROWN[player]
    empty = VALID ^ (me | opp)
    bit = 1 << idx
    for _, ob, lb, li in table[idx]:
        if opp & ob and empty & lb:
            me2 = me ^ bit ^ lb
            opp2 = opp ^ ob
            k2 = kings & ~ob
            if is_king:
                k2 ^= bit | lb
            elif lb & crown:
                out.append((me2, opp2, k2 | lb))
                continue
            empty2 = empty ^ bit ^ lb ^ ob
            if any(opp2 & ob2 and empty2 & lb2 for _, ob2, lb2, _ in table[li]):
                _jump_ends(me2, opp2, k2, li, player, is_king, out)
            else:
                out.append((me2, opp2, k2))


def _raw_turns(black: int, white: int, kings: int, player: int) -> list[tuple[int, int, int, bool]]:
    """(black, white, kings, irreversible) after every complete turn, jump paths counted apart."""
    ids, jump = _gen(black, white, kings, player)
    me, opp = (black, white) if player == 0 else (white, black)
    out: list = []
    if jump:
        ends: list = []
        for src in sorted({(a if player == 0 else 127 - a) >> 2 for a in ids}):
            idx = BIT_OF_SQUARE[src + 1]
            _jump_ends(me, opp, kings, idx, player, bool(kings >> idx & 1), ends)
        for m, o, k in ends:
            out.append((m, o, k, True) if player == 0 else (o, m, k, True))
        return out
    crown = CROWN[player]
    for a in ids:
        absid = a if player == 0 else 127 - a
        src = BIT_OF_SQUARE[(absid >> 2) + 1]
        sb = 1 << src
        db = 1 << _STEP_DST[absid]
        m = me ^ sb ^ db
        if kings & sb:
            k = kings ^ sb ^ db
            irreversible = False
        else:
            k = kings | db if db & crown else kings
            irreversible = True
        out.append((m, opp, k, irreversible) if player == 0 else (opp, m, k, irreversible))
    return out


def _count_turns(black: int, white: int, kings: int, player: int) -> int:
    """Number of complete turns (jump paths counted apart) without building afterstates."""
    ids, jump = _gen(black, white, kings, player)
    if not jump:
        return len(ids)
    me, opp = (black, white) if player == 0 else (white, black)
    n = 0
    for src in {(a if player == 0 else 127 - a) >> 2 for a in ids}:
        idx = BIT_OF_SQUARE[src + 1]
        n += _jump_count(me, opp, kings, idx, player, bool(kings >> idx & 1))
    return n


def _fast_perft(black: int, white: int, kings: int, player: int, hist: tuple, depth: int) -> int:
    """perft on raw bitboards with the draw rules applied exactly (see `CheckersState`)."""
    if depth == 1:
        return _count_turns(black, white, kings, player)
    total = 0
    nxt = 1 - player
    for b, w, k, irreversible in _raw_turns(black, white, kings, player):
        code = b | w << 35 | k << 70 | nxt << 105
        if irreversible:
            h = (code,)
        else:
            h = hist + (code,)
            if len(h) > NO_PROGRESS_LIMIT or h.count(code) >= 3:
                continue  # a draw: no turns follow
        total += _fast_perft(b, w, k, nxt, h, depth - 1)
    return total


# --- the game -----------------------------------------------------------------------------------

_NOTATION_HELP = (
    "checkers moves are squares 1-32 joined by '-' for a step (11-15) or 'x' for jumps "
    "(22x15, 15x22x29; a capture may be written from-to only, 15x29, when only one path fits)"
)
_FEN_HELP = "a PDN FEN looks like 'W:W21,22,K30:B1,2,K5' (side to move, then each colour's squares; K marks kings)"
_MOVE_RE = re.compile(r"^\s*(\d{1,2})\s*(?:([-x])\s*(\d{1,2})\s*((?:x\s*\d{1,2}\s*)*))?$")


class Checkers(Game):
    """English draughts / American checkers (8x8, no flying kings, mandatory capture)."""

    name = "checkers"
    num_actions = NUM_ACTIONS
    observation_shape = (7, 8, 8)
    max_payoff = 1.0
    has_chance = False
    max_game_length = MAX_DECISIONS
    player_names = ("Black", "White")
    record_format = "pdn"
    has_move_priority = True

    def initial_state(self) -> CheckersState:
        """The standard start: Black on 1-12, White on 21-32, Black to move."""
        black = sum(1 << BIT_OF_SQUARE[s] for s in range(1, 13))
        white = sum(1 << BIT_OF_SQUARE[s] for s in range(21, 33))
        return CheckersState(self, black, white, 0, 0, -1, (_code(black, white, 0, 0),))

    def from_fen(self, text: str) -> CheckersState:
        """The position of a PDN FEN such as 'W:W21,22,K30:B1,2,K5' (ranges like 1-12 allowed).

        The position starts a fresh history: no repetitions, no-progress count 0.
        """
        if not isinstance(text, str):
            raise ValueError(f"FEN must be a string; {_FEN_HELP}")
        t = text.strip().rstrip(".").replace(" ", "")
        fields = t.split(":")
        if len(fields) != 3 or fields[0].upper() not in ("B", "W"):
            raise ValueError(f"bad FEN {text!r}: expected 3 fields separated by ':'; {_FEN_HELP}")
        player = 0 if fields[0].upper() == "B" else 1
        boards = {"B": [0, 0], "W": [0, 0]}  # colour -> [men/kings bits, kings bits]
        seen_colours = set()
        for field in fields[1:]:
            if not field or field[0].upper() not in ("B", "W"):
                raise ValueError(f"bad FEN {text!r}: field {field!r} must start with B or W; {_FEN_HELP}")
            colour = field[0].upper()
            if colour in seen_colours:
                raise ValueError(f"bad FEN {text!r}: colour {colour} appears twice")
            seen_colours.add(colour)
            body = field[1:]
            for item in filter(None, body.split(",")):
                king = item[0].upper() == "K"
                spec = item[1:] if king else item
                m = re.fullmatch(r"(\d{1,2})(?:-(\d{1,2}))?", spec)
                if not m:
                    raise ValueError(f"bad FEN {text!r}: cannot read square {item!r}; {_FEN_HELP}")
                lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
                if not (1 <= lo <= hi <= 32):
                    raise ValueError(f"bad FEN {text!r}: square {item!r} is outside 1-32")
                for s in range(lo, hi + 1):
                    bit = 1 << BIT_OF_SQUARE[s]
                    if (boards["B"][0] | boards["W"][0]) & bit:
                        raise ValueError(f"bad FEN {text!r}: square {s} is given twice")
                    boards[colour][0] |= bit
                    if king:
                        boards[colour][1] |= bit
        black, white = boards["B"][0], boards["W"][0]
        kings = boards["B"][1] | boards["W"][1]
        if (black & ~kings & CROWN[0]) or (white & ~kings & CROWN[1]):
            raise ValueError(f"bad FEN {text!r}: a man stands on its own crowning row (it should be a king)")
        return CheckersState(self, black, white, kings, player, -1, (_code(black, white, kings, player),))

    def parse_position(self, text: str) -> CheckersState:
        """A position from a PDN FEN (see `from_fen`); NotationError saying what a FEN looks like."""
        try:
            return self.from_fen(text)
        except NotationError:
            raise
        except ValueError as e:
            raise NotationError(str(e)) from None

    def pdn_fields(
        self,
        actions: Sequence[int],
        start: State | None = None,
        result: str | None = None,
        tags: dict[str, str] | None = None,
    ) -> tuple[dict[str, str], list[str], str]:
        """(PDN tags, one move text per complete turn, result) of a game played from `start`.

        The result, unless given, is read from the final state ('*' if unfinished); the tags are
        the standard ones ('?' where not given), then `tags`, Result, GameType 21 and, for a game
        not from the standard start, SetUp and FEN. ValueError if the actions end inside a multi-jump.
        """
        state = start if start is not None else self.initial_state()
        if not isinstance(state, CheckersState):
            raise TypeError(f"not a checkers state: {state!r}")
        first = state
        moves: list[str] = []
        squares: list[int] = []
        jump = False
        for a in actions:
            mover = state.current_player
            src, dst, is_jump = state.action_squares(a)
            if not squares:
                squares, jump = [src], is_jump
            squares.append(dst)
            state = state.apply(a)
            if state.current_player != mover:
                moves.append(("x" if jump else "-").join(str(s) for s in squares))
                squares = []
        if squares:
            raise ValueError("the actions end in the middle of a multi-jump")
        if result is None:
            if state.is_terminal():
                w = state.winner()
                result = "1-0" if w == 0 else "0-1" if w == 1 else "1/2-1/2"
            else:
                result = "*"
        all_tags = dict(DEFAULT_TAGS)
        all_tags.update(tags or {})
        all_tags["Result"] = result
        all_tags["GameType"] = "21"
        if first.key() != self.initial_state().key():
            all_tags["SetUp"] = "1"
            all_tags["FEN"] = first.to_fen()
        return all_tags, moves, result

    def resignation_tags(self, state: State, resigner: int, note: str) -> dict[str, str]:
        """PDN's result of a resigned game ('1-0': Black, the first player, won) and a Termination tag saying so."""
        return {"Result": "0-1" if resigner == 0 else "1-0", "Termination": note}

    def record_text(
        self, actions: Sequence[int], start: State | None = None, tags: dict[str, str] | None = None
    ) -> str:
        """The game as PDN (GameType 21): the seven standard tags, FEN when set up, the movetext.

        A Result tag in `tags` is the game's result (e.g. a forfeit); otherwise it is read from the end.
        """
        all_tags, moves, result = self.pdn_fields(actions, start, (tags or {}).get("Result"), tags)
        fen = all_tags.get("FEN")
        first = self.from_fen(fen) if fen else self.initial_state()
        return game_text(all_tags, moves, result, first.mover == 0)

    def parse_records(self, text: str) -> list[tuple[State, list[int], dict[str, str]]]:
        """Every game of a PDN text as (start, actions, tags); ValueError naming the line for bad input."""
        out = []
        for g in pdn.reads(text, self):
            out.append((g.start(), g.actions(), dict(g.tags)))
        if not out:
            raise NotationError('no PDN game in the text (a game is tags like [Event "..."] and moves like 11-15)')
        return out

    def opening_book(self) -> list[tuple[int, ...]]:
        """The 156 playable ACF three-move ballots as action sequences (the arena plays each twice)."""
        return [tuple(actions) for _, actions in opening_actions("ballot3", self)]

    def board_view(self, state: State) -> dict[str, Any]:
        """{"kind": "checkers", "squares": {"1".."32": "b"|"B"|"w"|"W"|""}, "to_move"} (games/checkers/view.py)."""
        if not isinstance(state, CheckersState):
            raise TypeError(f"not a checkers state: {state!r}")
        return view.board_view(state)

    def action_squares(self, state: State, action: int) -> list[str | None]:
        """[from, to] of one legal step or single jump, e.g. ["9", "13"] or ["15", "22"] (games/checkers/view.py)."""
        if not isinstance(state, CheckersState):
            raise TypeError(f"not a checkers state: {state!r}")
        return view.action_squares(state, action)

    def heuristic(self, state: State) -> float:
        """Material (man 1, king 1.5) plus small positional terms, from the mover's view, in [-0.9, 0.9]."""
        if not isinstance(state, CheckersState):
            raise TypeError(f"not a checkers state: {state!r}")
        if state._player == TERMINAL:
            return 0.0
        return state.heuristic()

    def move_priority(self, state: State, action: int) -> int:
        """Search-ordering hint: jumps first (those that crown or continue higher), then crowning steps."""
        if not isinstance(state, CheckersState):
            raise TypeError(f"not a checkers state: {state!r}")
        return state.move_priority(action)

    def perft(self, state: State, depth: int) -> int:
        """perft by a bitboard counter (the draw rules applied exactly); last ply counted, not built."""
        if not isinstance(state, CheckersState):
            return super().perft(state, depth)
        if depth == 0:
            return 1
        if state._player == TERMINAL:
            return 0
        if state.jumper >= 0:
            ts = turns(state)
            if depth == 1:
                return len(ts)
            return sum(self.perft(t.afterstate, depth - 1) for t in ts)
        return _fast_perft(state.black, state.white, state.kings, state._player, state.hist, depth)


class CheckersState(State):
    """A checkers position: bitboards, mover, the jumping piece and the history since progress."""

    __slots__ = ("game", "black", "white", "kings", "_player", "mover", "jumper", "hist", "_legal", "_jump", "_end")

    def __init__(
        self,
        game: Checkers,
        black: int,
        white: int,
        kings: int,
        player: int,
        jumper: int,
        hist: tuple[int, ...],
    ):
        self.game = game
        self.black = black
        self.white = white
        self.kings = kings
        self.mover = player  # the side whose turn it is (kept at terminal states too)
        self.jumper = jumper  # bit index of the piece that must jump on, or -1
        self.hist = hist  # position codes since the last capture or man move, current last
        if jumper >= 0:
            me, opp = (black, white) if player == 0 else (white, black)
            table = _KING_JUMPS if kings >> jumper & 1 else _MAN_JUMPS[player]
            absids = _continuations(me, opp, VALID ^ (black | white), jumper, table)
            self._legal = sorted(absids) if player == 0 else sorted(127 - a for a in absids)
            self._jump = True
            self._end = ""
            self._player = player
            return
        legal, self._jump = _gen(black, white, kings, player)
        if not legal:
            self._legal, self._player, self._end = [], TERMINAL, "no move"
        elif len(hist) > NO_PROGRESS_LIMIT:
            self._legal, self._player, self._end = [], TERMINAL, "80 plies without capture or man move"
        elif len(hist) > 4 and hist.count(hist[-1]) >= 3:
            self._legal, self._player, self._end = [], TERMINAL, "threefold repetition"
        else:
            self._legal, self._player, self._end = legal, player, ""

    # --- the interface ---

    @property
    def current_player(self) -> int:
        """0 (Black) or 1 (White) to move, or TERMINAL."""
        return self._player

    def is_terminal(self) -> bool:
        """Whether the game is over (no move for the mover, or a draw)."""
        return self._player == TERMINAL

    def is_chance(self) -> bool:
        """Never: checkers has no chance."""
        return False

    def legal_actions(self) -> list[int]:
        """Sorted frame ids of the legal steps or jumps (only jumps when one exists)."""
        return list(self._legal)

    def apply(self, action: int) -> CheckersState:
        """The state after one step or one single jump."""
        if type(action) is not int:
            action = as_action(action, self)
        if action not in self._legal:
            raise self.illegal(action)
        player = self._player
        absid = action if player == 0 else 127 - action
        src = BIT_OF_SQUARE[(absid >> 2) + 1]
        sb = 1 << src
        black, white, kings = self.black, self.white, self.kings
        if not self._jump:
            db = 1 << _STEP_DST[absid]
            if player == 0:
                black ^= sb | db
            else:
                white ^= sb | db
            nxt = 1 - player
            code_hist = self.hist
            if kings & sb:
                kings ^= sb | db
                code = black | white << 35 | kings << 70 | nxt << 105
                hist = code_hist + (code,)
            else:
                if db & CROWN[player]:
                    kings |= db
                hist = (black | white << 35 | kings << 70 | nxt << 105,)
            return CheckersState(self.game, black, white, kings, nxt, -1, hist)
        ob = 1 << _JUMP_OVER[absid]
        li = _JUMP_LAND[absid]
        lb = 1 << li
        if player == 0:
            black ^= sb | lb
            white ^= ob
            opp = white
        else:
            white ^= sb | lb
            black ^= ob
            opp = black
        kings &= ~ob
        if kings & sb:
            kings ^= sb | lb
            table = _KING_JUMPS
        elif lb & CROWN[player]:
            kings |= lb
            table = None  # crowned: the move ends
        else:
            table = _MAN_JUMPS[player]
        if table is not None:
            empty = VALID ^ (black | white)
            for _, ob2, lb2, _ in table[li]:
                if opp & ob2 and empty & lb2:
                    return CheckersState(
                        self.game, black, white, kings, player, li, (_code(black, white, kings, player),)
                    )
        nxt = 1 - player
        return CheckersState(self.game, black, white, kings, nxt, -1, (_code(black, white, kings, nxt),))

    def returns(self) -> tuple[float, float]:
        """(1, -1) if Black won, (-1, 1) if White won, (0, 0) for a draw or an unfinished game."""
        if self._end == "no move":
            return (-1.0, 1.0) if self.mover == 0 else (1.0, -1.0)
        return (0.0, 0.0)

    @property
    def end_reason(self) -> str:
        """Why the game ended ('no move', 'threefold repetition', '80 plies ...'), or ''."""
        return self._end

    @property
    def no_progress(self) -> int:
        """Plies since the last capture or man move."""
        return len(self.hist) - 1

    def winner(self) -> int:
        """0 or 1 for the winner, -1 for a draw or an unfinished game."""
        if self._end == "no move":
            return 1 - self.mover
        return -1

    def observation(self, player: int) -> np.ndarray:
        """float32 [7, 8, 8] from `player`'s view (see the module docstring)."""
        own, opp = (self.black, self.white) if player == 0 else (self.white, self.black)
        k = self.kings
        cells = _OBS_CELLS[player]
        obs = np.zeros((7, 64), dtype=np.float32)  # [plane, row * 8 + col]
        for plane, mask in enumerate((own & ~k, own & k, opp & ~k, opp & k)):
            if mask:
                obs[plane, cells] = (mask >> _OBS_BITS) & 1
        if self.jumper >= 0:
            obs[4, cells[SQUARE_OF_BIT[self.jumper] - 1]] = 1.0
        obs[5] = (len(self.hist) - 1) / NO_PROGRESS_LIMIT
        if self.jumper < 0:
            obs[6] = (self.hist.count(self.hist[-1]) - 1) / 2
        return obs.reshape(7, 8, 8)

    def key(self) -> Hashable:
        """(jumping piece or -1, position codes since the last capture or man move, current last).

        The codes hold pieces, kings and side to move, so the key covers the legal moves, the
        repetition counts and the no-progress count (the history's length).
        """
        return (self.jumper, self.hist)

    def action_to_string(self, action: int) -> str:
        """'11-15' for a step, '22x15' for a single jump (absolute square numbers)."""
        player = self.mover
        absid = action if player == 0 else 127 - action
        if not (0 <= absid < 128):
            raise IllegalActionError(f"action {action!r} is not a checkers action id (0-127)")
        src = absid // 4 + 1
        land, dst = _JUMP_LAND[absid], _STEP_DST[absid]
        if (self._jump or dst < 0) and land >= 0:
            return f"{src}x{SQUARE_OF_BIT[land]}"
        return f"{src}-{SQUARE_OF_BIT[dst]}" if dst >= 0 else f"{src}-?"

    def action_squares(self, action: int) -> tuple[int, int, bool]:
        """(from square, to square, is a jump) of a legal action, in absolute numbering."""
        absid = action if self.mover == 0 else 127 - action
        if self._jump:
            return absid // 4 + 1, SQUARE_OF_BIT[_JUMP_LAND[absid]], True
        return absid // 4 + 1, SQUARE_OF_BIT[_STEP_DST[absid]], False

    def _frame_id(self, square: int, absdir: int) -> int:
        a = (square - 1) * 4 + absdir
        return a if self.mover == 0 else 127 - a

    def parse_move(self, text: str) -> list[int]:
        """Actions for '11-15', '22x15', '15x22x29' or an unambiguous from-to capture '15x29'."""
        if not isinstance(text, str):
            raise NotationError(f"cannot read move {text!r}: {_NOTATION_HELP}")
        m = _MOVE_RE.match(text)
        if not m or m.group(2) is None:
            raise NotationError(f"cannot read move {text!r}: {_NOTATION_HELP}")
        squares = [int(m.group(1)), int(m.group(3))] + [int(x) for x in re.findall(r"\d+", m.group(4) or "")]
        if any(not 1 <= s <= 32 for s in squares):
            raise NotationError(f"cannot read move {text!r}: squares are numbered 1-32; {_NOTATION_HELP}")
        if self._player == TERMINAL:
            raise self.game_over()
        move = text.strip()
        if m.group(2) == "-":
            if len(squares) != 2:
                raise NotationError(f"cannot read move {text!r}: {_NOTATION_HELP}")
            action = self._step_action(squares[0], squares[1])
            if action is None:
                raise NotationError(
                    f"cannot read move {text!r}: {squares[0]} and {squares[1]} are not diagonal neighbours"
                )
            if action not in self._legal or self._jump:  # a step id is also the jump id in that direction
                raise IllegalActionError(self._refusal(move, squares, jump=False))
            return [action]
        # jumps
        if len(squares) == 2:
            action = self._jump_action(squares[0], squares[1])
            if action is not None and action in self._legal and self._jump:
                return [action]
            paths = [p for p in self._paths_from(squares[0]) if p[-1][1] == squares[1]]
            if not paths:
                if action is None and not self._jump_geometry(squares[0], squares[1]):
                    raise NotationError(
                        f"cannot read move {text!r}: no jump path can lead from {squares[0]} to {squares[1]}"
                    )
                raise IllegalActionError(self._refusal(move, squares, jump=True))
            if len(paths) > 1:
                named = ", ".join("x".join([str(squares[0])] + [str(s) for _, s in p]) for p in paths)
                raise NotationError(f"move {text!r} is ambiguous: it can be played as {named}; write the full path")
            return [a for a, _ in paths[0]]
        actions = []
        state: CheckersState = self
        for a_sq, b_sq in zip(squares, squares[1:], strict=False):
            action = state._jump_action(a_sq, b_sq)
            if action is None:
                raise NotationError(f"cannot read move {text!r}: {a_sq}x{b_sq} is not a single jump; {_NOTATION_HELP}")
            if state._player != self._player or action not in state._legal or not state._jump:
                raise IllegalActionError(self._refusal(move, squares, jump=True))
            actions.append(action)
            state = state.apply(action)
        return actions

    # --- why move text is refused, in the game's words ---

    def _refusal(self, move: str, squares: list[int], jump: bool) -> str:
        """Why `move` (read as `squares`, a step or jumps) is not legal here, in one line."""
        src = squares[0]
        if self.jumper >= 0 and src != SQUARE_OF_BIT[self.jumper]:
            return f"the jump must continue: {_or_list(self.turn_texts())}"
        if not self._own(src):
            return f"no piece of yours on {src}"
        if not jump:
            if self._jump:
                return f"a capture is mandatory: {_or_list(self.turn_texts())}"
            return f"{move} is not a move: {self._step_problem(src, squares[1]) or 'it is not legal here'}"
        state: CheckersState = self
        for i, (a_sq, b_sq) in enumerate(zip(squares, squares[1:], strict=False)):
            if i and (state._player != self._player or state.jumper < 0):
                crowned = state.kings >> BIT_OF_SQUARE[a_sq] & 1 and not self.kings >> BIT_OF_SQUARE[src] & 1
                if crowned:
                    return f"{move} is not a move: the man is crowned on {a_sq} and the move ends there"
                return f"{move} is not a move: the jump ends on {a_sq}"
            action = state._jump_action(a_sq, b_sq)
            if action is None:  # a from-to capture that no path fits
                if not self._jump:
                    return f"{move} is not a move: there is no capture to make"
                if self._paths_from(src):
                    return f"{move} is not a move: the captures from {src} are {_or_list(self.turn_texts(src))}"
                return f"{src} cannot capture; a capture is mandatory: {_or_list(self.turn_texts())}"
            problem = state._hop_problem(a_sq, b_sq)
            if problem:
                return f"{move} is not a move: {problem}"
            if action not in state._legal:
                break
            state = state.apply(action)
        return f"{move} is not legal here"

    def _own(self, square: int) -> bool:
        """Whether the mover has a piece on `square`."""
        mine = self.black if self.mover == 0 else self.white
        return bool(mine >> BIT_OF_SQUARE[square] & 1)

    def _step_problem(self, src: int, dst: int) -> str | None:
        """What stops the mover's piece on `src` from stepping to its neighbour `dst`, if anything."""
        action = self._step_action(src, dst)
        assert action is not None
        absid = action if self.mover == 0 else 127 - action
        if not self.kings >> BIT_OF_SQUARE[src] & 1 and absid % 4 not in MAN_DIRS[self.mover]:
            return "men move forward only"
        if (self.black | self.white) >> BIT_OF_SQUARE[dst] & 1:
            return f"{dst} is occupied"
        return None

    def _hop_problem(self, src: int, land: int) -> str | None:
        """What stops the mover's piece on `src` from jumping to `land` (two diagonal steps away), if anything."""
        action = self._jump_action(src, land)
        assert action is not None
        absid = action if self.mover == 0 else 127 - action
        if not self.kings >> BIT_OF_SQUARE[src] & 1 and absid % 4 not in MAN_DIRS[self.mover]:
            return "men capture forward only"
        over = _JUMP_OVER[absid]
        theirs = self.white if self.mover == 0 else self.black
        if not theirs >> over & 1:
            return f"no {self.game.player_names[1 - self.mover]} piece on {SQUARE_OF_BIT[over]} to jump"
        if (self.black | self.white) >> BIT_OF_SQUARE[land] & 1:
            return f"{land} is occupied"
        return None

    def turn_texts(self, src: int | None = None) -> list[str]:
        """Every legal complete move (the rest of the turn when mid-jump) in notation, optionally only from `src`."""
        out: list[str] = []
        for t in turns(self):
            state: CheckersState = self
            squares: list[int] = []
            jump = False
            for a in t.actions:
                a_sq, b_sq, jump = state.action_squares(a)
                squares = squares or [a_sq]
                squares.append(b_sq)
                state = state.apply(a)
            text = ("x" if jump else "-").join(map(str, squares))
            if (src is None or squares[0] == src) and text not in out:
                out.append(text)
        return out

    def _step_action(self, src: int, dst: int) -> int | None:
        for d in range(4):
            a = (src - 1) * 4 + d
            if _STEP_DST[a] >= 0 and SQUARE_OF_BIT[_STEP_DST[a]] == dst:
                return a if self.mover == 0 else 127 - a
        return None

    def _jump_action(self, src: int, land: int) -> int | None:
        for d in range(4):
            a = (src - 1) * 4 + d
            if _JUMP_LAND[a] >= 0 and SQUARE_OF_BIT[_JUMP_LAND[a]] == land:
                return a if self.mover == 0 else 127 - a
        return None

    @staticmethod
    def _jump_geometry(src: int, dst: int) -> bool:
        """Whether a chain of jumps could join the squares (both coordinates differ by even steps)."""
        (r0, c0), (r1, c1) = square_row_col(src), square_row_col(dst)
        return (r1 - r0) % 2 == 0 and (c1 - c0) % 2 == 0

    def _paths_from(self, src: int) -> list[list[tuple[int, int]]]:
        """Jump paths (prefixes included) starting from `src`: lists of (action, landing square)."""
        if not self._jump or self._player == TERMINAL:
            return []
        out: list[list[tuple[int, int]]] = []

        def walk(state: CheckersState, path: list[tuple[int, int]]) -> None:
            for a in state._legal:
                s, land, _ = state.action_squares(a)
                if not path and s != src:
                    continue
                p = path + [(a, land)]
                out.append(p)
                child = state.apply(a)
                if child._player == self._player and child.jumper >= 0:
                    walk(child, p)

        walk(self, [])
        return out

    # --- extras ---

    def to_fen(self) -> str:
        """The position as a PDN FEN, e.g. 'B:W21,22,K30:B1,2,K5' (history is not included)."""
        side = "B" if self.mover == 0 else "W"

        def listing(mask: int) -> str:
            return ",".join(("K" if self.kings >> BIT_OF_SQUARE[s] & 1 else "") + str(s) for s in squares_of(mask))

        return f"{side}:W{listing(self.white)}:B{listing(self.black)}"

    def heuristic(self) -> float:
        """Material (man 1, king 1.5), back-row guard and advancement, from the mover's view."""
        k = self.kings
        b, w = self.black, self.white
        bm, bk, wm, wk = (b & ~k).bit_count(), (b & k).bit_count(), (w & ~k).bit_count(), (w & k).bit_count()
        material = (bm + 1.5 * bk) - (wm + 1.5 * wk)
        total = bm + 1.5 * bk + wm + 1.5 * wk
        # Positional: men guarding their back row, men advanced, pieces in the centre.
        back = (b & _BACK[0]).bit_count() - (w & _BACK[1]).bit_count()
        adv = sum(((b & ~k) & m).bit_count() * r for r, m in _ROWS[0]) - sum(
            ((w & ~k) & m).bit_count() * r for r, m in _ROWS[1]
        )
        centre = (b & _CENTRE).bit_count() - (w & _CENTRE).bit_count()
        score = material / max(total, 1.0) * 6.0 + 0.1 * back + 0.02 * adv + 0.05 * centre
        value = math.tanh(score / 3.0) * 0.9
        return value if self.mover == 0 else -value

    def move_priority(self, action: int) -> int:
        """2 for jumps (3 if they crown), 1 for a step that crowns, 0 otherwise."""
        absid = action if self.mover == 0 else 127 - action
        src = BIT_OF_SQUARE[(absid >> 2) + 1]
        is_man = not self.kings >> src & 1
        if self._jump:
            return 3 if is_man and (1 << _JUMP_LAND[absid]) & CROWN[self.mover] else 2
        return 1 if is_man and (1 << _STEP_DST[absid]) & CROWN[self.mover] else 0

    def turn_to_string(self, actions: Sequence[int]) -> str:
        """A whole turn (or its beginning) in standard notation: '11-15', '15x22x29'."""
        state: CheckersState = self
        squares: list[int] = []
        jump = False
        for a in actions:
            if a not in state._legal:
                raise state.illegal(a)
            src, dst, jump = state.action_squares(a)
            squares = squares or [src]
            squares.append(dst)
            state = state.apply(a)
        return ("x" if jump else "-").join(str(q) for q in squares)

    def result_text(self) -> str:
        """'Black wins (White has no move)', 'draw (threefold repetition)', or '' before the end."""
        if self._player != TERMINAL:
            return ""
        if self._end == "no move":
            return f"{('White', 'Black')[self.mover]} wins ({('Black', 'White')[self.mover]} has no move)"
        return f"draw ({self._end})"

    def _last_squares(self, last: Sequence[int]) -> set[int]:
        """The squares of the last turn (played by the other side, ids in its frame)."""
        if not last:
            return set()
        player = 1 - self.mover if self.jumper < 0 else self.mover
        mine = self.black if player == 0 else self.white
        squares = set()
        for i, a in enumerate(last):
            if not 0 <= a < 128:
                return set()
            absid = a if player == 0 else 127 - a
            squares.add(absid // 4 + 1)
            step = _STEP_DST[absid]
            is_step = len(last) == 1 and step >= 0 and bool(mine >> step & 1)
            land = step if is_step else _JUMP_LAND[absid]
            if land >= 0:
                squares.add(SQUARE_OF_BIT[land])
            if i and _JUMP_LAND[absid] < 0:
                return set()
        return squares

    def render(
        self, viewer: int | None = None, color: bool = False, last: Sequence[int] = (), before: State | None = None
    ) -> str:
        """The board with `viewer`'s side at the bottom (White's by default), the last turn's squares
        in brackets (reverse video with colour); Black's pieces red, White's bright with colour."""
        marked = self._last_squares(last)
        flip = viewer == 0
        rows = range(7, -1, -1) if flip else range(8)
        cols = list(range(7, -1, -1)) if flip else list(range(8))
        lines = ["    +" + "-" * 24 + "+"]
        for r in rows:
            cells = []
            for c in cols:
                if (r + c) % 2 == 0:
                    cells.append("   ")
                    continue
                sq = r * 4 + c // 2 + 1
                bit = 1 << BIT_OF_SQUARE[sq]
                if self.black & bit:
                    ch = "B" if self.kings & bit else "b"
                elif self.white & bit:
                    ch = "W" if self.kings & bit else "w"
                else:
                    ch = "."
                if color and ch != ".":
                    ch = paint(ch, "red" if ch in "bB" else "white")
                if sq in marked:
                    cells.append(reverse(f" {ch}", " ") if color else f"[{ch}]")
                else:
                    cells.append(f" {ch} ")
            nums = [r * 4 + k + 1 for k in range(4)]
            label = f"{nums[3]:>2}-{nums[0]}" if flip else f"{nums[0]:>2}-{nums[3]}"
            lines.append(f"  {8 - r} |{''.join(cells)}|  {label}")
        lines.append("    +" + "-" * 24 + "+")
        lines.append(("     " + "".join(f" {'abcdefgh'[c]} " for c in cols)).rstrip())
        lines.append(str(self).splitlines()[-1])
        return "\n".join(lines)

    def __str__(self) -> str:
        lines = ["    +-----------------+"]
        for r in range(8):
            cells = []
            for c in range(8):
                if (r + c) % 2 == 0:
                    cells.append(" ")
                    continue
                s = r * 4 + c // 2 + 1
                bit = 1 << BIT_OF_SQUARE[s]
                if self.black & bit:
                    ch = "B" if self.kings & bit else "b"
                elif self.white & bit:
                    ch = "W" if self.kings & bit else "w"
                else:
                    ch = "."
                cells.append(ch)
            lo = r * 4 + 1
            lines.append(f"  {8 - r} | {' '.join(cells)} |  {lo:>2}-{lo + 3}")
        lines.append("    +-----------------+")
        lines.append("      a b c d e f g h")
        colour = "Black" if self.mover == 0 else "White"
        if self._player == TERMINAL:
            if self._end == "no move":
                lines.append(f"{'White' if self.mover == 0 else 'Black'} wins ({colour} has no move)")
            else:
                lines.append(f"draw ({self._end})")
        elif self.jumper >= 0:
            lines.append(f"{colour} to move, continuing the jump from {SQUARE_OF_BIT[self.jumper]}")
        else:
            lines.append(f"{colour} to move")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<checkers {self.to_fen()}{' jumping' if self.jumper >= 0 else ''}>"


_BACK = (sum(1 << BIT_OF_SQUARE[s] for s in range(1, 5)), sum(1 << BIT_OF_SQUARE[s] for s in range(29, 33)))
_CENTRE = sum(1 << BIT_OF_SQUARE[s] for s in (14, 15, 18, 19))
_ROWS = (
    tuple((r, sum(1 << BIT_OF_SQUARE[s] for s in range(4 * r + 1, 4 * r + 5))) for r in range(8)),
    tuple((7 - r, sum(1 << BIT_OF_SQUARE[s] for s in range(4 * r + 1, 4 * r + 5))) for r in range(8)),
)


# --- openings -----------------------------------------------------------------------------------


def ballots() -> list[tuple[int, str, bool]]:
    """The ACF three-move ballot deck: (number, 'moves', barred) for all 174 openings."""
    text = resources.files("games.checkers").joinpath("data/checkers_3move_ballots.tsv").read_text(encoding="utf-8")
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.startswith("#") or line.startswith("number"):
            continue
        parts = line.split("\t")
        if len(parts) != 3 or parts[2].strip() not in ("0", "1"):
            raise ValueError(f"checkers_3move_ballots.tsv line {lineno}: expected 'number<TAB>moves<TAB>0|1'")
        rows.append((int(parts[0]), parts[1].strip(), parts[2].strip() == "1"))
    return rows


def opening_actions(name: str = "ballot3", game: Checkers | None = None) -> list[tuple[int, list[int]]]:
    """(ballot number, action list from the start) for each playable opening of `name`."""
    if name != "ballot3":
        raise ValueError(f"unknown checkers opening set {name!r}; known: 'ballot3'")
    game = game or Checkers()
    out = []
    for number, moves, barred in ballots():
        if barred:
            continue
        state = game.initial_state()
        actions: list[int] = []
        for move in moves.split():
            acts = state.parse_move(move)
            for a in acts:
                state = state.apply(a)
            actions.extend(acts)
        out.append((number, actions))
    return out


def openings(name: str = "ballot3", game: Checkers | None = None) -> list[CheckersState]:
    """The playable openings of `name` ('ballot3': the 156 ACF three-move ballots) as states."""
    game = game or Checkers()
    states = []
    for _, actions in opening_actions(name, game):
        state = game.initial_state()
        for a in actions:
            state = state.apply(a)
        states.append(state)
    return states


def replay(moves: Sequence[str], start: CheckersState | None = None) -> CheckersState:
    """The state after the move texts `moves` (each a whole turn) from `start` or the start."""
    state = start or Checkers().initial_state()
    for move in moves:
        for a in state.parse_move(move):
            state = state.apply(a)
    return state


__all__ = ["Checkers", "CheckersState", "ballots", "opening_actions", "openings", "replay"]
