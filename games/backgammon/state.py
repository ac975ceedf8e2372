"""Backgammon positions and their rules: dice as chance nodes, gnubg notation, GNU Backgammon Position IDs.

Rules (money game, cubeless):
- Standard start, 15 checkers each: two on the 24-point, five on the 13, three on the 8, five
  on the 6, every point counted from its owner's view. There are 24 points, a bar and bearing
  off. Player 0 (X) and player 1 (O) move in opposite directions; each moves its checkers from
  its 24-point towards its 1-point, and its home board is its points 1-6. Observations, action
  ids and notation are all from the view of the player to move (points 24 -> 1, bar = 25).
- Opening: the initial state is a chance node whose 30 outcomes are the ordered non-double
  rolls (player 0's die, player 1's die), each 1/30. The player with the higher die moves
  first, playing both dice. After that every turn starts with a chance node of the 21 distinct
  rolls (non-doubles 1/18, doubles 1/36).
- Checkers on the bar must enter (on the opponent's home board: point 25 - die) before any
  other checker moves. A point held by two or more opposing checkers is blocked; landing on a
  single opposing checker (a blot) hits it to the bar; hitting is optional (choose another move).
- Doubles are played four times. A player must use both dice if any legal sequence does
  (trying both orders); if only one die can be used, the larger must be used when possible; if
  none can be used, the turn passes (the single legal action is PASS). With doubles, as many as
  possible must be played. As in GNU Backgammon, a play that bears off the last checker counts
  only the dice it used, so it is legal only if no play uses more dice.
- Bearing off only when all 15 of the mover's checkers are in its home board (or already off):
  with the exact die, or with a larger die from the highest occupied point when no checker
  stands on a higher point.
- The game ends as soon as a player has borne off all 15. Payoffs: single game 1, gammon 2 (the
  loser has borne off none), backgammon 3 (the loser has borne off none and still has a checker
  on the bar or in the winner's home board). `games.make("backgammon", scoring="winloss")`
  scores every win as 1 instead. These states are cubeless; the cube and match games' states
  (games/backgammon/cube.py) extend them.

Action ids (mover's view): one checker moved with one die, id = (source - 1) * 6 + (die - 1)
for source 1..24 or 25 = the bar, so ids 0..149; `PASS` = 150 is the only legal action when the
roll cannot be played. The same player acts again until its roll is used up; only moves that
begin a legal complete play are legal, so the both-dice and larger-die rules hold at every step.

Chance outcome ids: one id space for ordered dice, id = 6 * (d1 - 1) + (d2 - 1), 0..35.
Ordinary turns offer the 21 ids with d1 >= d2 (the higher die first). The opening offers the 30
ids with d1 != d2, where d1 is player 0's die and d2 is player 1's. `game.roll_outcome(d1, d2)`
gives the id (`opening=True` for the opening), `game.outcome_dice(id)` the dice, and
`state.dice` the dice still to be played in the current turn (higher first; () at chance nodes).

Notation (GNU Backgammon's): a checker move is `24/18`, `bar/22`, `6/off`, `13/7*` (hit); a
complete play `24/18 13/11`, `8/4(2) 6/2(2)`, `24/18*/13`. `action_to_string` writes one checker
move; where two dice could bear off the same checker, the larger one is written `2/off[6]`.
`parse_move` reads a whole play or its beginning, with or without hit marks; `format_play`
writes a complete play exactly as gnubg does.

Observation: float32 [204], from the given player's view ("own" = that player):
- [0:96]   own checkers on own points 1..24: 4 units per point, at 4 * (point - 1):
           n >= 1, n >= 2, n >= 3, (n - 3) / 2 when n > 3 (Tesauro's TD-Gammon encoding)
- [96:192] the opponent's checkers on its own points 1..24, the same 4 units per point
- [192] own checkers on the bar / 2, [193] own checkers borne off / 15,
  [194] opponent's bar / 2, [195] opponent's off / 15,
- [196] 1 if the viewing player is to move (or to roll) next, [197] 1 if the opponent is
- [198:204] the unused dice of the current turn: unit v - 1 = how many unused dice show v
           (zeros at chance nodes, so an afterstate observation is its 198 units + zeros).
`state.features(player)` is the first 198 units; `state.afterstate_features()` is that vector
for the player who has just moved, for afterstate learners (TD-Gammon style).

Position ID: GNU Backgammon 1.07's 14-character key. Its bit string lists the player NOT on
roll first, then the player on roll, each over its own points 1..24 and the bar: n ones and a
zero per point; little-endian bytes, base64 without padding. The start is `4HPwATDgc/ABMA`.
`Backgammon.from_position_id(pid, dice=None, player=0)` and `state.position_id()`.

The state holds each side's checkers in its own frame: a tuple of 26 ints, index 0 = borne
off, 1..24 = points, 25 = bar. `game.from_points(own, opponent, dice, player)` builds a position
from point counts. `state.plays()` lists one Turn per distinct afterstate (the same set as
`games.turns(state, distinct=True)`, generated directly: checker moves ordered by source for
doubles, both dice orders otherwise — the enumeration gnubg uses); afterstate learners use it.
"""

from __future__ import annotations

import base64
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from games.backgammon.features import NUM_EXTENDED, NUM_FEATURES, extended_features, hand_features
from games.base import (
    CHANCE,
    TERMINAL,
    IllegalActionError,
    NotationError,
    State,
    Turn,
    as_action,
)
from games.render import paint

if TYPE_CHECKING:  # annotations only: the game class builds states, never the other way round
    from games.backgammon.game import Backgammon

PASS = 150
NUM_ACTIONS = 151  # the cube games' decisions follow these ids (games/backgammon/cube.py)
BAR = 25
LETTERS = "XO"
START_POSITION_ID = "4HPwATDgc/ABMA"

# One side in its own frame: [off, points 1..24, bar].
START: tuple[int, ...] = tuple({6: 5, 8: 3, 13: 5, 24: 2}.get(i, 0) for i in range(26))

_NOTATION_HELP = (
    "backgammon moves are written as in GNU Backgammon, from the mover's view: '24/18 13/11', "
    "'bar/22', '6/off', '13/7*' (hit), '8/4(2)', '24/18*/13'; points 1-24, 'bar' (or 25), 'off' (or 0); "
    "'2/off[6]' names the die; 'pass' when no move is possible"
)

