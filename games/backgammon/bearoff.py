"""The exact one-sided bear-off database: for one side's home board, the distribution of rolls to bear off.

A position is one side's checkers on its points 1..6 (0..15 in all, the rest borne off), written as a
6-tuple `(n1, ..., n6)` or a `{point: count}` dict. For each position the database holds P(all borne off
in exactly n rolls), n = 0..N-1, when the side plays every roll to minimise its expected number of rolls
(the standard one-sided database: gnubg's `gnubg_os0.bd`, Hugh Sconyers' definition), and that mean.
Legal plays come from `games.backgammon` itself (the larger-die, both-dice and doubles rules are the
engine's). Ties between plays with the same mean go to the play whose afterstate has the lowest index.

Positions are indexed combinatorially: by checker count, then lexicographically on (n1, ..., n6);
up to 15 checkers there are C(21, 6) = 54,264. `bearoff_distribution(points)` and `expected_rolls(points)`
read the full database, built once (about 10 s on one core; 5 MB on disk, see docs/backgammon.md) and cached as
`bearoff-os15.npz` in `$SELFPLAY_CACHE_DIR`, else `$XDG_CACHE_HOME/selfplay`, else `~/.cache/selfplay`.
"""

from __future__ import annotations

import fcntl
import functools
import math
import os
import tempfile
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from games.backgammon.state import BackgammonState

POINTS = 6
MAX_CHECKERS = 15
FORMAT_VERSION = 1
# The 21 distinct rolls (higher die first) and their weights out of 36.
ROLLS = tuple((a, b, 1 if a == b else 2) for a in range(1, 7) for b in range(1, a + 1))


class BearoffError(ValueError):
    """A bad bear-off position or a corrupt database file."""


def positions(max_checkers: int = MAX_CHECKERS) -> list[tuple[int, ...]]:
    """Every home-board position with up to `max_checkers` checkers, in index order."""
    if not (isinstance(max_checkers, int) and 0 <= max_checkers <= MAX_CHECKERS):
        raise BearoffError(f"max_checkers must be an int 0..{MAX_CHECKERS}, got {max_checkers!r}")
    out = []
    for total in range(max_checkers + 1):
        out.extend(_compositions(total, POINTS))
    return out


def _compositions(total: int, parts: int) -> list[tuple[int, ...]]:
    """Every `parts`-tuple of counts >= 0 summing to `total`, in lexicographic order."""
    if parts == 1:
        return [(total,)]
    return [(n, *rest) for n in range(total + 1) for rest in _compositions(total - n, parts - 1)]


def count_positions(max_checkers: int = MAX_CHECKERS) -> int:
    """How many positions hold up to `max_checkers` checkers on 6 points: C(max_checkers + 6, 6)."""
    return math.comb(max_checkers + POINTS, POINTS)


def as_points(points: Sequence[int] | Mapping[int, int]) -> tuple[int, ...]:
    """`points` as the 6-tuple (checkers on points 1..6); BearoffError naming what is accepted."""
    if isinstance(points, Mapping):
        board = [0] * POINTS
        for p, n in points.items():
            if not (isinstance(p, int) and 1 <= p <= POINTS):
                raise BearoffError(f"bear-off points are 1..6, got point {p!r}")
            board[p - 1] = n
    else:
        board = list(points)
        if len(board) != POINTS:
            raise BearoffError(f"a bear-off position is 6 counts (points 1..6), got {len(board)}")
    if not all(isinstance(n, int | np.integer) and n >= 0 for n in board):
        raise BearoffError(f"checker counts must be ints >= 0, got {board}")
    board = [int(n) for n in board]
    if sum(board) > MAX_CHECKERS:
        raise BearoffError(f"a side has at most {MAX_CHECKERS} checkers, got {sum(board)}")
    return tuple(board)


def home_afterstates(pos: tuple[int, ...], d1: int, d2: int) -> list[tuple[int, ...]]:
    """The distinct home boards after each legal play of d1-d2 from `pos`, from the engine's `plays()`."""
    # The opponent's lone checker on its own 1-point (the mover's 24) never meets a home-board play.
    me = (MAX_CHECKERS - sum(pos), *pos, *(0,) * (25 - POINTS))
    op = (MAX_CHECKERS - 1, 1, *(0,) * 24)
    # Only the boards are read: the states need no game (no observation, record or cube is asked of them).
    state = BackgammonState.after_roll(None, (me, op), 0, d1, d2)  # type: ignore[arg-type]
    mover = state.current_player
    return [tuple(turn.afterstate.boards[mover][1 : POINTS + 1]) for turn in state.plays()]


