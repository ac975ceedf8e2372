"""Batched checkers: N positions as uint64 bitboards, move generation as shifts over the whole batch.

The twin of `games.checkers` (same 35-bit layout with ghost bits 8, 17, 26; same frame action ids
(source - 1) * 4 + direction, turned for White; same [7, 8, 8] observation; same draw rules).
Each row holds three bitboards (Black, White, kings), the mover, the piece that must continue a
jump, and the positions since the last capture or man move, for the two draw rules:

- repetition: the same position (pieces, kings, side to move) for the third time at the start
  of a turn; only positions since the last irreversible move can repeat, and between them the
  men do not move, so (Black, White) occupancy alone tells positions apart: a history entry is
  one uint64, the two 32-square masks side by side. A row keeps the entries before the current
  position (the current one is its board), written only when a king steps.
- no progress: more than 80 entries (80 plies with no capture and no man move) is a draw.

The legal moves of every row are kept as four direction bitboards (the movable pieces per
absolute direction, jumps only when a jump exists), from which `legal_action_mask` and
`random_actions` read; no per-position Python loop anywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from games.base import TERMINAL, State
from games.batched.base import BatchedGame, popcount, put, select_bit
from games.checkers.game import NO_PROGRESS_LIMIT, Checkers, CheckersState
from games.checkers.geometry import BIT_OF_SQUARE, CROWN, DIRECTION_SHIFT, SQUARE_OF_BIT, VALID, square_row_col

U = np.uint64
HIST = NO_PROGRESS_LIMIT + 1  # entries a row can hold: the 81st ends the game

_VALID = U(VALID)
_ALL = U(0xFFFFFFFFFFFFFFFF)
_CROWN = np.array(CROWN, dtype=np.uint64)  # [2] crowning row of each player
_BIT_OF_SQ = np.array([BIT_OF_SQUARE[s] for s in range(1, 33)], dtype=np.uint64)  # [32] bit index of square s + 1
_SQ_OF_BIT = np.array(SQUARE_OF_BIT + [0] * 29, dtype=np.int64)  # [64] square (1..32) of a bit index, 0 for ghosts
_SHIFT = np.array(DIRECTION_SHIFT, dtype=np.int64)  # [4] absolute direction -> bit offset
_CELLS0 = np.array([r * 8 + c for r, c in (square_row_col(s) for s in range(1, 33))], dtype=np.int64)  # [32]
_START_BLACK = sum(1 << BIT_OF_SQUARE[s] for s in range(1, 13))
_START_WHITE = sum(1 << BIT_OF_SQUARE[s] for s in range(21, 33))
_M8 = (U(0xFF), U(0xFF00), U(0xFF0000), U(0xFF000000))

# _EARLIER[L, j]: entry j (< L - 1) of a history of length L has the side to move of the last entry.
_EARLIER = np.zeros((HIST + 1, HIST), dtype=bool)  # [82, 81]
for _L in range(2, HIST + 1):
    _EARLIER[_L, _L - 3 :: -2] = True

# Per (mover, frame action id) = mover * 128 + id: the bits a step or a jump touches.
_T_SRC = np.zeros(256, dtype=np.uint64)  # source bit
_T_STEP = np.zeros(256, dtype=np.uint64)  # a step's destination bit
_T_LAND = np.zeros(256, dtype=np.uint64)  # a jump's landing bit
_T_OVER = np.zeros(256, dtype=np.uint64)  # a jump's captured bit
_T_LAND_IDX = np.zeros(256, dtype=np.int8)  # a jump's landing bit index
for _p in (0, 1):
    for _a in range(128):
        _abs = _a if _p == 0 else 127 - _a
        _s = BIT_OF_SQUARE[_abs // 4 + 1]
        _sh = int(_SHIFT[_abs % 4])
        _i = _p * 128 + _a
        _T_SRC[_i] = 1 << _s
        if 0 <= _s + _sh < 35:
            _T_STEP[_i] = 1 << (_s + _sh)
        if 0 <= _s + 2 * _sh < 35:
            _T_LAND[_i] = 1 << (_s + 2 * _sh)
            _T_OVER[_i] = 1 << (_s + _sh)
            _T_LAND_IDX[_i] = _s + 2 * _sh
_T_CROWN_STEP = (_T_STEP & np.repeat(_CROWN, 128)) != 0  # [256] the step lands on the mover's far row
_T_CROWN_LAND = (_T_LAND & np.repeat(_CROWN, 128)) != 0  # [256] the jump does
_BIT = np.array([0] + [1 << i for i in range(35)], dtype=np.uint64)  # [36] bit of index i - 1 (0 for -1)


_SPREAD = np.array([sum(1 << 4 * i for i in range(8) if v >> i & 1) for v in range(256)], dtype=np.uint32)  # [256]
_DIR_SHIFT = np.arange(4, dtype=np.uint32)[None, :, None]  # [1, 4, 1]
_REV8 = np.array([int(f"{v:08b}"[::-1], 2) for v in range(256)], dtype=np.uint8)  # [256] a byte's bits reversed


def compress(x: np.ndarray) -> np.ndarray:
    """uint64 [N]: the 35-bit layout squeezed to 32 bits (bit = square - 1)."""
    return (x & _M8[0]) | ((x >> U(1)) & _M8[1]) | ((x >> U(2)) & _M8[2]) | ((x >> U(3)) & _M8[3])  # [N]


_MASK35 = (1 << 35) - 1


def _compress_int(x: int) -> int:
    """`compress` for one Python int."""
    return (x & 0xFF) | (x >> 1 & 0xFF00) | (x >> 2 & 0xFF0000) | (x >> 3 & 0xFF000000)


def _expand(c: int) -> int:
    """A 32-square mask back to the 35-bit layout (one Python int)."""
    return (c & 0xFF) | ((c & 0xFF00) << 1) | ((c & 0xFF0000) << 2) | ((c & 0xFF000000) << 3)


class CheckersBatch(NamedTuple):
    """N checkers positions, their legal moves and their history since the last progress."""

    black: np.ndarray  # uint64 [N] Black's pieces, 35-bit layout
    white: np.ndarray  # uint64 [N] White's pieces
    kings: np.ndarray  # uint64 [N] kings of either colour
    mover: np.ndarray  # int8 [N] the side whose turn it is (kept where done)
    jumper: np.ndarray  # int8 [N] bit index of the piece that must jump on, or -1
    hist: np.ndarray  # uint64 [N, 81] keys of the positions since the last capture or man move, before the current
    hlen: np.ndarray  # int16 [N] positions since then, the current one included (hist holds hlen - 1)
    reps: np.ndarray  # int8 [N] occurrences of the current position since the last progress, itself included
    moves: np.ndarray  # uint64 [N, 4] movable pieces per absolute direction (0 where done)
    jump: np.ndarray  # bool [N] the moves are jumps
    done: np.ndarray  # bool [N]
    winner: np.ndarray  # int8 [N] 0, 1, or -1 (draw or unfinished)


def generate(
    black: np.ndarray, white: np.ndarray, kings: np.ndarray, mover: np.ndarray, jumper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(movable pieces per absolute direction uint64 [N, 4], whether they are jumps bool [N])."""
    w = mover == 1  # [N]
    me = np.where(w, white, black)  # [N]
    opp = np.where(w, black, white)  # [N]
    empty = _VALID ^ (black | white)  # [N]
    pieces = np.where(jumper >= 0, _BIT[jumper.astype(np.int64) + 1], me)  # [N] only the jumping piece mid-jump
    down = pieces & np.where(w, kings, _ALL)  # [N] pieces moving towards higher bits (+4, +5)
    up = pieces & np.where(w, _ALL, kings)  # [N] towards lower bits (-5, -4)
    j0 = down & (opp >> U(4)) & (empty >> U(8))
    j1 = down & (opp >> U(5)) & (empty >> U(10))
    j2 = up & (opp << U(5)) & (empty << U(10))
    j3 = up & (opp << U(4)) & (empty << U(8))
    jump = (j0 | j1 | j2 | j3) != 0  # [N] capturing is mandatory
    moves = np.empty((mover.size, 4), dtype=np.uint64)  # [N, 4]
    if not jump.any():
        moves[:, 0] = down & (empty >> U(4))
        moves[:, 1] = down & (empty >> U(5))
        moves[:, 2] = up & (empty << U(5))
        moves[:, 3] = up & (empty << U(4))
        return moves, jump
    moves[:, 0] = np.where(jump, j0, down & (empty >> U(4)))
    moves[:, 1] = np.where(jump, j1, down & (empty >> U(5)))
    moves[:, 2] = np.where(jump, j2, up & (empty << U(5)))
    moves[:, 3] = np.where(jump, j3, up & (empty << U(4)))
    return moves, jump


