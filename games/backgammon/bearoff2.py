"""The exact two-sided bear-off database: cubeless and cubeful money equities when both sides have ≤ 6 checkers home.

gnubg's `gnubg_ts0.bd` covers the same positions (6 points, up to 6 checkers a side: 924 one-sided
positions, 853,776 pairs; gnubg's evaluator calls the class "Bearoff2") and, in money play, takes its
cube decisions from the database's exact cubeful equities instead of Janowski's formulas (eval.c,
`CFMONEY` for CLASS_BEAROFF2). This module computes them itself, by dynamic programming over both
sides' positions and the 21 rolls, with optimal double, take and drop decisions at every turn:

    ND(a, b, c) = Σ_roll w · max over plays a' of ( +1 if a' is empty else −V(b, a', c flipped) )
    V(a, b, opponent's cube) = ND(a, b, opponent's)
    V(a, b, c) = max(ND(a, b, c), min(1, 2 · ND(a, b, opponent's)))      (c: centred or the roller's)

per unit of cube, for the side on roll holding `a` against `b` before its cube decision; `ND` is the
"no double" equity (what gnubg stores and shows), `V` the equity after the roller's best cube action.
Each play is chosen for the cube state it is played in. With at most 6 checkers left a side has borne
off 9, so no game is a gammon and the Jacoby rule never matters. Beavers are not played inside the
recursion (only at the decision asked about; gnubg's figures agree to 2e-4 with beavers on, see
tests/games/backgammon/test_cube_oracle.py); the cube has no limit. Every play lowers the pip total, so solving
in order of the pips of both sides finds every successor solved.

`database()` builds the tables once (about 15 s on one core; the one-sided plays come from the engine through
games/backgammon/bearoff.py) and caches them as `bearoff-ts6.npz` beside the one-sided database.
"""

from __future__ import annotations

import functools
import os
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from games.backgammon import bearoff

MAX_CHECKERS = 6  # gnubg's gnubg_ts0.bd: 6 points x 6 checkers
FORMAT_VERSION = 1
CENTRE, OWNED, OPPONENT = 0, 1, 2  # cube states, seen from the side on roll
FLIP = (CENTRE, OPPONENT, OWNED)  # the same cube seen from the other side


def in_database(on_roll: Sequence[int], other: Sequence[int], max_checkers: int = MAX_CHECKERS) -> bool:
    """Whether both sides' 26 counts (own frames: 0 off, 25 bar) are home with 1..`max_checkers` checkers each."""
    return all(not any(b[7:26]) and 0 < sum(b[1:7]) <= max_checkers for b in (on_roll, other))


def _pips(pos: tuple[int, ...]) -> int:
    """The pip count of a home board (n1..n6)."""
    return sum((k + 1) * n for k, n in enumerate(pos))


def build(max_checkers: int = MAX_CHECKERS) -> tuple[np.ndarray, np.ndarray]:
    """(cubeless [P, P], no-double [3, P, P]) equities of the side on roll, indexed [cube state, roller, other].

    Positions are `bearoff.positions(max_checkers)`, in that order (0: all borne off).
    """
    order = bearoff.positions(max_checkers)
    index = {p: i for i, p in enumerate(order)}
    n = len(order)
    # aft[r][i, k]: the k-th distinct afterstate of position i after roll r, padded with its first one.
    aft = []
    for d1, d2, _ in bearoff.ROLLS:
        per = [[index[a] for a in bearoff.home_plays(p, d1, d2)] if any(p) else [0] for p in order]
        width = max(len(ts) for ts in per)
        aft.append(np.array([ts + [ts[0]] * (width - len(ts)) for ts in per], dtype=np.int64))
    weights = [w for _, _, w in bearoff.ROLLS]  # out of 36: whole numbers keep sure wins exactly 1
    pips = np.array([_pips(p) for p in order])

    # Rows: cubeless, then V (after the roller's best cube action) per cube state; flat [roller * n + other].
    # A side whose opponent has borne off has lost one cube.
    table = np.zeros((4, n, n))
    table[:, :, 0] = -1.0
    table = table.reshape(4, n * n)
    nd = np.full((3, n * n), -1.0)
    # Row of the successor read for each row: the cubeless row, then each cube state seen by the other side.
    successor = np.array([0, 1 + FLIP[CENTRE], 1 + FLIP[OWNED], 1 + FLIP[OPPONENT]])
    a_all, b_all = np.divmod(np.arange(n * n), n)
    keep = (a_all > 0) & (b_all > 0)
    a_all, b_all = a_all[keep], b_all[keep]
    total = pips[a_all] + pips[b_all]
    order_by_total = np.argsort(total, kind="stable")
    a_all, b_all, total = a_all[order_by_total], b_all[order_by_total], total[order_by_total]
    bounds = np.flatnonzero(np.diff(total)) + 1
    for a, b in zip(np.split(a_all, bounds), np.split(b_all, bounds), strict=True):
        out = np.zeros((4, len(a)))
        for r, w in enumerate(weights):
            flat = b[:, None] * n + aft[r][a]  # [m, K]: the other side on roll against each afterstate
            out += w * (-table[:, flat]).max(axis=2)[successor]
        out /= 36.0
        rows = a * n + b
        nd[:, rows] = out[1:]
        double = np.minimum(1.0, 2.0 * out[1 + OPPONENT])  # the opponent takes or drops, whichever is better for it
        table[0, rows] = out[0]
        table[1 + CENTRE, rows] = np.maximum(out[1 + CENTRE], double)
        table[1 + OWNED, rows] = np.maximum(out[1 + OWNED], double)
        table[1 + OPPONENT, rows] = out[1 + OPPONENT]
    return table[0].reshape(n, n), nd.reshape(3, n, n)


