"""Backgammon's distinct afterstates of many decision nodes at once, as numpy boards (`Game.afterstate_batch`).

A search's inner layers (1-ply's replies, 2-ply's hundreds of nodes per candidate) need, for every
node, the value of its best play — not Turn objects. Here a whole batch of fresh turns is expanded
checker move by checker move as arrays, so a State is made only for the few rows a caller asks for:

- Each node starts as one row per order of its dice (non-doubles: high-low, then low-high; doubles:
  one row, sources non-increasing so that no permutation is played twice), and every step moves one
  checker from each legal source (`games.batched.backgammon.sources`, the batched twin's rule).
- A node's plays are the rows that made all its `left` moves (the most the roll allows, known from
  the node); rows that could not go on drop out.
- Duplicates (same boards of the same node) keep the first row, so each node's afterstates come in the
  order of `BackgammonState.plays()` (the same nested loops: order, then sources descending).

Nodes mid-turn, at PASS, or with a single usable die of a non-double take the scalar `plays()`.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import chain

import numpy as np

from games.backgammon import CHANCE, PASS, TERMINAL, Backgammon, BackgammonState
from games.backgammon_features import contact
from games.base import Afterstates, State
from games.batched.backgammon import pack, sources

_DESC = np.arange(25, 0, -1, dtype=np.int64)  # [25] source points, bar first
_TOP_MASK = (np.int64(2) << np.arange(26, dtype=np.int64)) - 1  # [26] bits 0..top


def _boards(nodes: Sequence[BackgammonState]) -> tuple[np.ndarray, np.ndarray]:
    """(the movers' boards, the opponents' boards), int8 [N, 26] each in its own frame."""
    raw = bytes(chain.from_iterable(n.boards[n._player] + n.boards[1 - n._player] for n in nodes))
    both = np.frombuffer(raw, dtype=np.uint8).reshape(len(nodes), 2, 26).astype(np.int8)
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
        if type(encoder).observations is not Backgammon.observations:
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


def afterstate_batch(game: Backgammon, nodes: Sequence[BackgammonState]) -> BoardAfterstates:
    """Every distinct afterstate of each decision node, grouped by node in `plays()` order."""
    me, op = _boards(nodes)
    mover = np.array([nd._player for nd in nodes], dtype=np.int64)
    fresh = []  # nodes at the start of a turn that uses all its dice-steps: expanded as arrays
    scalar = []
    for i, nd in enumerate(nodes):
        dice, left = nd.dice, nd._left
        full = len(dice) == 4 or (len(dice) == 2 and left == 2)
        if full and left > 0 and nd._legal != [PASS]:
            fresh.append(i)
        else:
            scalar.append(i)
    parts_me, parts_op, parts_node = [], [], []
    if fresh:
        idx = np.array(fresh, dtype=np.int64)
        hi = np.array([nodes[i].dice[0] for i in fresh], dtype=np.int64)
        lo = np.array([nodes[i].dice[-1] for i in fresh], dtype=np.int64)
        need = np.array([nodes[i]._left for i in fresh], dtype=np.int64)
        double = hi == lo
        # one row per order: doubles one (non-increasing sources), non-doubles two (high first, then low first)
        reps = np.where(double, 1, 2)
        row_node = np.repeat(np.arange(len(fresh)), reps)
        second = np.zeros(len(row_node), dtype=bool)
        second[np.cumsum(reps) - 1] = ~double  # the low-first row of each non-double
        seq = np.empty((len(row_node), 4), dtype=np.int64)
        seq[:, 0] = np.where(second, lo[row_node], hi[row_node])
        seq[:, 1] = np.where(second, hi[row_node], lo[row_node])
        seq[:, 2:] = hi[row_node, None]
        opn_node = pack(
            np.concatenate(
                [np.zeros((len(fresh), 1), bool), op[idx][:, 24:0:-1] < 2, np.zeros((len(fresh), 1), bool)], axis=1
            )
        )
        cur_me, cur_op = me[idx][row_node], op[idx][row_node]
        top = np.full(len(row_node), 25, dtype=np.int64)
        for step in range(4):
            parent, cur_me, cur_op, src = _expand(cur_me, cur_op, opn_node[row_node], seq[:, step], top)
            row_node, seq = row_node[parent], seq[parent]
            top = np.where(double[row_node], src, 25)
            done = need[row_node] == step + 1
            if done.any():
                parts_me.append(cur_me[done])
                parts_op.append(cur_op[done])
                parts_node.append(idx[row_node[done]])
                keep = ~done
                row_node, seq, cur_me, cur_op, top = row_node[keep], seq[keep], cur_me[keep], cur_op[keep], top[keep]
            if len(row_node) == 0:
                break
    made_rows: list[State] = []
    for i in scalar:
        for t in nodes[i].plays():
            s = t.afterstate
            m = int(mover[i])
            parts_me.append(np.array([s.boards[m]], dtype=np.int8))
            parts_op.append(np.array([s.boards[1 - m]], dtype=np.int8))
            parts_node.append(np.array([i], dtype=np.int64))
            made_rows.append(s)
    if not parts_node:
        empty = np.zeros((0, 26), dtype=np.int8)
        return BoardAfterstates(game, empty, empty, np.zeros(0, np.int64), np.zeros(0, np.int64), {})
    all_me, all_op, all_node = np.concatenate(parts_me), np.concatenate(parts_op), np.concatenate(parts_node)
    n_fresh = len(all_node) - len(made_rows)
    made_at = np.zeros(len(all_node), dtype=np.int64) - 1
    made_at[n_fresh:] = np.arange(len(made_rows))
    order = np.argsort(all_node, kind="stable")  # rows of a node come out of one step, in their order
    all_me, all_op, all_node, made_at = all_me[order], all_op[order], all_node[order], made_at[order]
    key = np.concatenate(
        [all_node.astype(">i4").view(np.uint8).reshape(-1, 4), all_me.view(np.uint8), all_op.view(np.uint8)], axis=1
    )
    _, first = np.unique(np.ascontiguousarray(key).view(np.dtype((np.void, key.shape[1]))).ravel(), return_index=True)
    first.sort()
    scalar_rows = np.flatnonzero(made_at[first] >= 0)
    made = {int(j): made_rows[made_at[first[j]]] for j in scalar_rows}
    return BoardAfterstates(game, all_me[first], all_op[first], mover[all_node[first]], all_node[first], made)