# Chance outcomes.
REGULAR_ROLLS: tuple[tuple[int, int], ...] = tuple((a, b) for a in range(1, 7) for b in range(1, a + 1))
OPENING_ROLLS: tuple[tuple[int, int], ...] = tuple((a, b) for a in range(1, 7) for b in range(1, 7) if a != b)
_REGULAR_OUTCOMES = [(6 * (a - 1) + (b - 1), (1 / 36 if a == b else 1 / 18)) for a, b in REGULAR_ROLLS]
_OPENING_OUTCOMES = [(6 * (a - 1) + (b - 1), 1 / 30) for a, b in OPENING_ROLLS]
_REGULAR_IDS = frozenset(o for o, _ in _REGULAR_OUTCOMES)
_OPENING_IDS = frozenset(o for o, _ in _OPENING_OUTCOMES)

# Tesauro's 4 units for n checkers on a point (n = 0..15).
TESAURO_UNITS: list[tuple[float, float, float, float]] = [(0.0, 0.0, 0.0, 0.0)] + [
    (1.0, float(n >= 2), float(n >= 3), (n - 3) / 2 if n > 3 else 0.0) for n in range(1, 16)
]
_UNITS_NP = np.array(TESAURO_UNITS, dtype=np.float32)  # [16, 4]
_B64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/"
_PID_RE = re.compile(r"^[A-Za-z0-9+/]{14}$")


def action_id(source: int, die: int) -> int:
    """The action id of moving a checker from `source` (1..24, 25 = bar) with `die`."""
    return (source - 1) * 6 + (die - 1)


def action_source_die(action: int) -> tuple[int, int]:
    """(source, die) of a checker-move action id (not PASS)."""
    return action // 6 + 1, action % 6 + 1


# ---------------------------------------------------------------------------------------------
# Move generation on one side's board (a list of 26 ints in its own frame) and the blocked
# points (blk[t] for the mover's point t, 1..24). The opponent's checkers never change the
# mover's options within a turn: a hit removes a blot, and blots block nothing.


def blocked_points(op: Sequence[int]) -> tuple[bool, ...]:
    """blk[t]: the mover's point t (1..24) is held by two or more opposing checkers; [26]."""
    return (False,) + tuple(op[25 - t] >= 2 for t in range(1, 25)) + (False,)


def move_sources(me: Sequence[int], blk: Sequence[bool], d: int, top: int = 25) -> list[int]:
    """Points (descending, at most `top`) from which a checker can move with die `d`."""
    if me[25]:
        return [25] if not blk[25 - d] else []
    out = []
    hi = min(top, 24)
    for s in range(hi, 6, -1):
        if me[s] and not blk[s - d]:
            out.append(s)
    if any(me[7:25]):
        for s in range(min(hi, 6), d, -1):
            if me[s] and not blk[s - d]:
                out.append(s)
        return out
    # Every checker is home: bearing off is allowed.
    highest = True
    for s in range(6, 0, -1):
        if me[s]:
            if s <= top:
                if s > d:
                    if not blk[s - d]:
                        out.append(s)
                elif s == d or highest:
                    out.append(s)
            highest = False
    return out


def _can_move(me: Sequence[int], blk: Sequence[bool], d: int) -> bool:
    """Whether some checker can move with die `d`."""
    if me[25]:
        return not blk[25 - d]
    for s in range(24, d, -1):
        if me[s] and not blk[s - d]:
            return True
    if any(me[7:25]):
        return False
    if me[d]:
        return True  # bear off exactly
    if any(me[d + 1 : 7]):
        return False  # a checker above d (blocked) forbids bearing off with a larger die
    return any(me[1:d])


def step_checker(me: list[int], s: int, d: int) -> int:
    """Move one checker from s with d in place; returns the landing index (0 = off)."""
    t = s - d
    if t < 0:
        t = 0
    me[s] -= 1
    me[t] += 1
    return t


def _depth(me: list[int], blk: Sequence[bool], d: int, k: int, top: int = 25) -> int:
    """The most checker moves (at most k) playable with die d, sources non-increasing."""
    best = 0
    for s in move_sources(me, blk, d, top):
        if k == 1:
            return 1
        t = step_checker(me, s, d)
        r = 1 + _depth(me, blk, d, k - 1, s)
        me[t] -= 1
        me[s] += 1
        if r > best:
            best = r
            if best == k:
                return k
    return best


FEATURE_SETS = ("none", "hand", "extended")  # the observation option: games/backgammon/features.py
FEATURE_UNITS = {"none": 0, "hand": NUM_FEATURES, "extended": NUM_EXTENDED}
FEATURE_FUNCTIONS = {"hand": hand_features, "extended": extended_features}


def board_units(boards: np.ndarray) -> np.ndarray:
    """The [N, 204] observation of boards [N, 2, 26] (viewer first) with the turn and dice units still zero."""
    n = len(boards)
    out = np.zeros((n, 204), dtype=np.float32)
    points = boards[:, :, 1:25].reshape(n, 48).astype(np.intp)  # take() with machine-size indices: the fast gather
    out[:, :192] = _UNITS_NP.take(points, axis=0).reshape(n, 192)
    out[:, 192] = boards[:, 0, 25] / 2
    out[:, 193] = boards[:, 0, 0] / 15
    out[:, 194] = boards[:, 1, 25] / 2
    out[:, 195] = boards[:, 1, 0] / 15
    return out


def check_scoring(scoring: str) -> None:
    """ValueError unless `scoring` is one of backgammon's two scorings."""
    if scoring not in ("gammons", "winloss"):
        raise ValueError(f"backgammon scoring must be 'gammons' or 'winloss', got {scoring!r}")


RECORD_LINE = re.compile(
    r"^(\d+)\.\s+([XO])\s+([1-6])([1-6]):\s+(.*?)\s+([A-Za-z0-9+/]{14})(?:\s+\(opening (X[1-6] O[1-6])\))?$"
)


def record_play_line(n: int, turn_start: BackgammonState, turn: Sequence[int], roll: str) -> str:
    """Line `n` of a game record: mover, dice, the play, the Position ID before it (and the opening roll)."""
    mover = LETTERS[turn_start.current_player]
    dice = "".join(map(str, turn_start.dice[:2]))
    play = turn_start.turn_to_string(turn)
    note = f"   ({roll})" if roll.startswith("opening") else ""
    return f"{n:>3}. {mover} {dice}: {play:<28} {turn_start.position_id()}{note}"