def home_plays(pos: tuple[int, ...], d1: int, d2: int) -> list[tuple[int, ...]]:
    """The distinct home boards after each legal play of d1-d2 from `pos`: `home_afterstates` without the engine.

    With no opponent in the way every die is playable while a checker is left (a die higher than every checker
    bears off the highest), so a play is every die in turn, in either order, until the board is empty; the
    engine's larger-die and both-dice rules never bind. tests/games/backgammon/test_bearoff.py checks that
    this and the engine's plays agree.
    """
    boards = {pos}
    for die in (d1,) * 4 if d1 == d2 else (d1, d2):
        boards = {after for board in boards for after in one_die(board, die)}
    if d1 != d2:
        boards |= {after for board in one_die(pos, d2) for after in one_die(board, d1)}
    return sorted(boards)


def one_die(board: tuple[int, ...], die: int) -> list[tuple[int, ...]]:
    """The home boards after playing one `die` from `board` (the board itself when it is empty)."""
    highest = max((k for k in range(POINTS) if board[k]), default=-1)
    if highest < 0:
        return [board]
    out = []
    for k in range(highest + 1):
        if board[k] and (k + 1 >= die or k == highest):
            after = list(board)
            after[k] -= 1
            if k + 1 > die:
                after[k - die] += 1  # a move down; otherwise borne off (exactly, or the highest with a larger die)
            out.append(tuple(after))
    return out


def build(max_checkers: int = MAX_CHECKERS) -> tuple[list[tuple[int, ...]], np.ndarray, np.ndarray]:
    """The database up to `max_checkers`: (positions, dist [P, N] float64, mean [P] float64).

    dist[i, n] = P(position i needs exactly n rolls); N is one past the longest possible bear-off.
    Ties between plays go to the afterstate with the lowest index (the order `(mean, index)`).
    """
    order = positions(max_checkers)
    index = {p: i for i, p in enumerate(order)}
    # Every die lowers the pip count, so solving in pip order finds every afterstate solved.
    by_pips = sorted(range(len(order)), key=lambda i: sum((k + 1) * n for k, n in enumerate(order[i])))
    # Each roll but the last moves at least 2 pips, so 90 pips take at most 45 rolls.
    width = max(sum((k + 1) * n for k, n in enumerate(p)) for p in order) // 2 + 2
    dist = np.zeros((len(order), width))
    weights = np.array([w / 36 for *_, w in ROLLS])  # [21]
    mean = [0.0] * len(order)  # a list: a million scalar reads are several times faster than numpy's
    # best[k][d - 1][i]: the best board (by (mean, index)) after playing die d k times from position i. A play
    # is one die then the best rest, so the rolls' choices are a min over at most six boards each, not over
    # every play listed afresh (54,264 positions x 21 rolls: ~4 s instead of ~60 s).
    best = [[[0] * len(order) for _ in range(POINTS)] for _ in range(4)]
    for i in by_pips:
        pos = order[i]
        after = [[index[b] for b in one_die(pos, d)] for d in range(1, POINTS + 1)]  # [die][successor]
        if any(pos):
            chosen = []  # the afterstate played for each roll
            for d1, d2, _ in ROLLS:
                if d1 == d2:
                    rest = best[3][d1 - 1]
                    chosen.append(min((mean[rest[j]], rest[j]) for j in after[d1 - 1])[1])
                else:
                    one, two = best[1][d2 - 1], best[1][d1 - 1]
                    chosen.append(
                        min(
                            min((mean[one[j]], one[j]) for j in after[d1 - 1]),
                            min((mean[two[j]], two[j]) for j in after[d2 - 1]),
                        )[1]
                    )
            dist[i, 1:] = weights @ dist[chosen, :-1]
            mean[i] = 1.0 + sum(w * mean[c] for w, c in zip(weights, chosen, strict=True))
        else:
            dist[i, 0] = 1.0  # all borne off
        for d in range(POINTS):
            best[0][d][i] = i
            for k in range(1, 4):
                prev = best[k - 1][d]
                best[k][d][i] = min((mean[prev[j]], prev[j]) for j in after[d])[1]
    last = int(np.flatnonzero(dist.any(axis=0)).max())
    return order, dist[:, : last + 1], np.array(mean)


