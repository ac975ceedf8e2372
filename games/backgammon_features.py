"""Hand-made backgammon features (`games.make("backgammon", features="hand")`): 19 units after Tesauro's.

Computed in one numpy pass over a batch of boards seen by one player ("own"), the same nine for
each side (own first, then the opponent's, each from its owner's frame), then one shared unit:

    pips      pip count / 167 (the start's count is 167)
    back      checkers on the bar or in the other side's home board (own points 19-24) / 15
    home      checkers on own points 1-6 / 15
    board     made points (two or more checkers) on own points 1-6 / 6
    prime     the longest run of consecutive made points on own points 1-24 / 6
    anchors   made points on own points 19-24 / 2
    blots     single checkers on own points 1-24 / 5
    shots     the fraction of the 36 rolls with which the other side can hit at least one of this
              side's blots on its next roll (direct and combination shots, intermediate landing
              points blocked by two or more of this side's checkers; with checkers on the bar
              only the entering checker's shots count: an approximation)
    blockade  the other side's made points among the six points in front of this side's rearmost
              checker / 6 (how hard the back checkers are to free)
    contact   1 while the two armies can still meet (some checker has an opposing one ahead of
              it), 0 in a pure race

Board layout: `boards[n, side]` is a side's 26 counts in its own frame (index 0 = borne off,
1-24 = its points, 25 = the bar), side 0 the viewing player.
"""

from __future__ import annotations

import numpy as np

SIDE_NAMES = ("pips", "back", "home", "board", "prime", "anchors", "blots", "shots", "blockade")
FEATURE_NAMES = tuple(f"own_{n}" for n in SIDE_NAMES) + tuple(f"opp_{n}" for n in SIDE_NAMES) + ("contact",)
NUM_FEATURES = len(FEATURE_NAMES)  # 19

# The 21 rolls (a >= b), their weights out of 36, and every path a checker can take with them:
# a non-double moves a, b, a then b, or b then a; a double moves a, 2a, 3a or 4a.
_ROLLS = [(a, b) for a in range(1, 7) for b in range(1, a + 1)]
ROLL_WEIGHTS = np.array([1.0 if a == b else 2.0 for a, b in _ROLLS], dtype=np.float32)  # [21], sums to 36


def _path_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(total distance [P], landing-point shifts [P, 3], absent-landing masks [P, 3], roll membership [P, 21]).

    Bit i of a mask is point i (the blot owner's frame; bit 0 the other side's bar). A path of total T
    hits from source k when bit k of the attackers and bit k + T of the blots are set and every
    intermediate landing k + m is open: with everything shifted to the target, `(open << (T - m))`.
    """
    paths: dict[tuple[int, ...], list[int]] = {}  # landing points of a path -> the rolls that have it
    for r, (a, b) in enumerate(_ROLLS):
        for steps in [[a] * k for k in range(1, 5)] if a == b else [[a], [b], [a, b], [b, a]]:
            landings = tuple(np.cumsum(steps).tolist())
            if landings[-1] <= 24:
                paths.setdefault(landings, []).append(r)
    totals, shifts, absent = [], [], []
    member = np.zeros((len(paths), len(_ROLLS)), dtype=np.float32)
    for p, (landings, rolls) in enumerate(paths.items()):
        total, mids = landings[-1], landings[:-1]
        totals.append(total)
        shifts.append([total - m for m in mids] + [0] * (3 - len(mids)))
        absent.append([0] * len(mids) + [ALL_BITS] * (3 - len(mids)))
        member[p, rolls] = 1.0
    as_u64 = lambda x: np.array(x, dtype=np.uint64)  # noqa: E731
    return as_u64(totals), as_u64(shifts), as_u64(absent), member


ALL_BITS = (1 << 64) - 1
_TOTALS, _SHIFTS, _ABSENT, _MEMBER = _path_tables()
_POINT_BITS = np.uint64(1) << np.arange(26, dtype=np.uint64)  # [26]


def _bits(mask: np.ndarray) -> np.ndarray:
    """Bool [N, L] (L <= 26) -> uint64 [N] with bit i set where mask[:, i]."""
    return (mask * _POINT_BITS[: mask.shape[1]]).sum(axis=1, dtype=np.uint64)


def shots(me: np.ndarray, them: np.ndarray) -> np.ndarray:
    """The fraction of 36 rolls on which `them` can hit a blot of `me`: [N] (boards [N, 26], own frames)."""
    # `them` seen in me's frame: their point j is my point 25 - j, their bar is my point 0
    att = them[:, ::-1] > 0  # [N, 26]: index k = my point k; index 25 (their borne-off checkers) cleared below
    att[:, 25] = False
    att[att[:, 0], 1:] = False  # with a checker on the bar only the entering checker's shots count
    blot = me == 1
    blot[:, [0, 25]] = False
    is_open = me < 2
    is_open[:, [0, 25]] = True
    attackers, blots, is_open = (_bits(x)[:, None] for x in (att, blot, is_open))  # [N, 1] each
    hit = (attackers << _TOTALS) & blots  # [N, P]: bits at the targets
    for j in range(3):
        hit &= (is_open << _SHIFTS[:, j]) | _ABSENT[:, j]
    rolls = ((hit != 0).astype(np.float32) @ _MEMBER) > 0  # [N, 21]
    return rolls.astype(np.float32) @ ROLL_WEIGHTS / 36.0


def _longest_run(made: np.ndarray) -> np.ndarray:
    """The longest run of consecutive True along the last axis (at most 26): [N, L] bool -> [N] int."""
    x = _bits(made)
    length = np.zeros(len(made), dtype=np.int64)
    while x.any():  # each pass shortens every run by one
        length += x != 0
        x &= x >> np.uint64(1)
    return length


def rearmost(board: np.ndarray) -> np.ndarray:
    """The point of each board's rearmost checker in its own frame (bar = 25, 0 when all are off): [N]."""
    occupied = board[:, 1:26] > 0  # [N, 25]: points 1..24 and the bar
    rear = 25 - np.argmax(occupied[:, ::-1], axis=1)
    return np.where(occupied.any(axis=1), rear, 0)