def init(k: int) -> CheckersBatch:
    """k positions at the standard start, Black to move."""
    if k == 1 and _START_ROW:
        return CheckersBatch(*(a.copy() for a in _START_ROW[0]))
    black = np.full(k, _START_BLACK, dtype=np.uint64)
    white = np.full(k, _START_WHITE, dtype=np.uint64)
    kings = np.zeros(k, dtype=np.uint64)
    mover = np.zeros(k, dtype=np.int8)
    jumper = np.full(k, -1, dtype=np.int8)
    hist = np.zeros((k, HIST), dtype=np.uint64)
    moves, jump = generate(black[:1], white[:1], kings[:1], mover[:1], jumper[:1])
    return CheckersBatch(
        black,
        white,
        kings,
        mover,
        jumper,
        hist,
        np.ones(k, dtype=np.int16),
        np.ones(k, dtype=np.int8),
        np.repeat(moves, k, axis=0),
        np.repeat(jump, k),
        np.zeros(k, dtype=bool),
        np.full(k, -1, dtype=np.int8),
    )


_START_ROW: list[CheckersBatch] = []
_START_ROW.append(init(1))


def transition(s: CheckersBatch, actions: np.ndarray) -> tuple[CheckersBatch, np.ndarray]:
    """Play one step or single jump per row (frame ids [K]); (new positions, rewards float32 [K, 2])."""
    k = actions.size
    idx = s.mover.astype(np.int64) * 128 + actions  # [K] row of the per-action tables
    jmp = s.jump  # [K] this decision is a jump
    sb = _T_SRC[idx]  # [K]
    db = np.where(jmp, _T_LAND[idx], _T_STEP[idx])  # [K]
    w = s.mover == 1
    me = np.where(w, s.white, s.black) ^ (sb | db)  # [K]
    opp = np.where(w, s.black, s.white)
    kings = s.kings
    moved_king = (kings & sb) != 0  # [K]
    if jmp.any():
        ob = np.where(jmp, _T_OVER[idx], U(0))  # [K] the captured piece
        opp = opp & ~ob
        kings = kings & ~ob
    kings = kings ^ np.where(moved_king, sb | db, U(0))
    crowned = ~moved_king & np.where(jmp, _T_CROWN_LAND[idx], _T_CROWN_STEP[idx])  # [K] the move ends there
    if crowned.any():
        kings = kings | np.where(crowned, db, U(0))
    black = np.where(w, opp, me)
    white = np.where(w, me, opp)

    # A jump that did not crown goes on while the piece can jump again.
    again = jmp & ~crowned  # [K]
    cont = again
    land = _T_LAND_IDX[idx]  # [K]
    if again.any():
        a = np.flatnonzero(again)
        _, can = generate(black[a], white[a], kings[a], s.mover[a], land[a])
        cont = again.copy()
        cont[a] = can
        mover = np.where(cont, s.mover, 1 - s.mover).astype(np.int8)
        jumper = np.where(cont, land, np.int8(-1))
    else:
        mover = (1 - s.mover).astype(np.int8)
        jumper = np.full(k, -1, dtype=np.int8)
    moves, jump = generate(black, white, kings, mover, jumper)

    # History: a king's step adds the position it left; a capture or man move (or mid-jump) clears it.
    reversible = ~jmp & moved_king  # [K] (a step always ends the turn)
    hlen = np.where(reversible, s.hlen + 1, 1).astype(np.int16)
    hist, reps = s.hist, np.ones(k, dtype=np.int8)
    done = np.zeros(k, dtype=bool)
    if reversible.any():
        r = np.flatnonzero(reversible)
        hist[r, hlen[r] - 2] = compress(s.black[r]) | (compress(s.white[r]) << U(32))
        cur = compress(black[r]) | (compress(white[r]) << U(32))  # [R]
        top = int(hlen[r].max()) - 1
        reps[r] = 1 + ((hist[r, :top] == cur[:, None]) & _EARLIER[hlen[r], :top]).sum(1)
        done[r] = (hlen[r] > NO_PROGRESS_LIMIT) | ((hlen[r] > 4) & (reps[r] >= 3))  # draws, unless stuck (below)
    no_move = ~cont & ~moves.any(axis=1)  # [K] the new mover is stuck: it loses
    done |= no_move
    rewards = np.zeros((k, 2), dtype=np.float32)  # [K, 2]
    winner = np.full(k, -1, dtype=np.int8)
    if done.any():
        moves[done] = 0
        if no_move.any():
            winner[no_move] = s.mover[no_move]
            sign = np.where(s.mover[no_move] == 0, 1.0, -1.0)  # +1 if Black won
            rewards[no_move, 0] = sign
            rewards[no_move, 1] = -sign
    return CheckersBatch(black, white, kings, mover, jumper, hist, hlen, reps, moves, jump, done, winner), rewards