def cache_path(max_checkers: int = MAX_CHECKERS) -> Path:
    """The cache file of the two-sided database up to `max_checkers` a side (beside the one-sided one)."""
    return bearoff.cache_dir() / f"bearoff-ts{max_checkers}.npz"


def save(path: Path, cubeless: np.ndarray, nd: np.ndarray) -> None:
    """Write the tables to `path` atomically (temp file in the same folder, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            # float32 on disk halves the file; 1e-7 is far below any cube decision's margin.
            arrays = {"cubeless": cubeless.astype(np.float32), "nd": nd.astype(np.float32)}
            np.savez_compressed(f, version=np.int64(FORMAT_VERSION), **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: Path, max_checkers: int = MAX_CHECKERS) -> tuple[np.ndarray, np.ndarray]:
    """(cubeless, nd) from a database file; BearoffError in one line when it is not a valid one."""
    bad = f"{path} is not a selfplay two-sided bear-off database (delete it and it is rebuilt)"
    n = bearoff.count_positions(max_checkers)
    try:
        with np.load(path, allow_pickle=False) as z:
            version, cubeless, nd = z["version"], z["cubeless"], z["nd"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise bearoff.BearoffError(f"{bad}: {type(e).__name__}: {e}") from None
    if version.shape != () or int(version) != FORMAT_VERSION or cubeless.shape != (n, n) or nd.shape != (3, n, n):
        raise bearoff.BearoffError(f"{bad}: format {version}, arrays {cubeless.shape} and {nd.shape}")
    return cubeless.astype(np.float64), nd.astype(np.float64)


@functools.cache
def database(max_checkers: int = MAX_CHECKERS) -> tuple[dict[tuple[int, ...], int], np.ndarray, np.ndarray]:
    """(index, cubeless, nd) up to `max_checkers` a side: read from the cache, or built and cached on first use."""
    path = cache_path(max_checkers)
    index = {p: i for i, p in enumerate(bearoff.positions(max_checkers))}
    if not path.exists():
        with bearoff.building(path) as missing:  # built once when several processes want it at once
            if missing:
                cubeless, nd = build(max_checkers)
                save(path, cubeless, nd)
                return index, cubeless, nd
    cubeless, nd = load(path, max_checkers)
    return index, cubeless, nd


def equities(
    on_roll: tuple[int, ...], other: tuple[int, ...], max_checkers: int = MAX_CHECKERS
) -> tuple[float, float, float, float]:
    """(cubeless, centred, owned, opponent-owned) no-double money equities per unit cube; home boards (n1..n6)."""
    index, cubeless, nd = database(max_checkers)
    i, j = index[on_roll], index[other]
    return float(cubeless[i, j]), float(nd[CENTRE, i, j]), float(nd[OWNED, i, j]), float(nd[OPPONENT, i, j])


def board_equities(
    on_roll: Sequence[int], other: Sequence[int], max_checkers: int = MAX_CHECKERS
) -> tuple[float, float, float, float]:
    """`equities` from both sides' 26 counts (own frames), which must be `in_database`."""
    if not in_database(on_roll, other, max_checkers):
        raise bearoff.BearoffError(f"both sides need 1 to {max_checkers} checkers, all in their home boards")
    return equities(tuple(on_roll[1:7]), tuple(other[1:7]), max_checkers)


__all__ = ["board_equities", "build", "cache_path", "database", "equities", "in_database", "load", "save"]
