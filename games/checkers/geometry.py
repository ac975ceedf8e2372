"""The checkers board layout shared by `games.checkers` and its batched twin.

The 32 dark squares (numbered 1-32, see `games.checkers`) live on a 35-bit layout with ghost bits
8, 17 and 26, where the four diagonal steps are the constant shifts +4, +5, -5 and -4 and turning
the board is bit i <-> bit 34 - i.
"""

from __future__ import annotations

NUM_BITS = 35

BIT_OF_SQUARE: list[int] = [0] * 33  # square (1..32) -> bit index; entry 0 unused
SQUARE_OF_BIT: list[int] = [0] * NUM_BITS  # bit index -> square, 0 for ghosts
for _s in range(1, 33):
    _r, _p = divmod(_s - 1, 4)
    BIT_OF_SQUARE[_s] = 4 * _r + _p + _r // 2
    SQUARE_OF_BIT[BIT_OF_SQUARE[_s]] = _s

VALID = sum(1 << BIT_OF_SQUARE[s] for s in range(1, 33))  # the 32 real squares' bits
DIRECTION_SHIFT = (4, 5, -5, -4)  # absolute directions 0..3 as bit-index offsets (as Black sees them)
CROWN = (  # each player's crowning row: Black's 29-32, White's 1-4
    sum(1 << BIT_OF_SQUARE[s] for s in range(29, 33)),
    sum(1 << BIT_OF_SQUARE[s] for s in range(1, 5)),
)


def on_board(bit: int) -> bool:
    """Whether bit index `bit` is one of the 32 squares (not off the layout, not a ghost)."""
    return 0 <= bit < NUM_BITS and SQUARE_OF_BIT[bit] != 0


def square_row_col(square: int) -> tuple[int, int]:
    """(row, column) of a square in the diagram: row 0 holds 1-4, column 0 is file a."""
    r, p = divmod(square - 1, 4)
    return r, 2 * p + (1 if r % 2 == 0 else 0)


def squares_of(mask: int) -> list[int]:
    """The squares of the bits set in `mask`, sorted."""
    return sorted(SQUARE_OF_BIT[i] for i in range(NUM_BITS) if mask >> i & 1)


__all__ = [
    "BIT_OF_SQUARE",
    "CROWN",
    "DIRECTION_SHIFT",
    "NUM_BITS",
    "SQUARE_OF_BIT",
    "VALID",
    "on_board",
    "square_row_col",
    "squares_of",
]