def cache_dir() -> Path:
    """Where the database is cached: $SELFPLAY_CACHE_DIR, else $XDG_CACHE_HOME/selfplay, else ~/.cache/selfplay."""
    if os.environ.get("SELFPLAY_CACHE_DIR"):
        return Path(os.environ["SELFPLAY_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "selfplay"


@contextmanager
def building(path: Path) -> Iterator[bool]:
    """Hold the lock of cache file `path` (a `.lock` beside it) while it is built; yields whether it must be built.

    Processes that want the same missing database at once (arena or test workers) build it once: the others wait
    for the first and then read its file instead of repeating minutes of work.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        yield not path.exists()


def save(path: Path, max_checkers: int, dist: np.ndarray, mean: np.ndarray) -> None:
    """Write a database to `path` atomically (temp file in the same folder, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(
                f, version=np.int64(FORMAT_VERSION), max_checkers=np.int64(max_checkers), dist=dist, mean=mean
            )
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: Path, max_checkers: int = MAX_CHECKERS) -> tuple[np.ndarray, np.ndarray]:
    """(dist, mean) from a database file; BearoffError in one line when it is not a valid one."""
    bad = f"{path} is not a selfplay bear-off database (delete it and it is rebuilt)"
    try:
        with np.load(path, allow_pickle=False) as z:
            version, stored, dist, mean = z["version"], z["max_checkers"], z["dist"], z["mean"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise BearoffError(f"{bad}: {type(e).__name__}: {e}") from None
    n = count_positions(max_checkers)
    if version.shape != () or int(version) != FORMAT_VERSION or int(stored) != max_checkers:
        raise BearoffError(
            f"{bad}: format {version} for {stored} checkers, expected {FORMAT_VERSION} for {max_checkers}"
        )
    if dist.ndim != 2 or dist.shape[0] != n or mean.shape != (n,) or dist.dtype != np.float64:
        raise BearoffError(
            f"{bad}: arrays {dist.shape} {dist.dtype} and {mean.shape}, expected ({n}, N) float64 and ({n},)"
        )
    if not (
        np.all(dist >= 0) and np.allclose(dist.sum(axis=1), 1.0) and np.allclose(dist @ np.arange(dist.shape[1]), mean)
    ):
        raise BearoffError(f"{bad}: its distributions do not sum to 1 or do not match their means")
    return dist, mean


def cache_path(max_checkers: int = MAX_CHECKERS) -> Path:
    """The cache file of the database up to `max_checkers` checkers."""
    return cache_dir() / f"bearoff-os{max_checkers}.npz"


@functools.cache
def database(max_checkers: int = MAX_CHECKERS) -> tuple[dict[tuple[int, ...], int], np.ndarray, np.ndarray]:
    """The database (index, dist, mean) up to `max_checkers`: read from the cache, or built and cached on first use."""
    order = positions(max_checkers)
    path = cache_path(max_checkers)
    if not path.exists():
        with building(path) as missing:
            if missing:
                _, dist, mean = build(max_checkers)
                save(path, max_checkers, dist, mean)
                return {p: i for i, p in enumerate(order)}, dist, mean
    dist, mean = load(path, max_checkers)
    return {p: i for i, p in enumerate(order)}, dist, mean


def position_index(points: Sequence[int] | Mapping[int, int]) -> int:
    """The database index of a position (0 = all borne off)."""
    return database()[0][as_points(points)]


def bearoff_distribution(points: Sequence[int] | Mapping[int, int]) -> np.ndarray:
    """P(all checkers borne off in exactly n rolls), n = 0..N-1, under mean-minimising play: float64 [N]."""
    index, dist, _ = database()
    return dist[index[as_points(points)]].copy()


def expected_rolls(points: Sequence[int] | Mapping[int, int]) -> float:
    """The least expected number of rolls to bear off every checker of `points`."""
    index, _, mean = database()
    return float(mean[index[as_points(points)]])


def in_database(board: Sequence[int]) -> bool:
    """Whether a side's 26 counts (own frame: 0 off, 1-24 points, 25 bar) are a database position: all home or off."""
    return not any(board[7:26])


@functools.cache
def _survival(max_checkers: int = MAX_CHECKERS) -> np.ndarray:
    """P(more than n rolls needed) per position: [positions, N]."""
    _, dist, _ = database(max_checkers)
    return 1.0 - np.cumsum(dist, axis=1)


def race_win_probability(on_roll: Sequence[int], other: Sequence[int], max_checkers: int = MAX_CHECKERS) -> float:
    """P(the side on roll bears off first), both sides in the database (boards of 26 counts, own frames).

    The side on roll needing n rolls wins when the other side needs n or more: the sum over n of
    P_on(n) · P(other needs > n − 1), both playing to minimise their expected rolls (the one-sided
    approximation, as gnubg's one-sided database makes it).
    """
    index, dist, _ = database(max_checkers)
    survive = _survival(max_checkers)
    a, b = index[tuple(on_roll[1:7])], index[tuple(other[1:7])]
    other_at_least = np.concatenate([[1.0], survive[b, :-1]])  # P(other needs >= n), n = 0..N-1
    return float(dist[a] @ other_at_least)


__all__ = [
    "BearoffError",
    "bearoff_distribution",
    "build",
    "building",
    "cache_dir",
    "cache_path",
    "count_positions",
    "database",
    "expected_rolls",
    "home_afterstates",
    "home_plays",
    "one_die",
    "in_database",
    "load",
    "position_index",
    "positions",
    "race_win_probability",
    "save",
]
