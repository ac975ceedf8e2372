"""Batched tic-tac-toe: N boards as two 9-bit masks each; every rule is a lookup in a 512-row table.

The twin of `games.tictactoe` (same cell ids 0..8, same [2, 3, 3] observation, X = player 0 first).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from games.base import TERMINAL, State
from games.batched.base import BatchedGame, put
from games.tictactoe.game import FULL, LINES, TicTacToe, TicTacToeState

_MASKS = np.arange(512)
_WINS = np.array([any(all(m >> i & 1 for i in line) for line in LINES) for m in range(512)])  # [512]
_BITS = ((_MASKS[:, None] >> np.arange(9)) & 1).astype(bool)  # [512, 9] bit i of mask m
_BITS_F = _BITS.astype(np.float32)  # [512, 9]
_FREE = ~_BITS  # [512, 9] empty cells
_FREE_COUNT = _FREE.sum(1)  # [512]
_FREE_LIST = np.zeros((512, 9), dtype=np.int64)  # [512, 9] the empty cells in id order, padded
for _m in range(512):
    _cells = np.flatnonzero(_FREE[_m])
    _FREE_LIST[_m, : _cells.size] = _cells
_POW = (1 << np.arange(9)).astype(np.int16)  # [9]


class TTTState(NamedTuple):
    """N positions: X's and O's cell masks, the mover, and the result."""

    x: np.ndarray  # int16 [N] bit i = X on cell i
    o: np.ndarray  # int16 [N] bit i = O on cell i
    player: np.ndarray  # int8 [N] 0 (X) or 1 (O) to move; the last mover where done
    done: np.ndarray  # bool [N]
    winner: np.ndarray  # int8 [N] 0, 1, or -1 (draw or unfinished)


def init(k: int) -> TTTState:
    """k empty boards, X to move."""
    z = np.zeros(k, dtype=np.int16)
    return TTTState(z, z.copy(), np.zeros(k, dtype=np.int8), np.zeros(k, dtype=bool), np.full(k, -1, dtype=np.int8))


def transition(s: TTTState, actions: np.ndarray) -> tuple[TTTState, np.ndarray]:
    """The boards after each mover marks cell `actions` [K]; rewards float32 [K, 2]."""
    bit = _POW[actions]  # [K]
    is_x = s.player == 0  # [K]
    x = np.where(is_x, s.x | bit, s.x)  # [K]
    o = np.where(is_x, s.o, s.o | bit)  # [K]
    win = _WINS[np.where(is_x, x, o)]  # [K] the mover completed a line
    done = win | ((x | o) == FULL)  # [K]
    winner = np.where(win, s.player, -1).astype(np.int8)  # [K]
    rewards = np.zeros((actions.size, 2), dtype=np.float32)  # [K, 2]
    sign = np.where(is_x, 1.0, -1.0).astype(np.float32) * win  # [K] +1 if X won, -1 if O won
    rewards[:, 0] = sign
    rewards[:, 1] = -sign
    player = np.where(done, s.player, 1 - s.player).astype(np.int8)  # [K]
    return TTTState(x, o, player, done, winner), rewards


class BatchedTicTacToe(BatchedGame):
    """N tic-tac-toe games at once."""

    name = "tictactoe"
    num_actions = 9
    observation_shape = (2, 3, 3)

    def __init__(self, n: int, seed: int | None = None, auto_reset: bool = False):
        self.game = TicTacToe()
        super().__init__(n, seed, auto_reset)

    def _init(self, k: int) -> TTTState:
        return init(k)

    def _transition(self, s: TTTState, actions: np.ndarray) -> tuple[TTTState, np.ndarray]:
        return transition(s, actions)

    @property
    def current_player(self) -> np.ndarray:
        """int8 [N]: 0 (X) or 1 (O) to move, TERMINAL where finished."""
        return np.where(self.s.done, TERMINAL, self.s.player).astype(np.int8)

    def legal_action_mask(self) -> np.ndarray:
        """bool [N, 9]: the empty cells of unfinished boards."""
        s = self.s
        return _FREE[s.x | s.o] & ~s.done[:, None]

    def random_actions(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """int64 [N]: a uniformly random empty cell per row (0 where finished)."""
        s = self.s
        occ = s.x | s.o  # [N]
        k = (_FREE_COUNT[occ] * (rng or self.rng).random(self.n)).astype(np.int64)  # [N]
        return np.where(s.done, 0, _FREE_LIST[occ, k])

    def observation(self, players: int | np.ndarray | None = None) -> np.ndarray:
        """float32 [N, 2, 3, 3]: the viewer's marks, then the opponent's."""
        s = self.s
        view0 = self._views(players) == 0  # [N]
        own = np.where(view0, s.x, s.o)  # [N]
        opp = np.where(view0, s.o, s.x)  # [N]
        return np.stack([_BITS_F[own], _BITS_F[opp]], axis=1).reshape(self.n, 2, 3, 3)

    def rewards_of_done(self) -> np.ndarray:
        """float32 [N, 2]: the returns of each row (zeros where unfinished or drawn)."""
        w = self.s.winner
        r = np.zeros((self.n, 2), dtype=np.float32)
        r[:, 0] = np.where(w == 0, 1.0, np.where(w == 1, -1.0, 0.0))
        r[:, 1] = -r[:, 0]
        return r

    def _from_state(self, state: State) -> TTTState:
        return self._load([state])

    def set_states(self, states: Sequence[State], indices: np.ndarray | Sequence[int] | None = None) -> None:
        """Load scalar states into rows `indices` (default 0..len(states)-1), in one batch."""
        rows = np.arange(len(states)) if indices is None else self._rows(indices)
        if rows.size != len(states):
            raise ValueError(f"set_states: {len(states)} states for {rows.size} rows")
        self._check_rows(rows)
        if states:
            put(self.s, rows, self._load(states))

    def _load(self, states: Sequence[State]) -> TTTState:
        """A batch holding the scalar `states`."""
        for st in states:
            if not isinstance(st, TicTacToeState):
                raise TypeError(f"not a tic-tac-toe state: {st!r}")
        x = np.array([st.x for st in states], dtype=np.int16)  # type: ignore[attr-defined]
        o = np.array([st.o for st in states], dtype=np.int16)  # type: ignore[attr-defined]
        xwin, owin = _WINS[x], _WINS[o]
        done = xwin | owin | ((x | o) == FULL)
        winner = np.where(xwin, 0, np.where(owin, 1, -1)).astype(np.int8)
        nx, no = _BITS[x].sum(1), _BITS[o].sum(1)
        player = np.where(done, np.where(nx > no, 0, 1), np.where(nx == no, 0, 1)).astype(np.int8)
        return TTTState(x, o, player, done, winner)

    def to_state(self, i: int) -> TicTacToeState:
        """Row `i` as a scalar tic-tac-toe state."""
        return TicTacToeState(self.game, int(self.s.x[i]), int(self.s.o[i]))
