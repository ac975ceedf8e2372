"""Backgammon's afterstates of many turns at once, as numpy boards (`Game.afterstate_batch`, `Game.roll_batch`).

A search's inner layers (1-ply's replies, 2-ply's 441 (reply, roll) turns per candidate) need, for every
node, the value of its best play — not Turn objects, nor decision nodes. Here a whole batch of fresh
rolls is expanded checker move by checker move as arrays, and a State is made only for the rows a caller
asks for (`BoardAfterstates.state`):

- Each roll starts as one row per order of its dice (non-doubles: high-low, then low-high; doubles: one
  row, sources non-increasing so that no permutation is played twice); every step moves one checker from
  each legal source (`games.backgammon.batched.sources`, the batched twin's rule).
- The rules of a whole turn, from the rows alone: the plays are the rows that made the most moves any row of
  that roll made; with a single die of a non-double, the larger die's moves if there are any; with none,
  PASS (the boards unchanged).
- Duplicates (the same boards from the same roll) keep their first row, so each node's afterstates come in
  the order of `BackgammonState.plays()` (its nested loops: order, then sources descending; single moves
  by source ascending, as its sorted legal actions).

Decision nodes mid-turn take the scalar `plays()`.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import chain
from typing import TYPE_CHECKING

import numpy as np

from games.backgammon.bitboards import pack, sources
from games.backgammon.features import contact
from games.backgammon.state import BackgammonState
from games.base import CHANCE, TERMINAL, Afterstates, Rolled, State

if TYPE_CHECKING:  # annotations only: the game calls this module
    from games.backgammon.game import Backgammon

_DESC = np.arange(25, 0, -1, dtype=np.int64)  # [25] source points, bar first
_TOP_MASK = (np.int64(2) << np.arange(26, dtype=np.int64)) - 1  # [26] bits 0..top


def _boards(states: Sequence[BackgammonState], sides: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """(each state's board of side `sides[i]`, the other side's), int8 [N, 26] each in its own frame."""
    raw = bytes(chain.from_iterable(s.boards[m] + s.boards[1 - m] for s, m in zip(states, sides, strict=True)))
    both = np.frombuffer(raw, dtype=np.uint8).reshape(len(states), 2, 26).astype(np.int8)
    return both[:, 0], both[:, 1]


def _expand(me: np.ndarray, op: np.ndarray, opn: np.ndarray, die: np.ndarray, top: np.ndarray):
    """Every row moved one checker with its die from each legal source at most `top`, in row-then-source order.

    Returns (parent row [K], the moved boards me [K, 26] and op [K, 26], the source used [K]).
    """
    occ = pack(me > 0) & ~np.int64(1)  # points 1..25 occupied (bit 0, off, is not a source)
    mask = sources(occ, opn, die) & _TOP_MASK[top]
    parent, col = np.nonzero((mask[:, None] >> _DESC) & 1)
    src = _DESC[col]
    d = die[parent]
    lands = np.maximum(src - d, 0)
    k = np.arange(len(parent))
    me2, op2 = me[parent], op[parent]
    me2[k, src] -= 1
    me2[k, lands] += 1
    hit = (lands > 0) & (op2[k, 25 - lands] == 1)
    op2[k[hit], 25 - lands[hit]] = 0
    op2[k[hit], 25] += 1
    return parent, me2, op2, src


class BoardAfterstates(Afterstates):
    """Afterstates held as boards: row j is `mover[j]`'s board `me[j]` against `op[j]`, made at node `node[j]`."""

    def __init__(
        self,
        game: Backgammon,
        me: np.ndarray,
        op: np.ndarray,
        mover: np.ndarray,
        node: np.ndarray,
        made: dict[int, State],
    ):
        self.game = game
        self.me, self.op, self.mover, self.node = me, op, mover, node  # [M, 26] int8, [M, 26] int8, [M], [M]
        self._made = made  # rows already a State (from the scalar enumeration)
        off = me[:, 0] == 15
        self.maybe_over = off
        home = ~(me[:, 7:].any(axis=1) | op[:, 7:].any(axis=1))
        self.maybe_exact = home & (me[:, 0] > 0) & (op[:, 0] > 0) & ~off

    def __len__(self) -> int:
        return len(self.node)

    def state(self, j: int) -> State:
        """Row j as a BackgammonState (the one `plays()` makes)."""
        made = self._made.get(j)
        if made is not None:
            return made
        mover = int(self.mover[j])
        mine, theirs = tuple(self.me[j].tolist()), tuple(self.op[j].tolist())
        boards = (mine, theirs) if mover == 0 else (theirs, mine)
        if mine[0] == 15:
            made = BackgammonState(self.game, boards, TERMINAL, mover, ())
        else:
            made = BackgammonState(self.game, boards, CHANCE, 1 - mover, ())
        self._made[j] = made
        return made

    def observations(self, encoder: object, player: int) -> np.ndarray:
        """[M, D] as `encoder.observations` of the rows' states would give, without making them where it can."""
        if type(encoder).observations is not type(self.game).observations:  # another encoding: the states' own
            return super().observations(encoder, player)
        own = self.mover == player
        viewer = np.where(own[:, None], self.me, self.op)
        other = np.where(own[:, None], self.op, self.me)
        boards = np.stack([viewer, other], axis=1).astype(np.uint8)  # [M, 2, 26] seen by player
        turn_unit = np.where(self.maybe_over, -1, np.where(own, 197, 196))  # the one who did not move rolls next
        return encoder.board_observations(boards, turn_unit)

    def position_class(self) -> np.ndarray:
        """0 in contact, 1 in a pure race: [M]."""
        return 1 - contact(self.me, self.op).astype(np.int64)