class BatchedCheckers(BatchedGame):
    """N checkers games at once (English draughts, the rules of `games.checkers`)."""

    name = "checkers"
    num_actions = 128
    observation_shape = (7, 8, 8)
    s: CheckersBatch

    def __init__(self, n: int, seed: int | None = None, auto_reset: bool = False):
        self.game = Checkers()
        super().__init__(n, seed, auto_reset)

    def _init(self, k: int) -> CheckersBatch:
        return init(k)

    def _transition(self, s: CheckersBatch, actions: np.ndarray) -> tuple[CheckersBatch, np.ndarray]:
        return transition(s, actions)

    @property
    def current_player(self) -> np.ndarray:
        """int8 [N]: 0 (Black) or 1 (White) to move, TERMINAL where finished."""
        return np.where(self.s.done, TERMINAL, self.s.mover).astype(np.int8)

    def legal_action_mask(self) -> np.ndarray:
        """bool [N, 128]: legal frame ids (only jumps when one exists; continuations mid-jump)."""
        s = self.s
        n = self.n
        octets = compress(s.moves).astype("<u4").view(np.uint8).reshape(n, 4, 4)  # [N, dir, byte of squares]
        spread = _SPREAD[octets] << _DIR_SHIFT  # [N, 4, 4] uint32: square 8j + i's bit moved to 4i + dir
        words = spread[:, 0] | spread[:, 1] | spread[:, 2] | spread[:, 3]  # [N, 4]: bits of ids 32j .. 32j + 31
        ids = np.ascontiguousarray(words, dtype="<u4").view(np.uint8)  # [N, 16] bytes of the 128 absolute ids
        white = s.mover == 1
        ids = np.where(white[:, None], _REV8[ids[:, ::-1]], ids)  # White's frame: id 127 - absolute id
        return np.unpackbits(ids, axis=1, bitorder="little").view(bool)  # [N, 128]

    def random_actions(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """int64 [N]: a uniformly random legal action per row (0 where finished)."""
        s = self.s
        counts = popcount(s.moves).astype(np.int64)  # [N, 4]
        cum = np.cumsum(counts, axis=1)  # [N, 4]
        total = cum[:, 3]
        r = ((rng or self.rng).random(self.n) * total).astype(np.int64)  # [N] which move, 0..total-1
        d = np.minimum((r[:, None] >= cum).sum(1), 3)  # [N] the direction holding it
        rows = np.arange(self.n)
        k = r - (cum[rows, d] - counts[rows, d])  # [N] its rank among that direction's moves
        bit = select_bit(s.moves[rows, d], k)  # [N]
        absid = (_SQ_OF_BIT[bit] - 1) * 4 + d  # [N]
        out = np.where(s.mover == 1, 127 - absid, absid)
        return np.where(total > 0, out, 0)

    def observation(self, players: int | np.ndarray | None = None) -> np.ndarray:
        """float32 [N, 7, 8, 8] from `players`' view (the board turned for White), as the scalar engine."""
        s = self.s
        n = self.n
        v1 = self._views(players) == 1  # [N]
        own = np.where(v1, s.white, s.black)
        opp = np.where(v1, s.black, s.white)
        k = s.kings
        planes = np.stack([own & ~k, own & k, opp & ~k, opp & k], axis=1)  # [N, 4]
        obs = np.zeros((n, 7, 64), dtype=np.float32)  # [N, plane, row * 8 + col] in Black's view
        obs[:, :4, _CELLS0] = (planes[:, :, None] >> _BIT_OF_SQ[None, None, :]) & U(1)
        j = np.flatnonzero(s.jumper >= 0)
        if j.size:
            obs[j, 4, _CELLS0[_SQ_OF_BIT[s.jumper[j]] - 1]] = 1.0
        obs[:, 5] = ((s.hlen - 1) / NO_PROGRESS_LIMIT)[:, None]
        obs[:, 6] = np.where(s.jumper < 0, (s.reps - 1) / 2, 0.0)[:, None]
        obs = np.where(v1[:, None, None], obs[:, :, ::-1], obs)  # White's view: the board turned
        return obs.reshape(n, 7, 8, 8)

    def _from_state(self, state: State) -> CheckersBatch:
        return self._load([state])

    def set_states(self, states: Sequence[State], indices: np.ndarray | Sequence[int] | None = None) -> None:
        """Load scalar states into rows `indices` (default 0..len(states)-1), in one batch."""
        rows = np.arange(len(states)) if indices is None else self._rows(indices)
        if rows.size != len(states):
            raise ValueError(f"set_states: {len(states)} states for {rows.size} rows")
        self._check_rows(rows)
        if states:
            put(self.s, rows, self._load(states))

    def _load(self, states: Sequence[State]) -> CheckersBatch:
        """A batch holding the scalar `states` (history included)."""
        k = len(states)
        for st in states:
            if not isinstance(st, CheckersState):
                raise TypeError(f"not a checkers state: {st!r}")
        black = np.array([st.black for st in states], dtype=np.uint64)  # type: ignore[attr-defined]
        white = np.array([st.white for st in states], dtype=np.uint64)  # type: ignore[attr-defined]
        kings = np.array([st.kings for st in states], dtype=np.uint64)  # type: ignore[attr-defined]
        mover = np.array([st.mover for st in states], dtype=np.int8)  # type: ignore[attr-defined]
        jumper = np.array([st.jumper for st in states], dtype=np.int8)  # type: ignore[attr-defined]
        hist = np.zeros((k, HIST), dtype=np.uint64)
        hlen = np.zeros(k, dtype=np.int16)
        reps = np.ones(k, dtype=np.int8)
        for i, st in enumerate(states):
            keys = [_compress_int(c & _MASK35) | _compress_int(c >> 35 & _MASK35) << 32 for c in st.hist]  # type: ignore[attr-defined]
            hist[i, : len(keys) - 1] = keys[:-1]
            hlen[i] = len(keys)
            if st.jumper < 0:  # type: ignore[attr-defined]
                reps[i] = keys.count(keys[-1])
        moves, jump = generate(black, white, kings, mover, jumper)
        done = np.array([st.is_terminal() for st in states], dtype=bool)
        moves[done] = 0
        winner = np.array([st.winner() for st in states], dtype=np.int8)  # type: ignore[attr-defined]
        return CheckersBatch(black, white, kings, mover, jumper, hist, hlen, reps, moves, jump, done, winner)

    def to_state(self, i: int) -> CheckersState:
        """Row `i` as a scalar checkers state (history included)."""
        s = self.s
        black, white, kings = int(s.black[i]), int(s.white[i]), int(s.kings[i])
        mover, jumper, hlen = int(s.mover[i]), int(s.jumper[i]), int(s.hlen[i])
        men = (black | white) & ~kings
        codes = []
        for j in range(hlen):
            key = int(s.hist[i, j]) if j < hlen - 1 else _compress_int(black) | _compress_int(white) << 32
            b, wh = _expand(key & 0xFFFFFFFF), _expand(key >> 32)
            player = mover if (hlen - 1 - j) % 2 == 0 else 1 - mover
            codes.append(b | wh << 35 | ((b | wh) & ~men) << 70 | player << 105)
        return CheckersState(self.game, black, white, kings, mover, jumper, tuple(codes))
