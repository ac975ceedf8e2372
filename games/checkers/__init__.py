"""English checkers (draughts): the rules, PDN records, the ACF three-move ballots, and the batched engine.

- `game`: the rules (`Checkers`, `CheckersState`), notation, FEN and the ballots;
- `geometry`: the board's squares and directions; `pdn_text`: PDN's lexical layer;
- `pdn`: PDN 3.0 files (`read`, `write`); `batched`: the numpy engine of N positions (games.batched).
"""

from __future__ import annotations

from games.checkers.game import (
    MAX_DECISIONS,
    NO_PROGRESS_LIMIT,
    NUM_ACTIONS,
    NUM_SQUARES,
    Checkers,
    CheckersState,
    ballots,
    opening_actions,
    openings,
    replay,
)

__all__ = [
    "MAX_DECISIONS",
    "NO_PROGRESS_LIMIT",
    "NUM_ACTIONS",
    "NUM_SQUARES",
    "Checkers",
    "CheckersState",
    "ballots",
    "opening_actions",
    "openings",
    "replay",
]