def _turn_rows(me: np.ndarray, op: np.ndarray, hi: np.ndarray, lo: np.ndarray) -> tuple[np.ndarray, ...]:
    """Every complete play of fresh rolls hi-lo (hi >= lo) at boards me / op [N, 26] (the mover's, its opponent's).

    The rules of a whole turn: play as many dice as the roll allows (a double up to four), with a non-double
    the larger die when only one can be played; no play at all is PASS (the boards unchanged). Returns
    (me [K, 26], op [K, 26], node [K]) grouped by node in `plays()` order, duplicates not yet removed.
    """
    n = len(me)
    double = hi == lo
    reps = np.where(double, 1, 2)  # doubles: one row (non-increasing sources); others: high first, then low first
    row_node = np.repeat(np.arange(n), reps)
    second = np.zeros(len(row_node), dtype=bool)
    second[np.cumsum(reps) - 1] = ~double  # the low-first row of each non-double
    seq = np.empty((len(row_node), 4), dtype=np.int64)
    seq[:, 0] = np.where(second, lo[row_node], hi[row_node])
    seq[:, 1] = np.where(second, hi[row_node], lo[row_node])
    seq[:, 2:] = hi[row_node, None]
    edge = np.zeros((n, 1), dtype=bool)
    opn = pack(np.concatenate([edge, op[:, 24:0:-1] < 2, edge], axis=1))  # [N] the mover's open points 1..24
    cur_me, cur_op, cur_second = me[row_node], op[row_node], second
    top = np.full(len(row_node), 25, dtype=np.int64)
    steps = []  # per step: (me, op, node, source, low die first)
    for step in range(4):
        live = np.ones(len(row_node), dtype=bool) if step < 2 else double[row_node]
        row_node, seq, cur_me, cur_op, top, cur_second = (
            a[live] for a in (row_node, seq, cur_me, cur_op, top, cur_second)
        )
        if len(row_node) == 0:
            break
        parent, cur_me, cur_op, src = _expand(cur_me, cur_op, opn[row_node], seq[:, step], top)
        row_node, seq, cur_second = row_node[parent], seq[parent], cur_second[parent]
        top = np.where(double[row_node], src, 25)
        steps.append((cur_me, cur_op, row_node, src, cur_second))
    depth = np.zeros(n, dtype=np.int64)  # the most checker moves each node's roll can play
    for k, (_, _, nodes, _, _) in enumerate(steps):
        depth[nodes] = k + 1
    parts_me, parts_op, parts_node = [], [], []
    for k, (m, o, nodes, src, low_first) in enumerate(steps):
        keep = depth[nodes] == k + 1
        if k == 0:  # one die only: the larger if it plays (rows of the high-first order), sources ascending
            has_high = np.zeros(n, dtype=bool)
            has_high[nodes[keep & ~low_first]] = True
            keep &= ~(low_first & has_high[nodes])
            rows = np.flatnonzero(keep)
            rows = rows[np.lexsort((src[rows], nodes[rows]))]
        else:
            rows = np.flatnonzero(keep)
        parts_me.append(m[rows])
        parts_op.append(o[rows])
        parts_node.append(nodes[rows])
    stuck = np.flatnonzero(depth == 0)  # PASS
    parts_me.append(me[stuck])
    parts_op.append(op[stuck])
    parts_node.append(stuck)
    all_node = np.concatenate(parts_node)
    order = np.argsort(all_node, kind="stable")  # each node's rows come from one part, in their order
    return np.concatenate(parts_me)[order], np.concatenate(parts_op)[order], all_node[order]