def read_play_line(state: State, m: re.Match, actions: list[int], where: str) -> tuple[State, list[int]]:
    """Replay a record's play line `m` (RECORD_LINE) at `state`: roll its dice (appended to `actions`), check
    the mover, dice and Position ID, and read the play; (the state before the play, its actions).

    The cubeless and cube record readers share it; NotationError / IllegalActionError name `where`.
    """
    _, letter, d1, d2, play, pid, opening = m.groups()
    mover, dice = LETTERS.index(letter), (int(d1), int(d2))
    if state.is_chance():
        if state.turn < 0:
            if opening is None:
                raise NotationError(f"{where}: the opening roll needs its note, e.g. '(opening X3 O1)'")
            outcome = state.game.roll_outcome(int(opening[1]), int(opening[4]), opening=True)
        else:
            outcome = state.game.roll_outcome(*dice)
        actions.append(outcome)
        state = state.apply(outcome)
    if state.current_player != mover or sorted(state.dice[:2]) != sorted(dice):
        seen = state.render().splitlines()[-1].strip()
        raise NotationError(f"{where}: the line says {letter} {d1}{d2}; the replay has {seen}")
    if pid != state.position_id():
        raise NotationError(f"{where}: Position ID {pid} differs from the replay's {state.position_id()}")
    try:
        return state, record_play(state, play)
    except ValueError as e:
        kind = IllegalActionError if isinstance(e, IllegalActionError) else NotationError
        raise kind(f"{where}: cannot read {play!r}: {str(e).splitlines()[0]}") from None


def record_play(state: BackgammonState, text: str) -> list[int]:
    """The play `text` names: the complete play written exactly so, else what `parse_move` reads.

    gnubg's notation merges one checker's steps ('3/off' for 3/1/off with 5-2), which `parse_move`
    reads as the beginning of a play; a record's line is a whole play, so it is matched whole first.
    """
    wanted = " ".join(text.split())
    for t in state.plays():
        if state.format_play(t.actions) == wanted:
            return list(t.actions)
    return state.parse_move(text)


def start_text(state: BackgammonState) -> str:
    """A record's start: the Position ID alone for the opening, with who rolls (and the dice) otherwise."""
    pid = state.position_id()
    if state.is_chance() and state.turn < 0:
        return pid
    if state.is_chance():
        return f"{pid} {LETTERS[state.turn]}"
    if not state.is_terminal() and len(state.dice) in (2, 4) and state.legal_actions():
        return f"{pid} {LETTERS[state.turn]} {state.dice[0]}{state.dice[-1]}"
    return pid


def game_number(state: State) -> int:
    """Which game of a match `state` is in, from 0 (`state.cube.game_number`); 0 in a game without the cube."""
    cube = state.cube
    return 0 if cube is None else cube.game_number


def split_games(start: State, actions: Sequence[int]) -> list[tuple[State, list[int]]]:
    """Cut a match's steps from `start` into its games: [(state at the game's start, that game's steps)].

    A game ends with the step after which the match is over or the next game's opening roll comes
    (`game_number` grows). A money game or a cubeless game is one piece.
    """
    out: list[tuple[State, list[int]]] = []
    state, first, steps = start, start, []
    for a in actions:
        nxt = state.apply(a)
        steps.append(a)
        if game_number(nxt) != game_number(state):
            out.append((first, steps))
            first, steps = nxt, []
        state = nxt
    if steps or not out:
        out.append((first, steps))
    return out


# ---------------------------------------------------------------------------------------------
# Position ID


def encode_position_id(on_roll: Sequence[int], other: Sequence[int]) -> str:
    """gnubg's Position ID of two own-frame boards (26 ints: off, points 1..24, bar)."""
    bits: list[int] = []
    for side in (other, on_roll):
        for i in range(1, 26):
            bits.extend([1] * side[i])
            bits.append(0)
    bits.extend([0] * (80 - len(bits)))
    key = bytes(sum(bits[8 * j + k] << k for k in range(8)) for j in range(10))
    return base64.b64encode(key).decode("ascii")[:14]


