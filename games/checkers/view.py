"""The checkers board view for a web board (docs/web.md, "The board view"): the 32 squares and each action's squares.

Square ids are the standard numbers as strings, "1".."32" (Black, player 0, starts on 1-12). A piece is
"b"/"w" (a Black / White man) or "B"/"W" (a king), "" an empty square. An action is one step or one
single jump of a multi-jump, so its squares are [from, landing] of that one step or jump.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from games.base import as_action
from games.checkers.geometry import BIT_OF_SQUARE

if TYPE_CHECKING:  # annotations only: the game module imports this one
    from games.checkers.game import CheckersState

# (square id, its bit on the 35-bit layout), square 1 first: the view reads the three bitboards directly.
_SQUARE_BITS: tuple[tuple[str, int], ...] = tuple((str(s), 1 << BIT_OF_SQUARE[s]) for s in range(1, 33))


def board_view(state: CheckersState) -> dict[str, Any]:
    """{"kind": "checkers", "squares": {"1".."32": "b"|"B"|"w"|"W"|""}, "to_move": 0|1|None}."""
    black, white, kings = state.black, state.white, state.kings
    squares: dict[str, str] = {}
    for name, bit in _SQUARE_BITS:
        if black & bit:
            squares[name] = "B" if kings & bit else "b"
        elif white & bit:
            squares[name] = "W" if kings & bit else "w"
        else:
            squares[name] = ""
    player = state.current_player
    return {"kind": "checkers", "squares": squares, "to_move": player if player >= 0 else None}


def action_squares(state: CheckersState, action: int) -> list[str | None]:
    """[from, to] of a legal action: a step's two squares, or one jump's start and landing; IllegalActionError else."""
    action = as_action(action, state)
    # The same id is a step or a jump depending on the position, so only a legal action has squares.
    if action not in state.legal_actions():
        raise state.illegal(action)
    src, dst, _ = state.action_squares(action)
    return [str(src), str(dst)]