_PIPS = np.arange(26, dtype=np.float32)  # a checker on point i (bar 25) is i pips from home; off: 0
_BACK = np.isin(np.arange(26), list(range(19, 26))).astype(np.float32)
_HOME = np.isin(np.arange(26), list(range(1, 7))).astype(np.float32)


def _sides(me: np.ndarray, them: np.ndarray) -> np.ndarray:
    """The nine per-side units of `me` against `them`: [N, 9] (boards [N, 26] uint8, own frames)."""
    n = len(me)
    out = np.zeros((n, len(SIDE_NAMES)), dtype=np.float32)
    counts = me.astype(np.float32)  # [N, 26]
    made = me[:, 1:25] >= 2  # [N, 24]
    out[:, 0] = counts @ _PIPS / 167.0
    out[:, 1] = counts @ _BACK / 15.0
    out[:, 2] = counts @ _HOME / 15.0
    out[:, 3] = made[:, 0:6].sum(axis=1) / 6.0
    out[:, 4] = _longest_run(made) / 6.0  # points 1..24 only
    out[:, 5] = made[:, 18:24].sum(axis=1) / 2.0
    out[:, 6] = (me[:, 1:25] == 1).sum(axis=1) / 5.0
    out[:, 7] = shots(me, them)
    # blockade: their made points on my points r-6 .. r-1 in front of my rearmost checker r (bar = 25)
    their_made = np.zeros((n, 26), dtype=bool)  # in my frame, index 1..24
    their_made[:, 1:25] = them[:, 24:0:-1] >= 2
    idx = np.clip(rearmost(me)[:, None] - np.arange(1, 7)[None, :], 0, 25)  # [N, 6]
    out[:, 8] = np.take_along_axis(their_made, idx, axis=1).sum(axis=1) / 6.0  # index 0 is never made
    return out


def contact(own: np.ndarray, opp: np.ndarray) -> np.ndarray:
    """1.0 where some checker still has an opposing checker ahead of it, 0.0 in a pure race: [N]."""
    # my rearmost at my point r, theirs at their point s = my point 25 - s: contact while r > 25 - s
    return (rearmost(own) + rearmost(opp) > 25).astype(np.float32)


def hand_features(boards: np.ndarray) -> np.ndarray:
    """The 19 hand features of boards [N, 2, 26] (side 0 the viewer): float32 [N, 19]."""
    n = len(boards)
    own, opp = boards[:, 0, :], boards[:, 1, :]
    both = _sides(np.concatenate([own, opp]), np.concatenate([opp, own]))  # [2N, 9]: own sides, then opp sides
    return np.concatenate([both[:n], both[n:], contact(own, opp)[:, None]], axis=1)
