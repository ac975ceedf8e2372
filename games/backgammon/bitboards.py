"""Bit tricks on backgammon boards shared by the batched engine and the batched afterstates (plays.py).

A side's points 1..25 (25 = bar) are the bits of an int64; every function works on whole arrays.
"""

from __future__ import annotations

import numpy as np

OUTSIDE = sum(1 << p for p in range(7, 26))  # points 7..24 and the bar: not home
HIGHEST = np.array([0] + [max(i + 1 for i in range(6) if m >> i & 1) for m in range(1, 64)], dtype=np.int64)  # [64]


def pack(flags: np.ndarray) -> np.ndarray:
    """int64 [K]: bit i set where flags[:, i] (bool [K, 26])."""
    b = np.packbits(flags, axis=1, bitorder="little")  # [K, 4] uint8
    return np.ascontiguousarray(b).view("<u4")[:, 0].astype(np.int64)


def sources(occ: np.ndarray, opn: np.ndarray, d: np.ndarray) -> np.ndarray:
    """int64 bitmask of the points (1..25) a checker can move from with die d (any broadcastable shapes)."""
    d = np.asarray(d, dtype=np.int64)
    normal = occ & (opn << d) & 0x1FFFFFE  # s in d+1..24 landing on an open point
    home = (occ & OUTSIDE) == 0
    hp = HIGHEST[(occ >> 1) & 63]  # highest occupied home point, 0 if none
    bear = (occ & (1 << d)) | np.where((hp > 0) & (hp < d), np.int64(1) << hp, 0)
    board = normal | np.where(home, bear, 0)
    enter = np.where((opn >> (25 - d)) & 1, 1 << 25, 0)
    return np.where((occ >> 25) & 1, enter, board)


def highest_bit(x: np.ndarray) -> np.ndarray:
    """int64 [K]: index of the highest set bit of each x > 0."""
    return np.frexp(x.astype(np.float64))[1].astype(np.int64) - 1
