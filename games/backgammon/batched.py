"""Batched backgammon: N positions as [N, 26] count arrays, legal moves as per-die source bitmasks.

The twin of `games.backgammon` (same action ids (source - 1) * 6 + (die - 1), PASS = 150; same
[204] observation; same payoffs). The dice are rolled inside `step` with the engine's seeded
Generator as soon as a turn ends (or `set_dice` fixes the next roll of chosen rows), so every
row is always at a decision node or finished.

Each row keeps the mover's and the opponent's boards in their own frames (index 0 off, 1..24
points, 25 bar), the unused dice, how many checker moves are still to come, and its legal moves
as two bitmasks of source points, each with its die. Legality works on 26-bit occupancy masks:

- `sources(occ, open, d)`: the points a checker can leave with die d (bar first; bearing off only
  when all are home, exactly or from the highest point with a larger die). It needs only which
  points are occupied, which are open (fewer than two opposing checkers), and the die.
- Non-doubles, at the roll: a first move (s, a) is legal iff after it the other die b can be used
  (both orders tried); the board after it differs from the current one in two occupancy bits, so
  all 25 candidate sources are tested at once as a [K, 25] array. If no play uses both dice, the
  larger die's sources if any, else the smaller's, else PASS.
- Doubles: with one die value a move never takes away another checker's move (own checkers do
  not block; moving only brings checkers home and lowers the highest point), so the most moves
  that can be played is what a greedy play reaches (up to 4), and every available move begins a
  maximal play: the legal moves are simply the sources while moves remain.
- Mid-turn: the sources of the die that is left.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from games.backgammon.bitboards import highest_bit, pack, sources
from games.backgammon.game import Backgammon
from games.backgammon.state import PASS, START, TESAURO_UNITS, BackgammonState
from games.base import TERMINAL, State
from games.batched.base import BatchedGame, popcount, put, select_bit

BAR = 25
_POINTS = np.arange(1, 26, dtype=np.int64)  # [25] source points 1..25
_PBITS = np.int64(1) << _POINTS  # [25]
_OPEN_VALID = sum(1 << p for p in range(1, 25))
_UNITS_T = np.array(TESAURO_UNITS, dtype=np.float32)  # [16, 4] Tesauro's units for 0..15 checkers
_DIE = np.arange(1, 7, dtype=np.int8)  # [6]
_START = np.array(START, dtype=np.int8)  # [26]


class BackgammonBatch(NamedTuple):
    """N backgammon positions at decision nodes (or finished), with their legal moves."""

    me: np.ndarray  # int8 [N, 26] the mover's checkers, own frame: 0 off, 1..24 points, 25 bar
    op: np.ndarray  # int8 [N, 26] the opponent's checkers, its own frame
    turn: np.ndarray  # int8 [N] the player moving; the winner where done
    dice: np.ndarray  # int8 [N, 6] unused dice of this turn by value (zeros where done)
    left: np.ndarray  # int8 [N] checker moves still to come this turn (0: PASS)
    opn: np.ndarray  # int64 [N] bit t: the mover may land on its point t (1..24)
    src_a: np.ndarray  # int64 [N] legal source points with die_a
    die_a: np.ndarray  # int8 [N]
    src_b: np.ndarray  # int64 [N] legal source points with die_b (0 unless both dice can start)
    die_b: np.ndarray  # int8 [N]
    next_dice: np.ndarray  # int8 [N, 2] the next roll fixed by set_dice, -1 if none
    done: np.ndarray  # bool [N]


def _roll(s: BackgammonBatch, rows: np.ndarray, rng: np.random.Generator, opening: bool) -> None:
    """Roll for `rows` (their mover already set, or chosen by the opening roll) and fill in their legal moves."""
    k = rows.size
    fixed = s.next_dice[rows]  # [K, 2]
    if opening:
        d1 = rng.integers(1, 7, size=k)
        d2 = rng.integers(1, 6, size=k)
        d2 = d2 + (d2 >= d1)  # the 30 ordered non-doubles, uniformly
    else:
        d1 = rng.integers(1, 7, size=k)
        d2 = rng.integers(1, 7, size=k)
    use = fixed[:, 0] > 0
    d1 = np.where(use, fixed[:, 0], d1).astype(np.int64)
    d2 = np.where(use, fixed[:, 1], d2).astype(np.int64)
    s.next_dice[rows] = -1
    if opening:
        if (d1 == d2).any():
            raise ValueError("set_dice: an opening roll cannot be a double")
        first = np.where(d1 > d2, 0, 1).astype(np.int8)  # d1 is player 0's die
        s.turn[rows] = first
        swap = rows[first == 1]
        if swap.size:
            me = s.me[swap].copy()
            s.me[swap] = s.op[swap]
            s.op[swap] = me
    hi, lo = np.maximum(d1, d2), np.minimum(d1, d2)
    dbl = hi == lo
    dice = np.zeros((k, 6), dtype=np.int8)
    ar = np.arange(k)
    dice[ar, hi - 1] = np.where(dbl, 4, 1)
    dice[ar[~dbl], lo[~dbl] - 1] = 1
    me = s.me[rows]  # [K, 26]
    opn = pack(s.op[rows, ::-1] < 2) & _OPEN_VALID  # [K] bit t: op's point 25 - t holds fewer than 2
    occ = pack(me > 0) & ~1  # [K]
    single = pack(me == 1)  # [K]
    src_a = np.zeros(k, dtype=np.int64)
    src_b = np.zeros(k, dtype=np.int64)
    die_a = hi.astype(np.int8)
    die_b = lo.astype(np.int8)
    left = np.zeros(k, dtype=np.int8)

    nd = np.flatnonzero(~dbl)
    if nd.size:
        o, op_, sg = occ[nd, None], opn[nd, None], single[nd, None]  # [M, 1]
        h, low = hi[nd, None], lo[nd, None]
        firsts = []
        for a, b in ((h, low), (low, h)):
            sa = sources(o, op_, a)  # [M, 1]
            t = _POINTS[None, :] - a  # [M, 25] landing point of a checker leaving s with a
            after = (o & ~(sg & _PBITS)) | np.where(t >= 1, np.int64(1) << np.maximum(t, 0), 0)  # [M, 25]
            ok = sources(after, op_, b) != 0  # [M, 25] die b still playable after (s, a)
            firsts.append(sa[:, 0] & (ok * _PBITS).sum(1))
        f_hi, f_lo = firsts
        two = (f_hi | f_lo) != 0
        s_hi = sources(occ[nd], opn[nd], hi[nd])
        s_lo = sources(occ[nd], opn[nd], lo[nd])
        use_hi = ~two & (s_hi != 0)
        src_a[nd] = np.where(two, f_hi, np.where(use_hi, s_hi, s_lo))
        src_b[nd] = np.where(two, f_lo, 0)
        die_a[nd] = np.where(two | use_hi, hi[nd], lo[nd])
        left[nd] = np.where(two, 2, (src_a[nd] != 0).astype(np.int8))

    db = np.flatnonzero(dbl)
    if db.size:
        d = hi[db]
        first = sources(occ[db], opn[db], d)
        src_a[db] = first
        count = np.zeros(db.size, dtype=np.int8)
        c = me[db].copy()  # [D, 26] a greedy play: the highest movable checker each time
        x = first
        dr = np.arange(db.size)
        for i in range(4):
            can = np.flatnonzero(x != 0)
            if can.size == 0:
                break
            count[can] += 1
            if i == 3:
                break
            p = highest_bit(x[can])
            c[dr[can], p] -= 1
            c[dr[can], np.maximum(p - d[can], 0)] += 1
            x = np.zeros(db.size, dtype=np.int64)
            x[can] = sources(pack(c[can] > 0) & ~1, opn[db][can], d[can])
        left[db] = count
    s.dice[rows] = dice
    s.left[rows] = left
    s.opn[rows] = opn
    s.src_a[rows] = src_a
    s.die_a[rows] = die_a
    s.src_b[rows] = src_b
    s.die_b[rows] = die_b


class BatchedBackgammon(BatchedGame):
    """N backgammon games at once (cubeless, gammons counted unless scoring='winloss')."""

    name = "backgammon"
    num_actions = 151
    observation_shape = (204,)
    s: BackgammonBatch

    def __init__(
        self, n: int, seed: int | None = None, auto_reset: bool = False, scoring: str = "gammons", **options: object
    ):
        if options:
            raise ValueError(
                f"the batched backgammon engine is cubeless (option scoring only), got {', '.join(sorted(options))}"
            )
        self.game = Backgammon(scoring=scoring)
        self.scoring = scoring
        super().__init__(n, seed, auto_reset)

    def _blank(self, k: int) -> BackgammonBatch:
        """k positions at the start, before the opening roll."""
        z = np.zeros(k, dtype=np.int64)
        z8 = np.zeros(k, dtype=np.int8)
        return BackgammonBatch(
            np.tile(_START, (k, 1)),
            np.tile(_START, (k, 1)),
            z8.copy(),
            np.zeros((k, 6), dtype=np.int8),
            z8.copy(),
            z.copy(),
            z.copy(),
            z8.copy(),
            z.copy(),
            z8.copy(),
            np.full((k, 2), -1, dtype=np.int8),
            np.zeros(k, dtype=bool),
        )

    def _init(self, k: int) -> BackgammonBatch:
        s = self._blank(k)
        _roll(s, np.arange(k), self.rng, opening=True)
        return s

    def reset(self, indices: np.ndarray | Sequence[int] | None = None) -> None:
        """Start new games in `indices` (default all), after the opening roll (fixed ones from set_dice kept)."""
        rows = self._rows(indices)
        if rows.size == 0:
            return
        s = self._blank(rows.size)
        s.next_dice[:] = self.s.next_dice[rows]
        _roll(s, np.arange(rows.size), self.rng, opening=True)
        put(self.s, rows, s)

    def set_dice(
        self, dice: np.ndarray | Sequence[Sequence[int]], indices: np.ndarray | Sequence[int] | None = None
    ) -> None:
        """Fix the next roll of rows `indices` (default all): dice int [K, 2], 1..6.

        The roll is used the next time the row rolls: when its turn ends in `step`, or at a reset
        (the opening roll: (player 0's die, player 1's die), not a double).
        """
        rows = self._rows(indices)
        d = np.asarray(dice, dtype=np.int64).reshape(rows.size, 2)
        if ((d < 1) | (d > 6)).any():
            raise ValueError("set_dice: dice are 1..6")
        self.s.next_dice[rows] = d

    def _transition(self, s: BackgammonBatch, actions: np.ndarray) -> tuple[BackgammonBatch, np.ndarray]:
        k = actions.size
        me, op = s.me, s.op
        passing = actions == PASS
        mv = np.flatnonzero(~passing)  # [M] rows moving a checker
        a = actions[mv]
        src = a // 6 + 1
        die = a % 6 + 1
        dst = np.maximum(src - die, 0)
        me[mv, src] -= 1
        me[mv, dst] += 1
        hit = (dst > 0) & (op[mv, 25 - dst] == 1)  # [M] a blot is hit to the bar
        h = mv[hit]
        op[h, 25 - dst[hit]] = 0
        op[h, BAR] += 1
        s.dice[mv, die - 1] -= 1
        s.left[mv] -= 1
        won = me[:, 0] == 15  # [K]
        rewards = np.zeros((k, 2), dtype=np.float32)  # [K, 2]
        if won.any():
            w = np.flatnonzero(won)
            if self.scoring == "gammons":
                pts = np.where(op[w, 0] > 0, 1.0, np.where((op[w, 19:26] > 0).any(axis=1), 3.0, 2.0))
            else:
                pts = np.ones(w.size)
            sign = np.where(s.turn[w] == 0, 1.0, -1.0) * pts
            rewards[w, 0] = sign
            rewards[w, 1] = -sign
            s.done[w] = True
            s.dice[w] = 0
            s.left[w] = 0
            s.src_a[w] = 0
            s.src_b[w] = 0
        ended = ~won & (passing | (s.left <= 0))
        mid = np.flatnonzero(~won & ~ended)
        if mid.size:  # the rest of this turn: the sources of the die left
            d = np.argmax(s.dice[mid], axis=1) + 1
            s.src_a[mid] = sources(pack(me[mid] > 0) & ~1, s.opn[mid], d)
            s.die_a[mid] = d
            s.src_b[mid] = 0
        e = np.flatnonzero(ended)
        if e.size:
            m = me[e].copy()
            me[e] = op[e]
            op[e] = m
            s.turn[e] = 1 - s.turn[e]
            _roll(s, e, self.rng, opening=False)
        return s, rewards

    @property
    def current_player(self) -> np.ndarray:
        """int8 [N]: 0 or 1 to move, TERMINAL where finished."""
        return np.where(self.s.done, TERMINAL, self.s.turn).astype(np.int8)

    def legal_action_mask(self) -> np.ndarray:
        """bool [N, 151]: checker moves that begin a legal complete play, or PASS alone."""
        s = self.s
        bits_a = ((s.src_a[:, None] >> _POINTS) & 1).astype(bool)  # [N, 25]
        bits_b = ((s.src_b[:, None] >> _POINTS) & 1).astype(bool)  # [N, 25]
        by_die = (bits_a[:, :, None] & (_DIE == s.die_a[:, None, None])) | (
            bits_b[:, :, None] & (_DIE == s.die_b[:, None, None])
        )  # [N, 25, 6]
        mask = np.zeros((self.n, 151), dtype=bool)
        mask[:, :150] = by_die.reshape(self.n, 150)
        mask[:, PASS] = ~s.done & ((s.src_a | s.src_b) == 0)
        return mask

    def random_actions(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """int64 [N]: a uniformly random legal action per row (PASS when it is the only one; 0 where finished)."""
        s = self.s
        ca = popcount(s.src_a).astype(np.int64)  # [N]
        cb = popcount(s.src_b).astype(np.int64)
        total = ca + cb
        r = ((rng or self.rng).random(self.n) * total).astype(np.int64)  # [N]
        in_a = r < ca
        bit = select_bit(np.where(in_a, s.src_a, s.src_b).astype(np.uint64), np.where(in_a, r, r - ca))
        die = np.where(in_a, s.die_a, s.die_b).astype(np.int64)
        out = np.where(total > 0, (bit - 1) * 6 + die - 1, PASS)
        return np.where(s.done, 0, out)

    def observation(self, players: int | np.ndarray | None = None) -> np.ndarray:
        """float32 [N, 204]: Tesauro's 198 units from `players`' view and the unused dice."""
        s = self.s
        n = self.n
        mine = (self._views(players) == s.turn)[:, None]  # [N, 1] the viewer is the mover
        own = np.where(mine, s.me, s.op)  # [N, 26]
        opp = np.where(mine, s.op, s.me)
        obs = np.empty((n, 204), dtype=np.float32)
        obs[:, 0:96] = _UNITS_T[own[:, 1:25]].reshape(n, 96)
        obs[:, 96:192] = _UNITS_T[opp[:, 1:25]].reshape(n, 96)
        obs[:, 192] = own[:, 25] / 2
        obs[:, 193] = own[:, 0] / 15
        obs[:, 194] = opp[:, 25] / 2
        obs[:, 195] = opp[:, 0] / 15
        live = ~s.done
        obs[:, 196] = live & mine[:, 0]
        obs[:, 197] = live & ~mine[:, 0]
        obs[:, 198:204] = s.dice
        return obs

    def _from_state(self, state: State) -> BackgammonBatch:
        assert isinstance(state, BackgammonState)
        one = self._blank(1)
        player, turn = state.current_player, state.turn
        if turn >= 0:
            one.turn[0] = turn
            one.me[0] = state.boards[turn]
            one.op[0] = state.boards[1 - turn]
        if player == TERMINAL:
            one.done[0] = True
        if player < 0:  # finished, or a chance node that set_states rolls
            return one
        for d in state.dice:
            one.dice[0, d - 1] += 1
        one.left[0] = state.left
        one.opn[0] = pack(one.op[:, ::-1] < 2)[0] & _OPEN_VALID
        by_die: dict[int, int] = {}
        for a in state.legal_actions():
            if a != PASS:
                by_die[a % 6 + 1] = by_die.get(a % 6 + 1, 0) | 1 << (a // 6 + 1)
        slots = ((one.src_a, one.die_a), (one.src_b, one.die_b))
        for (d, bits), (src, die) in zip(sorted(by_die.items(), reverse=True), slots, strict=False):
            src[0] = bits
            die[0] = d
        return one

    def set_states(self, states: Sequence[State], indices: np.ndarray | Sequence[int] | None = None) -> None:
        """Load scalar states into rows `indices`; chance nodes are rolled at once (with set_dice's dice where fixed)."""
        rows = np.arange(len(states)) if indices is None else self._rows(indices)
        self._check_rows(rows)
        pending = self.s.next_dice[rows].copy() if rows.size == len(states) else None
        super().set_states(states, indices)
        self.s.next_dice[rows] = pending
        for opening in (True, False):
            roll = [i for i, st in enumerate(states) if st.is_chance() and (st.turn < 0) == opening]
            if roll:
                _roll(self.s, rows[roll], self.rng, opening=opening)

    def to_state(self, i: int) -> BackgammonState:
        """Row `i` as a scalar backgammon state (a decision node, or terminal)."""
        s = self.s
        turn = int(s.turn[i])
        me, op = tuple(int(x) for x in s.me[i]), tuple(int(x) for x in s.op[i])
        boards = (me, op) if turn == 0 else (op, me)
        if s.done[i]:
            return BackgammonState(self.game, boards, TERMINAL, turn, ())
        counts = s.dice[i]
        dice = tuple(int(v) for v in range(6, 0, -1) for _ in range(int(counts[v - 1])))
        full = (len(dice) == 2 and dice[0] != dice[1]) or len(dice) == 4
        if full:
            return BackgammonState.after_roll(self.game, boards, turn, dice[0], dice[-1])
        return BackgammonState(self.game, boards, turn, turn, dice, int(s.left[i]))
