"""Tic-tac-toe: X (player 0) moves first; three in a row wins; a full board is a draw.

Cells are named a1..c3, column letter then row digit, a1 bottom-left. Keypad digits 1-9 are
accepted on input, read like a phone keypad from the top-left: 1 = a3, 5 = b2, 9 = c1.
Action id = 3 * (3 - row) + column (a = 0), so id = keypad digit - 1 and ids read the board
top-left to bottom-right. No board turning is needed for player 1: the board looks the same
from both sides, so action ids are the same in both frames.

Observation: float32 [2, 3, 3] from the given player's view — plane 0 that player's marks,
plane 1 the opponent's; [plane, r, c] is cell id 3 * r + c (row 3 at r = 0).

The state is two 9-bit masks (bit i = cell id i) and every rule is a table lookup.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from games.base import TERMINAL, Game, IllegalActionError, NotationError, State, as_action
from games.render import paint, reverse

LINES = ((0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6))
FULL = 0x1FF

# Tables over all 512 masks.
_WINS = tuple(any(all(m >> i & 1 for i in line) for line in LINES) for m in range(512))
_FREE = tuple(tuple(i for i in range(9) if not m >> i & 1) for m in range(512))
_BITS = np.array([[m >> i & 1 for i in range(9)] for m in range(512)], dtype=np.float32)  # [512, 9]

# The 8 symmetries of the square as permutations of cell ids: transformed.flat = board.flat[perm].
_grid = np.arange(9).reshape(3, 3)
SYMMETRY_PERMS = np.array(
    [
        _grid,
        np.rot90(_grid, 1),
        np.rot90(_grid, 2),
        np.rot90(_grid, 3),
        np.fliplr(_grid),
        np.flipud(_grid),
        _grid.T,
        np.rot90(_grid, 2).T,
    ]
).reshape(8, 9)  # [8, 9]

_NOTATION_HELP = (
    "tic-tac-toe moves are cells a1..c3 (column a-c, row 1-3, a1 bottom-left) "
    "or keypad digits 1-9 (1 = a3 top-left, 9 = c1 bottom-right)"
)


def cell_name(action: int) -> str:
    """The cell name (a1..c3) of an action id."""
    return "abc"[action % 3] + str(3 - action // 3)


CELL_IDS: tuple[str, ...] = tuple(cell_name(i) for i in range(9))  # the board view's ids, in action-id order


def _permute_mask(mask: int, perm: np.ndarray) -> int:
    return sum(1 << i for i in range(9) if mask >> int(perm[i]) & 1)


class TicTacToe(Game):
    """Tic-tac-toe on a 3x3 board."""

    name = "tictactoe"
    num_actions = 9
    observation_shape = (2, 3, 3)
    max_payoff = 1.0
    has_chance = False
    max_game_length = 9
    player_names = ("X", "O")
    solvable = True  # 5,478 positions: exhaustive minimax is instant

    def initial_state(self) -> TicTacToeState:
        """The empty board, X to move."""
        return TicTacToeState(self, 0, 0)

    def opening_book(self) -> list[tuple[int, ...]]:
        """The 9 first moves, for arena pairs (none of them loses with best play)."""
        return [(x,) for x in range(9)]

    def symmetries(self, observation: np.ndarray, policy: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """The 8 rotations and reflections of (observation [C, 3, 3], policy [9]); identity first."""
        flat = observation.reshape(observation.shape[0], 9)
        return [(flat[:, p].reshape(observation.shape), policy[p]) for p in SYMMETRY_PERMS]

    def state_symmetries(self, state: State) -> list[State]:
        """The 8 transformed positions, in the order of `symmetries`."""
        assert isinstance(state, TicTacToeState)
        return [TicTacToeState(self, _permute_mask(state.x, p), _permute_mask(state.o, p)) for p in SYMMETRY_PERMS]

    def board_view(self, state: State) -> dict[str, Any]:
        """{"kind": "tictactoe", "cells": 9 marks "X"/"O"/"" in id order (a3 b3 c3 a2 ... c1), "ids", "to_move"}."""
        assert isinstance(state, TicTacToeState)
        x, o = state.x, state.o
        cells = ["X" if x >> i & 1 else "O" if o >> i & 1 else "" for i in range(9)]
        to_move = state.current_player if state.current_player >= 0 else None
        return {"kind": "tictactoe", "cells": cells, "ids": list(CELL_IDS), "to_move": to_move}

    def action_squares(self, state: State, action: int) -> list[str | None]:
        """[None, cell]: a mark is placed, it comes from nowhere; IllegalActionError for an id outside 0..8."""
        action = as_action(action, state)
        if not 0 <= action < 9:
            raise state.illegal(action)
        return [None, CELL_IDS[action]]


class TicTacToeState(State):
    """A tic-tac-toe position: the masks of X's and O's cells."""

    __slots__ = ("game", "x", "o", "_player", "_winner")

    def __init__(self, game: TicTacToe, x: int, o: int):
        self.game = game
        self.x = x
        self.o = o
        if _WINS[x]:
            self._winner, self._player = 0, TERMINAL
        elif _WINS[o]:
            self._winner, self._player = 1, TERMINAL
        elif x | o == FULL:
            self._winner, self._player = -1, TERMINAL
        else:
            self._winner = -1
            self._player = 0 if x.bit_count() == o.bit_count() else 1

    @property
    def current_player(self) -> int:
        """0 (X) or 1 (O) to move, or TERMINAL."""
        return self._player

    def is_terminal(self) -> bool:
        """Whether someone has three in a row or the board is full."""
        return self._player == TERMINAL

    def is_chance(self) -> bool:
        """Never: tic-tac-toe has no chance."""
        return False

    def legal_actions(self) -> list[int]:
        """The empty cells, in id order; [] when the game is over."""
        if self._player == TERMINAL:
            return []
        return list(_FREE[self.x | self.o])

    def apply(self, action: int) -> TicTacToeState:
        """The position after the mover marks cell `action`."""
        if type(action) is not int:
            action = as_action(action, self)
        if self._player < 0 or not (0 <= action < 9) or (self.x | self.o) >> action & 1:
            raise self.illegal(action)
        if self._player == 0:
            return TicTacToeState(self.game, self.x | 1 << action, self.o)
        return TicTacToeState(self.game, self.x, self.o | 1 << action)

    def returns(self) -> tuple[float, float]:
        """(1, -1) if X won, (-1, 1) if O won, (0, 0) for a draw or an unfinished game."""
        if self._winner == 0:
            return (1.0, -1.0)
        if self._winner == 1:
            return (-1.0, 1.0)
        return (0.0, 0.0)

    def observation(self, player: int) -> np.ndarray:
        """float32 [2, 3, 3]: `player`'s marks, then the opponent's."""
        own, opp = (self.x, self.o) if player == 0 else (self.o, self.x)
        return _BITS[[own, opp]].reshape(2, 3, 3)

    def key(self) -> int:
        """The two masks in one int."""
        return self.x | self.o << 9

    def action_to_string(self, action: int) -> str:
        """The cell name, e.g. 'b2'."""
        return cell_name(action)

    def parse_move(self, text: str) -> list[int]:
        """[id] for 'b2' or a keypad digit '5'; NotationError if unreadable, IllegalActionError ('b2 is taken') if not legal."""
        t = text.strip().lower()
        if len(t) == 2 and t[0] in "abc" and t[1] in "123":
            action = 3 * (3 - int(t[1])) + "abc".index(t[0])
        elif len(t) == 1 and t in "123456789":
            action = int(t) - 1
        else:
            raise NotationError(f"cannot read move {text!r}: {_NOTATION_HELP}")
        if self._player == TERMINAL:
            raise self.game_over()
        if (self.x | self.o) >> action & 1:
            raise IllegalActionError(f"{cell_name(action)} is taken")
        return [action]

    def __str__(self) -> str:
        return self.render()

    def render(
        self, viewer: int | None = None, color: bool = False, last: Sequence[int] = (), before: State | None = None
    ) -> str:
        """The board; the cells of `last` in brackets (or bold with colour); X red, O blue with colour."""
        sep = "   +---+---+---+"
        lines = [sep]
        marked = set(last)
        for r in range(3):
            row = " " + str(3 - r) + " |"
            for c in range(3):
                i = 3 * r + c
                mark = "X" if self.x >> i & 1 else "O" if self.o >> i & 1 else "."
                if color and mark != ".":
                    mark = paint(mark, "red" if mark == "X" else "blue")
                if i in marked:
                    row += f"[{mark}]|" if not color else reverse(f" {mark}", " ") + "|"
                else:
                    row += f" {mark} |"
            lines.append(row)
            lines.append(sep)
        lines.append("     a   b   c")
        if self._player == TERMINAL:
            lines.append({0: "X wins", 1: "O wins", -1: "draw"}[self._winner])
        else:
            lines.append("XO"[self._player] + " to move")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<tictactoe {self.key()}>"