def _distinct(
    game: Backgammon,
    me: np.ndarray,
    op: np.ndarray,
    node: np.ndarray,
    mover: np.ndarray,
    made_at: np.ndarray | None = None,
    made: Sequence[State] = (),
) -> BoardAfterstates:
    """The batch of rows grouped by node, each node's duplicates after its first dropped.

    `made_at` [K]: where a row is already a State, its index in `made` (-1 elsewhere).
    """
    key = np.concatenate(
        [node.astype(">i4").view(np.uint8).reshape(-1, 4), me.view(np.uint8), op.view(np.uint8)], axis=1
    )
    _, first = np.unique(np.ascontiguousarray(key).view(np.dtype((np.void, key.shape[1]))).ravel(), return_index=True)
    first.sort()
    kept: dict[int, State] = {}
    if made_at is not None:
        at = made_at[first]
        kept = {int(j): made[at[j]] for j in np.flatnonzero(at >= 0)}
    return BoardAfterstates(game, me[first], op[first], mover[node[first]], node[first], kept)


def afterstate_batch(game: Backgammon, nodes: Sequence[BackgammonState]) -> BoardAfterstates:
    """Every distinct afterstate of each decision node, grouped by node in `plays()` order."""
    mover = np.array([nd._player for nd in nodes], dtype=np.int64)
    me, op = _boards(nodes, mover.tolist())
    fresh = [i for i, nd in enumerate(nodes) if len(nd.dice) == 4 or (len(nd.dice) == 2 and nd.dice[0] != nd.dice[1])]
    mid_turn = sorted(set(range(len(nodes))) - set(fresh))
    idx = np.array(fresh, dtype=np.int64)
    hi = np.array([nodes[i].dice[0] for i in fresh], dtype=np.int64)
    lo = np.array([nodes[i].dice[-1] for i in fresh], dtype=np.int64)
    f_me, f_op, f_node = _turn_rows(me[idx], op[idx], hi, lo)
    scalar = [(i, t.afterstate) for i in mid_turn for t in nodes[i].plays()]  # mid-turn: the scalar enumeration
    made = [after for _, after in scalar]
    made_node = np.array([i for i, _ in scalar], dtype=np.int64)
    m_me, m_op = _boards(made, mover[made_node].tolist()) if made else (f_me[:0], f_op[:0])
    all_node = np.concatenate([idx[f_node], made_node])
    made_at = np.concatenate([np.full(len(f_node), -1), np.arange(len(made))])
    order = np.argsort(all_node, kind="stable")  # each node's rows come from one of the two, in their order
    all_me, all_op = np.concatenate([f_me, m_me])[order], np.concatenate([f_op, m_op])[order]
    return _distinct(game, all_me, all_op, all_node[order], mover, made_at[order], made)


def roll_batch(game: Backgammon, chance_nodes: Sequence[BackgammonState]) -> Rolled:
    """Each chance node's 21 rolls as decision nodes (in `chance_outcomes()` order) and all their afterstates."""
    n = len(chance_nodes)
    roller = np.array([c._turn for c in chance_nodes], dtype=np.int64)
    outcomes = chance_nodes[0].chance_outcomes()  # the 21 regular rolls: the same at every node past the opening
    roll_hi = np.array([max(o // 6, o % 6) + 1 for o, _ in outcomes], dtype=np.int64)  # [21]
    roll_lo = np.array([min(o // 6, o % 6) + 1 for o, _ in outcomes], dtype=np.int64)  # [21]
    k = len(outcomes)
    mine, theirs = _boards(chance_nodes, roller.tolist())
    me, op = np.repeat(mine, k, axis=0), np.repeat(theirs, k, axis=0)  # [21N, 26]
    hi, lo = np.tile(roll_hi, n), np.tile(roll_lo, n)
    r_me, r_op, r_node = _turn_rows(me, op, hi, lo)
    player = np.repeat(roller, k)
    batch = _distinct(game, r_me, r_op, r_node, player)
    return Rolled(np.repeat(np.arange(n), k), np.tile([p for _, p in outcomes], n), player, batch)