def decode_position_id(pid: str) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(on-roll board, other board), own frames, from a gnubg Position ID; ValueError if invalid."""
    if not isinstance(pid, str) or not _PID_RE.match(pid.strip()):
        raise ValueError(f"invalid Position ID {pid!r}: expected 14 base64 characters such as {START_POSITION_ID!r}")
    pid = pid.strip()
    key = base64.b64decode(pid + "==")
    bits = [(key[i // 8] >> (i % 8)) & 1 for i in range(80)]
    sides: list[list[int]] = []
    i = 0
    for _ in range(2):
        side = [0] * 26
        for point in range(1, 26):
            while i < 80 and bits[i]:
                side[point] += 1
                i += 1
            if i >= 80:
                raise ValueError(f"invalid Position ID {pid!r}: the key ends before both sides are read")
            i += 1
        n = sum(side)
        if n > 15:
            raise ValueError(f"invalid Position ID {pid!r}: a side has {n} checkers (at most 15)")
        if n == 0:
            raise ValueError(f"invalid Position ID {pid!r}: a side has borne off all 15 checkers (the game is over)")
        side[0] = 15 - n
        sides.append(side)
    if any(bits[i:]) or pid[-1] not in "AQgw":
        raise ValueError(f"invalid Position ID {pid!r}: stray bits after the last point")
    other, on_roll = sides
    for t in range(1, 25):
        if on_roll[t] and other[25 - t]:
            raise ValueError(f"invalid Position ID {pid!r}: both sides have checkers on the same point")
    return tuple(on_roll), tuple(other)


# ---------------------------------------------------------------------------------------------
# gnubg's move formatting (FormatMove in gnubg's drawboard.c)


def _point_text(n: int) -> str:
    return "off" if n == 0 else "bar" if n == 25 else str(n)


def format_moves(pairs: Sequence[tuple[int, int]], op: Sequence[int]) -> str:
    """gnubg's text for checker moves (from, to) (1..25, 0 = off) given the opponent's board before them."""
    rows = [[s, t] for s, t in sorted(pairs, key=lambda m: (-m[0], -m[1]))]
    alive = [True] * len(rows)
    for i in range(len(rows)):
        for j in range(i, len(rows)):
            if alive[i] and alive[j] and rows[i][-1] == rows[j][0]:
                if op[25 - rows[i][-1]]:
                    rows[i].append(rows[j][-1])  # a hit on the way: keep the intermediate point
                else:
                    rows[i][-1] = rows[j][-1]
                alive[j] = False
    rows = [r for r, a in zip(rows, alive, strict=True) if a]
    counts = [1] * len(rows)
    alive = [True] * len(rows)
    for i in range(len(rows)):
        if alive[i]:
            for j in range(i + 1, len(rows)):
                if alive[j] and rows[j] == rows[i]:
                    counts[i] += 1
                    alive[j] = False
    out = []
    flagged: set[int] = set()
    for row, count, a in zip(rows, counts, alive, strict=True):
        if not a:
            continue
        text = _point_text(row[0])
        for p in row[1:-1]:
            text += f"/{_point_text(p)}*"
            flagged.add(p)
        dest = row[-1]
        text += f"/{_point_text(dest)}"
        if dest and op[25 - dest] and dest not in flagged:
            text += "*"
            flagged.add(dest)
        if count > 1:
            text += f"({count})"
        out.append(text)
    return " ".join(out)


_TOKEN_RE = re.compile(r"^(bar|b|\d{1,2})((?:/(?:off|o|\d{1,2})\*?)+)(?:\[([1-6])\])?(?:\(([1-4])\))?$")


def _parse_tokens(text: str) -> list[tuple[list[int], int | None, int]]:
    """[(points of one checker's path, die named or None, repeat count)]; NotationError if unreadable."""
    t = text.strip().lower().replace("-", "/")
    if not t:
        raise NotationError(f"cannot read an empty move: {_NOTATION_HELP}")
    out = []
    for token in t.split():
        m = _TOKEN_RE.match(token)
        if not m:
            raise NotationError(f"cannot read move {text!r} (at {token!r}): {_NOTATION_HELP}")
        src = 25 if m.group(1) in ("bar", "b") else int(m.group(1))
        path = [src]
        for part in m.group(2).strip("/").split("/"):
            part = part.rstrip("*")
            path.append(0 if part in ("off", "o") else int(part))
        if not (1 <= src <= 25) or any(not (0 <= p <= 24) for p in path[1:]):
            raise NotationError(f"cannot read move {text!r}: points are 1-24, 'bar' and 'off'; {_NOTATION_HELP}")
        if any(b >= a for a, b in zip(path, path[1:], strict=False)):
            raise NotationError(f"cannot read move {text!r}: checkers move from higher points to lower ones")
        die = int(m.group(3)) if m.group(3) else None
        out.append((path, die, int(m.group(4)) if m.group(4) else 1))
    return out


class BackgammonState(State):
    """A backgammon position: both sides' checkers, who is to move or roll, and the unused dice."""

    __slots__ = ("game", "boards", "_player", "_turn", "dice", "_left", "_legal", "_blk")

    def __init__(
        self,
        game: Backgammon,
        boards: tuple[tuple[int, ...], tuple[int, ...]],
        player: int,
        turn: int,
        dice: tuple[int, ...],
        left: int = 0,
        legal: list[int] | None = None,
        blk: tuple[bool, ...] | None = None,
    ):
        self.game = game
        self.boards = boards  # (player 0's board, player 1's board), each [26] in its own frame
        self._player = player  # 0/1 deciding, CHANCE, or TERMINAL
        self._turn = turn  # the player moving or about to roll; the winner at the end; -1 at the opening
        self.dice = dice  # unused dice of this turn, higher first; () at chance and terminal nodes
        self._left = left  # checker moves still to come in this turn (the most that can be played)
        self._legal = legal
        self._blk = blk

    # -- construction -------------------------------------------------------------------------

    @classmethod
    def after_roll(cls, game: Backgammon, boards: tuple, player: int, d1: int, d2: int) -> BackgammonState:
        """The decision node of `player` with a fresh roll d1-d2 (PASS the only action if none plays)."""
        me, op = boards[player], boards[1 - player]
        blk = blocked_points(op)
        hi, lo = (d1, d2) if d1 >= d2 else (d2, d1)
        m = list(me)
        if hi == lo:
            dice: tuple[int, ...] = (hi,) * 4
            left = _depth(m, blk, hi, 4)
            legal = None if left else [PASS]
        else:
            dice = (hi, lo)
            firsts = []
            for a, b in ((hi, lo), (lo, hi)):
                for s in move_sources(m, blk, a):
                    t = step_checker(m, s, a)
                    if _can_move(m, blk, b):
                        firsts.append((s - 1) * 6 + a - 1)
                    m[t] -= 1
                    m[s] += 1
            if firsts:
                left, legal = 2, sorted(firsts)
            else:
                left = 1
                srcs = move_sources(m, blk, hi)
                die = hi
                if not srcs:
                    srcs, die = move_sources(m, blk, lo), lo
                legal = sorted((s - 1) * 6 + die - 1 for s in srcs) or [PASS]
                if not srcs:
                    left = 0
        return cls(game, boards, player, player, dice, left, legal, blk)

    @property
    def left(self) -> int:
        """Checker moves still to come in this turn (the most that can be played); 0 off decision nodes."""
        return self._left

    # -- the interface ------------------------------------------------------------------------

    @property
    def current_player(self) -> int:
        """0 or 1 to move, CHANCE before a roll, TERMINAL when someone has borne off all 15."""
        return self._player

    def is_terminal(self) -> bool:
        """Whether a player has borne off all 15 checkers."""
        return self._player == TERMINAL

    def is_chance(self) -> bool:
        """Whether the dice are to be rolled."""
        return self._player == CHANCE

    @property
    def turn(self) -> int:
        """The player moving, or about to roll (-1 at the opening roll); the winner when the game is over."""
        return self._turn

    def legal_actions(self) -> list[int]:
        """Sorted ids of the checker moves that begin a legal complete play; [PASS] if none; [] at chance/terminal."""
        if self._player < 0:
            return []
        legal = self._legal
        if legal is None:
            legal = self._legal = self._compute_legal()
        return list(legal)

    def _compute_legal(self) -> list[int]:
        # Reached only mid-turn or at the start of a doubles turn (`after_roll` fills the rest).
        me = list(self.boards[self._player])
        blk = self._blocked_here()
        d = self.dice[0]
        left = self._left
        srcs = move_sources(me, blk, d)
        if left == 1 or len(self.dice) == 1:
            return sorted((s - 1) * 6 + d - 1 for s in srcs)
        out = []
        for s in srcs:
            t = step_checker(me, s, d)
            if _depth(me, blk, d, left - 1) == left - 1:
                out.append((s - 1) * 6 + d - 1)
            me[t] -= 1
            me[s] += 1
        return sorted(out)

    def _blocked_here(self) -> tuple[bool, ...]:
        blk = self._blk
        if blk is None:
            blk = self._blk = blocked_points(self.boards[1 - self._turn])
        return blk

    def chance_outcomes(self) -> list[tuple[int, float]]:
        """[(outcome id, probability)]: 30 opening rolls at the start, then 21 rolls; [] elsewhere."""
        if self._player != CHANCE:
            return []
        return list(_OPENING_OUTCOMES if self._turn < 0 else _REGULAR_OUTCOMES)

    def apply(self, action: int) -> BackgammonState:
        """The state after a checker move, PASS, or (at a chance node) a roll."""
        if type(action) is not int:
            action = as_action(action, self)
        player = self._player
        if player == CHANCE:
            return self._roll(action)
        if player == TERMINAL:
            raise self.illegal(action)
        legal = self._legal
        if legal is None:
            legal = self._legal = self._compute_legal()
        if action not in legal:
            raise self.illegal(action)
        boards = self.boards
        if action == PASS:
            return BackgammonState(self.game, boards, CHANCE, 1 - player, ())
        s = action // 6 + 1
        d = action % 6 + 1
        me = list(boards[player])
        t = step_checker(me, s, d)
        op = boards[1 - player]
        if t and op[25 - t] == 1:
            opl = list(op)
            opl[25 - t] = 0
            opl[25] += 1
            op = tuple(opl)
        new = (tuple(me), op) if player == 0 else (op, tuple(me))
        if me[0] == 15:
            return BackgammonState(self.game, new, TERMINAL, player, ())
        left = self._left - 1
        if left == 0:
            return BackgammonState(self.game, new, CHANCE, 1 - player, ())
        dice = self.dice
        if len(dice) == 2 and dice[0] != dice[1]:
            rest: tuple[int, ...] = (dice[1],) if d == dice[0] else (dice[0],)
        else:
            rest = dice[1:]
        return BackgammonState(self.game, new, player, player, rest, left, None, self._blk)

    def _roll(self, outcome: int) -> BackgammonState:
        if self._turn < 0:
            if outcome not in _OPENING_IDS:
                raise self.illegal(outcome)
            a, b = outcome // 6 + 1, outcome % 6 + 1
            return BackgammonState.after_roll(self.game, self.boards, 0 if a > b else 1, a, b)
        if outcome not in _REGULAR_IDS:
            raise self.illegal(outcome)
        return BackgammonState.after_roll(self.game, self.boards, self._turn, outcome // 6 + 1, outcome % 6 + 1)

    def winner(self) -> int | None:
        """The player who has borne off all 15, or None before the end."""
        return self._turn if self._player == TERMINAL else None

    def points(self) -> int:
        """What the game is worth at the end: 1, 2 (gammon) or 3 (backgammon), cubeless; 0 before the end."""
        if self._player != TERMINAL:
            return 0
        loser = self.boards[1 - self._turn]
        if loser[0]:
            return 1
        return 3 if any(loser[19:26]) else 2

    def returns(self) -> tuple[float, float]:
        """(+v, -v) for the winner, v = 1/2/3 (1 with scoring='winloss'); (0, 0) before the end."""
        if self._player != TERMINAL:
            return (0.0, 0.0)
        v = float(self.points()) if self.game.scoring == "gammons" else 1.0
        return (v, -v) if self._turn == 0 else (-v, v)

    def features(self, player: int) -> np.ndarray:
        """Tesauro's 198 units from `player`'s view (float32 [198]); see the module docstring."""
        return self.observation(player)[:198]

    def afterstate_features(self) -> np.ndarray:
        """The 198 units for the player who has just moved (at the chance node after a play, or the end)."""
        if self._player == TERMINAL:
            return self.features(self._turn)
        if self._player == CHANCE and self._turn >= 0:
            return self.features(1 - self._turn)
        raise ValueError("afterstate_features() is for the state after a complete play (a chance or terminal node)")

    def observation(self, player: int) -> np.ndarray:
        """float32 [204]: Tesauro's 198 units from `player`'s view and the unused dice; see the module docstring."""
        own, opp = self.boards[player], self.boards[1 - player]
        units = TESAURO_UNITS
        v: list[float] = []
        for side in (own, opp):
            for i in range(1, 25):
                v.extend(units[side[i]])
        mover = self._turn if self._player != TERMINAL else -1
        v += [own[25] / 2, own[0] / 15, opp[25] / 2, opp[0] / 15, float(mover == player), float(mover == 1 - player)]
        dice = [0.0] * 6
        for d in self.dice:
            dice[d - 1] += 1.0
        v.extend(dice)
        if self.game.features != "none":
            boards = np.array([[own, opp]], dtype=np.uint8)  # [1, 2, 26]
            v.extend(FEATURE_FUNCTIONS[self.game.features](boards)[0].tolist())
        return np.array(v, dtype=np.float32)

    def key(self) -> tuple:
        """(player 0's board, player 1's board, current player, turn, unused dice)."""
        return (self.boards[0], self.boards[1], self._player, self._turn, self.dice)

    def position_id(self) -> str:
        """gnubg's Position ID, with the player to move (or to roll) as the player on roll."""
        p = self._turn if self._turn in (0, 1) else 0
        return encode_position_id(self.boards[p], self.boards[1 - p])

    # -- notation -----------------------------------------------------------------------------

    def _view(self) -> int:
        return self._turn if self._turn in (0, 1) else 0

    def action_to_string(self, action: int) -> str:
        """A checker move as gnubg writes it ('24/18', 'bar/22', '13/7*', '6/off'), 'pass', or a roll at a chance node."""
        if self._player == CHANCE:
            if not (isinstance(action, int) and 0 <= action < 36):
                return f"<not a roll: {action!r}>"
            a, b = action // 6 + 1, action % 6 + 1
            if self._turn < 0:
                return f"opening X{a} O{b}"
            return f"{a}-{b}"
        if action == PASS:
            return "pass"
        if not (isinstance(action, int) and 0 <= action < PASS):
            return f"<not a move: {action!r}>"
        s, d = action // 6 + 1, action % 6 + 1
        t = s - d
        mover = self._view()
        op = self.boards[1 - mover]
        text = f"{_point_text(s)}/{_point_text(max(t, 0))}"
        if t > 0 and op[25 - t] == 1:
            text += "*"
        if t < 0 and self._player >= 0:
            legal = self.legal_actions()
            if any((s - 1) * 6 + e - 1 in legal for e in range(s, d)):
                text += f"[{d}]"
        return text

    def format_play(self, actions: Sequence[int]) -> str:
        """A complete play (or its beginning) from this state in gnubg's notation, e.g. '24/18 13/11'."""
        if list(actions) == [PASS]:
            return "pass"
        if self._player < 0:
            raise ValueError("format_play needs a state where a player is to move")
        mover = self._player
        pairs = self._whole_play_pairs(actions)
        if pairs is None:  # not a whole play by the quick check: replay it, so a beginning or an error is as always
            pairs = []
            node = self
            for a in actions:
                if node._player != mover:
                    raise ValueError(f"format_play: actions {list(actions)} run past the end of the turn")
                if a not in node.legal_actions():
                    raise node.illegal(a)
                s, d = action_source_die(a)
                pairs.append((s, max(s - d, 0)))
                node = node.apply(a)
        return format_moves(pairs, self.boards[1 - mover])

    def _whole_play_pairs(self, actions: Sequence[int]) -> list[tuple[int, int]] | None:
        """The (from, to) pairs of `actions` if they are a whole legal play from this decision node; None otherwise."""
        # Replaying a play through `apply` recomputes each intermediate position's legal moves (a depth search in a
        # double), which made formatting the plays of a 1-1 cost more than finding them. A whole play needs less: its
        # first move legal here, each later one possible with an unused die (`move_sources`), and as many moves as the
        # turn has (`left`); then each move begins a maximal play where it is made, so each is legal (the fact
        # `plays()` enumerates by). Anything else (a beginning, an illegal move) goes the slow way, for its errors.
        left = self._left
        if len(actions) != left or not left:
            return None
        first = actions[0]
        if type(first) is not int or first not in self.legal_actions():
            return None
        me = list(self.boards[self._player])
        blk = self._blocked_here()
        dice = list(self.dice)
        pairs = []
        for i, a in enumerate(actions):
            if type(a) is not int or not 0 <= a < PASS:
                return None
            s, d = a // 6 + 1, a % 6 + 1
            if d not in dice or me[0] == 15 or (i and s not in move_sources(me, blk, d)):
                return None
            dice.remove(d)
            pairs.append((s, step_checker(me, s, d)))
        return pairs

    def parse_move(self, text: str) -> list[int]:
        """Actions for a play or its beginning in gnubg notation; NotationError if unreadable, IllegalActionError if illegal."""
        if self._player == TERMINAL:
            raise self.game_over()
        if self._player == CHANCE:
            raise IllegalActionError("the dice are to be rolled first")
        t = text.strip().lower()
        legal = self.legal_actions()
        if t in ("pass", "cannot move", "none", ""):
            if not t:
                raise NotationError(f"cannot read an empty move: {_NOTATION_HELP}")
            if legal == [PASS]:
                return [PASS]
            raise IllegalActionError("you cannot pass when you can move")
        tokens = _parse_tokens(t)
        if len(tokens) == 1 and len(tokens[0][0]) == 2 and tokens[0][2] == 1:
            (s, dest), die, _ = tokens[0]
            if dest > 0:
                a = (s - 1) * 6 + (s - dest) - 1 if 1 <= s - dest <= 6 else None
                if a is not None and a in legal:
                    return [a]
            else:
                options = [e for e in range(s, 7) if (s - 1) * 6 + e - 1 in legal]
                if die is not None:
                    if die in options:
                        return [(s - 1) * 6 + die - 1]
                    raise IllegalActionError(self._refusal(tokens))
                if options:
                    return [(s - 1) * 6 + options[0] - 1]
        return self._search_play(text, tokens)

    def _search_play(self, text: str, tokens: list) -> list[int]:
        """The first action sequence (fewest moves, then action order) that reaches the text's position."""
        mover = self._player
        me = list(self.boards[mover])
        op = list(self.boards[1 - mover])
        for path, _, count in tokens:
            for _ in range(count):
                for a, b in zip(path, path[1:], strict=False):
                    if me[a] <= 0:
                        raise IllegalActionError(self._refusal(tokens))
                    me[a] -= 1
                    me[b] += 1
                    if b and op[25 - b] == 1:
                        op[25 - b] = 0
                        op[25] += 1
                    elif b and op[25 - b] > 1:
                        raise IllegalActionError(self._refusal(tokens))
        target = (tuple(me), tuple(op)) if mover == 0 else (tuple(op), tuple(me))
        frontier: list[tuple[list[int], BackgammonState]] = [([], self)]
        for _ in range(self._left):
            nxt = []
            for actions, node in frontier:
                if node._player != mover:
                    continue
                for a in node.legal_actions():
                    if a == PASS:
                        continue
                    child = node.apply(a)
                    if child.boards == target:
                        return actions + [a]
                    nxt.append((actions + [a], child))
            frontier = nxt
        raise IllegalActionError(self._refusal(tokens))

    def _dice_words(self) -> str:
        """'the dice are 6-3', 'the die left is 3', 'three 4s are left'."""
        d = self.dice
        if len(d) == 1:
            return f"the die left is {d[0]}"
        if len(d) == 4 or d[0] != d[1]:
            return f"the dice are {d[0]}-{d[1]}"
        return f"{'two' if len(d) == 2 else 'three'} {d[0]}s are left"

    def _refusal(self, tokens: list) -> str:
        """Why a play read as `tokens` is not legal here, in one line (the first reason found)."""
        mover = self._player
        me = list(self.boards[mover])
        op = self.boards[1 - mover]
        them = LETTERS[1 - mover]
        legal = self.legal_actions()
        entering = sum(count for path, _, count in tokens if path[0] == BAR)
        if me[BAR] > entering and any(path[0] != BAR for path, _, _ in tokens):
            lead = "you have a checker on the bar" if me[BAR] == 1 else f"you have {me[BAR]} checkers on the bar"
            entries = [self.action_to_string(a) for a in legal if a != PASS and a // 6 + 1 == BAR]
            if not entries:
                return f"{lead} and no entry point is open: the turn passes"
            return f"{lead}: enter {'it' if me[BAR] == 1 else 'them'} first ({', '.join(entries)})"
        dice = self._dice_words()
        left = list(self.dice)
        arrived = [0] * 26
        for path, die, count in tokens:
            for _ in range(count):
                for a, b in zip(path, path[1:], strict=False):
                    hop = f"{_point_text(a)}/{_point_text(b)}"
                    if me[a] <= 0:
                        n = self.boards[mover][a] + arrived[a]
                        if not n:
                            return f"no checker of yours on {_point_text(a)}"
                        return f"you have only {n} checker{'s' if n > 1 else ''} on {_point_text(a)}"
                    if b and op[25 - b] >= 2:
                        return f"{hop} is blocked ({them} holds {b})"
                    if b == 0 and any(me[7:26]):
                        return "you cannot bear off until all your checkers are home"
                    problem = self._dice_problem(me, left, a, b, die, dice, hop)
                    if problem:
                        return problem
                    me[a] -= 1
                    me[b] += 1
                    arrived[b] += 1
        # Every checker move is possible with these dice: what fails is the rule on using them.
        if len(self.dice) == 2 and self.dice[0] != self.dice[1]:
            if self._left == 2:
                return "you must use both dice when you can"
            hi = self.dice[0]
            if any(a != PASS and a % 6 + 1 == hi for a in legal):
                return f"only one die can be played, and it must be the larger ({hi})"
        return "that play is not legal here"

    def _hits_on_the_way(self, hop: str, a: int, blots: list[int], b: int) -> str:
        """The refusal of a move written without the hits it cannot avoid on the way, with the right text."""
        op = self.boards[1 - self._player]
        right = "/".join([_point_text(a)] + [f"{x}*" for x in blots] + [_point_text(b)])
        right += "*" if b and op[25 - b] == 1 else ""
        return f"{hop} hits on {blots[0]} on the way: write {right}"

    def _dice_problem(
        self, me: list[int], left: list[int], a: int, b: int, die: int | None, dice: str, hop: str
    ) -> str | None:
        """What the dice `left` say against moving a checker from `a` to `b` (0 = off); uses up the dice it takes."""
        them = LETTERS[1 - self._player]
        blk = self._blocked_here()
        if die is not None and die not in left:
            return f"{dice}: there is no {die} to play"
        d = a - b
        if b == 0:
            if die is None and d in left:
                left.remove(d)
                return None
            larger = [e for e in left if e > d and (die is None or e == die)]
            if larger and not any(me[a + 1 : 7]):
                left.remove(larger[-1] if die is None else die)
                return None
            if larger or die is not None:
                return f"{dice}: {hop} needs a {d} (a larger die bears off only from the highest point)"
            if d < sum(left):
                return None  # bearing off with two or more dice: the search decides
            return f"{dice}: {hop} needs a {d}"
        if d in left:
            left.remove(d)
            return None
        op = self.boards[1 - self._player]
        if len(left) == 2 and left[0] != left[1] and d == sum(left):
            stops = [a - e for e in left]
            open_stops = [x for x in stops if not blk[x]]
            if not open_stops:
                return f"{hop} is blocked ({them} holds {stops[0]} and {stops[1]})"
            if all(op[25 - x] == 1 for x in open_stops):
                return self._hits_on_the_way(hop, a, open_stops[:1], b)
            left.clear()
            return None
        if left and left[0] == left[-1] and d % left[0] == 0 and d // left[0] <= len(left):
            stops = [a - k * left[0] for k in range(1, d // left[0])]
            for x in stops:
                if blk[x]:
                    return f"{hop} is blocked ({them} holds {x})"
            if any(op[25 - x] == 1 for x in stops):
                return self._hits_on_the_way(hop, a, [x for x in stops if op[25 - x] == 1], b)
            del left[: d // left[0]]
            return None
        if d in self.dice:
            return f"{dice}: {hop} needs another {d}"
        return f"{dice}: {hop} uses a {d}" if d <= 6 else f"{dice}: {hop} moves {d} pips"

    # -- complete plays -----------------------------------------------------------------------

    def distinct_turns(self) -> list[Turn]:
        """The interface's name for `plays()` (the fast enumeration)."""
        return self.plays()

    def plays(self) -> list[Turn]:
        """One Turn per distinct afterstate of the rest of this turn (the same set as `turns(state, distinct=True)`)."""
        if self._player < 0:
            return []
        if self._legal == [PASS] or self._left == 0:
            return [Turn((PASS,), self.apply(PASS))]
        mover = self._player
        me = list(self.boards[mover])
        op = self.boards[1 - mover]
        blk = self._blocked_here()
        left = self._left
        dice = self.dice
        # afterstate key: (the mover's board, bitmask of the points where a blot was hit) -> first play found
        found: dict[tuple, tuple[int, ...]] = {}

        if len(dice) == 2 and dice[0] != dice[1] and left == 2:
            for a, b in ((dice[0], dice[1]), (dice[1], dice[0])):
                for s in move_sources(me, blk, a):
                    t = step_checker(me, s, a)
                    hit1 = 1 << t if t > 0 and op[25 - t] == 1 else 0
                    first = (s - 1) * 6 + a - 1
                    for s2 in move_sources(me, blk, b):
                        t2 = step_checker(me, s2, b)
                        hits = hit1 | (1 << t2) if t2 > 0 and op[25 - t2] == 1 else hit1
                        k = (tuple(me), hits)
                        if k not in found:
                            found[k] = (first, (s2 - 1) * 6 + b - 1)
                        me[t2] -= 1
                        me[s2] += 1
                    me[t] -= 1
                    me[s] += 1
        elif len(dice) == 2 and dice[0] != dice[1]:
            for a in self._legal or self.legal_actions():
                s, d = a // 6 + 1, a % 6 + 1
                t = step_checker(me, s, d)
                k = (tuple(me), 1 << t if t > 0 and op[25 - t] == 1 else 0)
                if k not in found:
                    found[k] = (a,)
                me[t] -= 1
                me[s] += 1
        else:
            d = dice[0]

            def rec(k: int, top: int, actions: tuple[int, ...], hits: int) -> None:
                if k == 0 or me[0] == 15:
                    if k == 0:
                        key = (tuple(me), hits)
                        if key not in found:
                            found[key] = actions
                    return
                for s in move_sources(me, blk, d, top):
                    t = step_checker(me, s, d)
                    hit = hits | (1 << t) if t > 0 and op[25 - t] == 1 else hits
                    rec(k - 1, s, actions + ((s - 1) * 6 + d - 1,), hit)
                    me[t] -= 1
                    me[s] += 1

            rec(left, 25, (), 0)
        if not found:
            raise RuntimeError(f"internal error: no complete play found in {self!r}")
        out = []
        game = self.game
        for (mine, hits), actions in found.items():
            if hits:
                opl = list(op)
                for t in range(1, 25):
                    if hits >> t & 1:
                        opl[25 - t] = 0
                        opl[25] += 1
                opp = tuple(opl)
            else:
                opp = op
            boards = (mine, opp) if mover == 0 else (opp, mine)
            if mine[0] == 15:
                out.append(Turn(actions, BackgammonState(game, boards, TERMINAL, mover, ())))
            else:
                out.append(Turn(actions, BackgammonState(game, boards, CHANCE, 1 - mover, ())))
        return out

    # -- display ------------------------------------------------------------------------------

    def __str__(self) -> str:
        return self.render()

    def render(
        self, viewer: int | None = None, color: bool = False, last: Sequence[int] = (), before: State | None = None
    ) -> str:
        """The board with `viewer`'s side at the bottom (default: the player to move or roll), gnubg style."""
        view = self._view() if viewer not in (0, 1) else viewer
        me, op = self.boards[view], self.boards[1 - view]
        mine, theirs = LETTERS[view], LETTERS[1 - view]
        if color:  # X red, O cyan
            colours = {"X": "red", "O": "cyan"}
            mine, theirs = paint(mine, colours[mine]), paint(theirs, colours[theirs])

        def cell(p: int, row: int) -> str:
            n, letter = (me[p], mine) if me[p] else (op[25 - p], theirs)
            if n > row:
                if row == 4 and n > 5:
                    return f"{n:>2} "
                return f" {letter} "
            return "   "

        top, bottom = list(range(13, 25)), list(range(12, 0, -1))

        def border(points: list[int]) -> str:
            labels = ["".join(f"{p:->2}-" for p in points[:6]), "".join(f"{p:->2}-" for p in points[6:])]
            return f"+{labels[0]}-----{labels[1]}+"

        def bar(n: int, letter: str, row: int) -> str:
            """The BAR column's cell: checkers on the bar stacked from the middle out (a count past five)."""
            k = 4 - row  # 0 next to the BAR label
            if n > k:
                return f"{n:>2} " if k == 4 and n > 5 else f" {letter} "
            return "   "

        # The viewer's checkers on the bar above the middle (they enter in the top half), the opponent's below.
        lines = [f" {border(top)}   {theirs}: player {1 - view}"]
        for row in range(5):
            cells = [cell(p, row) for p in top]
            lines.append(f" |{''.join(cells[:6])}|{bar(me[25], mine, row)}|{''.join(cells[6:])}|")
        lines.append(f" |{' ' * 18}|BAR|{' ' * 18}|")
        for row in range(4, -1, -1):
            cells = [cell(p, row) for p in bottom]
            lines.append(f" |{''.join(cells[:6])}|{bar(op[25], theirs, row)}|{''.join(cells[6:])}|")
        lines.append(f" {border(bottom)}   {mine}: player {view}")
        pips = [sum(p * board[p] for p in range(1, 26)) for board in (me, op)]
        lines.append(
            f" bar {mine} {me[25]} {theirs} {op[25]}   off {mine} {me[0]} {theirs} {op[0]}"
            f"   pips {mine} {pips[0]} {theirs} {pips[1]}"
        )
        if last:
            lines.append(self._last_play_line(last, color, before))
        if self._player == TERMINAL:
            status = self.result_text()
        elif self._player == CHANCE:
            t = self._turn
            status = "opening roll" if t < 0 else f"{LETTERS[t]} (player {t}) to roll"
        else:
            t = self._player
            status = f"{LETTERS[t]} (player {t}) to move, dice {'-'.join(map(str, self.dice))}"
        lines.append(f" {status}   Position ID {self.position_id()}")
        return "\n".join(lines)

    def _last_play_line(self, last: Sequence[int], color: bool, before: State | None = None) -> str:
        """' last: O 13/7* 8/7' for the play just made (by the player who is not to move or roll next); its hits
        are marked when the position it was played from (`before`) is given."""
        nxt = self._player if self._player in (0, 1) else self._turn
        who = nxt if self._player == TERMINAL else 1 - nxt
        text = ""
        if before is not None and list(last) != [PASS] and before.current_player in (0, 1):
            try:
                who, text = before.current_player, before.turn_to_string(last)
            except (ValueError, IndexError):
                text = ""  # not a play from `before`: written without the hits, as below
        if not text and list(last) == [PASS]:
            text = "no play"
        elif not text:
            pairs = []
            for a in last:
                src, die = action_source_die(a)
                pairs.append((src, max(src - die, 0)))
            text = format_moves(pairs, [0] * 26)
        line = f" last: {LETTERS[who]} {text}"
        return paint(line, "yellow") if color else line

    def turn_to_string(self, actions: Sequence[int]) -> str:
        """A play (or its beginning) in gnubg's notation, e.g. '24/18 13/11'; a roll at a chance node."""
        if self._player == CHANCE:
            return " ".join(self.action_to_string(a) for a in actions)
        return self.format_play(actions)

    def result_text(self) -> str:
        """E.g. 'X wins (gammon, 2 points)'; empty before the end."""
        if self._player != TERMINAL:
            return ""
        kind = {1: "single game", 2: "gammon", 3: "backgammon"}[self.points()]
        v = abs(self.returns()[0])
        return f"{LETTERS[self._turn]} wins ({kind}, {v:g} point{'s' if v != 1 else ''})"

    def __repr__(self) -> str:
        return f"<backgammon {self.position_id()} player={self._player} dice={self.dice}>"
