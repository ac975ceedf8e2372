"""Tic-tac-toe: the rules (`game`) and the batched engine (`batched`)."""

from __future__ import annotations

from games.tictactoe.game import FULL, LINES, SYMMETRY_PERMS, TicTacToe, TicTacToeState, cell_name

__all__ = ["FULL", "LINES", "SYMMETRY_PERMS", "TicTacToe", "TicTacToeState", "cell_name"]
