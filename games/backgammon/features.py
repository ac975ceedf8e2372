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

from collections.abc import Sequence

import numpy as np

SIDE_NAMES = ("pips", "back", "home", "board", "prime", "anchors", "blots", "shots", "blockade")
FEATURE_NAMES = tuple(f"own_{n}" for n in SIDE_NAMES) + tuple(f"opp_{n}" for n in SIDE_NAMES) + ("contact",)
NUM_FEATURES = len(FEATURE_NAMES)  # 19

# The 21 rolls (a >= b), their weights out of 36, and every path a checker can take with them:
# a non-double moves a, b, a then b, or b then a; a double moves a, 2a, 3a or 4a.
_ROLLS = [(a, b) for a in range(1, 7) for b in range(1, a + 1)]
ROLL_WEIGHTS = np.array([1.0 if a == b else 2.0 for a, b in _ROLLS], dtype=np.float32)  # [21], sums to 36


def _path_tables() -> tuple[np.ndarray, np.ndarray, tuple[int, int, int], np.ndarray]:
    """(total distance [P], landing-point shifts [P, 3], paths with 1+ / 2+ / 3+ intermediate landings, roll membership [P, 21]).

    Bit i of a mask is point i (the blot owner's frame; bit 0 the other side's bar). A path of total T
    hits from source k when bit k of the attackers and bit k + T of the blots are set and every
    intermediate landing k + m is open: with everything shifted to the target, `(open << (T - m))`.
    Paths come with the most intermediate landings first, so the j-th landing's check covers a prefix.
    """
    paths: dict[tuple[int, ...], list[int]] = {}  # landing points of a path -> the rolls that have it
    for r, (a, b) in enumerate(_ROLLS):
        for steps in [[a] * k for k in range(1, 5)] if a == b else [[a], [b], [a, b], [b, a]]:
            landings = tuple(np.cumsum(steps).tolist())
            if landings[-1] <= 24:
                paths.setdefault(landings, []).append(r)
    ordered = sorted(paths.items(), key=lambda item: -len(item[0]))  # stable: most landings first
    totals, shifts = [], []
    member = np.zeros((len(ordered), len(_ROLLS)), dtype=np.float32)
    for p, (landings, rolls) in enumerate(ordered):
        total, mids = landings[-1], landings[:-1]
        totals.append(total)
        shifts.append([total - m for m in mids] + [0] * (3 - len(mids)))
        member[p, rolls] = 1.0
    with_mids = tuple(sum(len(landings) > j + 1 for landings, _ in ordered) for j in range(3))
    return np.array(totals, dtype=np.uint64), np.array(shifts, dtype=np.uint64), with_mids, member


_TOTALS, _SHIFTS, _WITH_MIDS, _MEMBER = _path_tables()
_POINT_BITS = np.uint64(1) << np.arange(26, dtype=np.uint64)  # [26]


def _bits(mask: np.ndarray) -> np.ndarray:
    """Bool [..., L] (L <= 26) -> uint64 [...] with bit i set where mask[..., i]."""
    packed = np.packbits(mask, axis=-1, bitorder="little")  # [..., ceil(L / 8)] uint8
    wide = np.zeros((*mask.shape[:-1], 4), dtype=np.uint8)
    wide[..., : packed.shape[-1]] = packed
    return wide.view("<u4")[..., 0].astype(np.uint64)


def _mask(points: range) -> np.uint64:
    return np.uint64(sum(1 << i for i in points))


_POINTS, _HOME_BOARD, _OTHER_HOME = _mask(range(1, 25)), _mask(range(1, 7)), _mask(range(19, 25))
_SOURCES, _OCCUPIED = _mask(range(0, 25)), _mask(range(1, 26))  # attackers: my points 0 (their bar)-24
_ONE = np.uint64(1)


def _hits(attackers: np.ndarray, blots: np.ndarray, is_open: np.ndarray) -> np.ndarray:
    """The fraction of 36 rolls with a hitting path, from bit masks [N] in the blot owner's frame."""
    out = np.zeros(len(blots), dtype=np.float32)
    rows = np.flatnonzero(blots)  # no blot, no shot: only these rows need the paths
    attackers, blots, is_open = attackers[rows], blots[rows], is_open[rows]
    hit = (attackers[:, None] << _TOTALS) & blots[:, None]  # [K, P]: bits at the targets
    for j, m in enumerate(_WITH_MIDS):  # the j-th intermediate landing open, on the paths that have one
        hit[:, :m] &= is_open[:, None] << _SHIFTS[:m, j]
    rolls = ((hit != 0).astype(np.float32) @ _MEMBER) > 0  # [K, 21]
    out[rows] = rolls.astype(np.float32) @ ROLL_WEIGHTS / 36.0
    return out


def _masks(me: np.ndarray, them: np.ndarray) -> tuple[np.ndarray, ...]:
    """Bit masks [N] of `me` against `them`, all in me's frame: (made, blot, attackers, their made points, occupied).

    Their point j is my point 25 - j and their bar my point 0 (so `them[:, ::-1]` is in my frame); with a
    checker of theirs on the bar only the entering checker attacks. Occupied covers my points 1-24 and the bar.
    """
    rev = them[:, ::-1]
    made, blot, att, their_made, occupied = _bits(np.stack([me >= 2, me == 1, rev > 0, rev >= 2, me > 0]))
    attackers = np.where(them[:, 25] > 0, _ONE, att & _SOURCES)
    return made & _POINTS, blot & _POINTS, attackers, their_made & _POINTS, occupied & _OCCUPIED


def shots(me: np.ndarray, them: np.ndarray) -> np.ndarray:
    """The fraction of 36 rolls on which `them` can hit a blot of `me`: [N] (boards [N, 26], own frames)."""
    made, blot, attackers, _, _ = _masks(me, them)
    return _hits(attackers, blot, ~made)


def _longest_run(bits: np.ndarray) -> np.ndarray:
    """The longest run of consecutive set bits: uint64 [N] -> int [N]."""
    x = bits.copy()
    length = np.zeros(len(bits), dtype=np.int64)
    while x.any():  # each pass shortens every run by one
        length += x != 0
        x &= x >> _ONE
    return length


def _highest_bit(bits: np.ndarray) -> np.ndarray:
    """The index of the highest set bit, 0 for 0: uint64 [N] -> int [N] (exact below 2**53)."""
    return np.floor(np.log2(np.maximum(bits, _ONE).astype(np.float64))).astype(np.int64)


def rearmost(board: np.ndarray) -> np.ndarray:
    """The point of each board's rearmost checker in its own frame (bar = 25, 0 when all are off): [N]."""
    return _highest_bit(_bits(board[:, 1:26] > 0) << _ONE)


_COUNTS = np.zeros((26, 3), dtype=np.float32)  # counts [N, 26] @ _COUNTS -> pips/167, back/15, home/15
_COUNTS[:, 0] = np.arange(26) / 167.0  # a checker on point i (bar 25) is i pips from home; off: 0
_COUNTS[19:26, 1] = 1 / 15.0
_COUNTS[1:7, 2] = 1 / 15.0


def _sides(me: np.ndarray, them: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the nine per-side units [N, 9], the rearmost checker's point [N]) of `me` against `them` (boards [N, 26])."""
    n = len(me)
    out = np.empty((n, len(SIDE_NAMES)), dtype=np.float32)
    out[:, 0:3] = me.astype(np.float32) @ _COUNTS
    made, blot, attackers, their_made, occupied = _masks(me, them)
    out[:, 3] = np.bitwise_count(made & _HOME_BOARD) / 6.0
    out[:, 4] = _longest_run(made) / 6.0
    out[:, 5] = np.bitwise_count(made & _OTHER_HOME) / 2.0
    out[:, 6] = np.bitwise_count(blot) / 5.0
    out[:, 7] = _hits(attackers, blot, ~made)
    # blockade: their made points on my points r-6 .. r-1 in front of my rearmost checker r (bar = 25)
    rear = _highest_bit(occupied)
    rear_bits = rear.astype(np.uint64)
    low = np.maximum(rear - 6, 0).astype(np.uint64)
    window = ((_ONE << rear_bits) - _ONE) & ~((_ONE << low) - _ONE)
    out[:, 8] = np.bitwise_count(their_made & window) / 6.0
    return out, rear


def contact(own: np.ndarray, opp: np.ndarray) -> np.ndarray:
    """1.0 where some checker still has an opposing checker ahead of it, 0.0 in a pure race: [N]."""
    return _contact(rearmost(own), rearmost(opp))


def _contact(rear_own: np.ndarray, rear_opp: np.ndarray) -> np.ndarray:
    # my rearmost at my point r, theirs at their point s = my point 25 - s: contact while r > 25 - s
    return (rear_own + rear_opp > 25).astype(np.float32)


def _hand(boards: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(the 19 hand features [N, 19], both sides stacked as me [2N, 26] and them [2N, 26], their rearmost points [2N])."""
    n = len(boards)
    own, opp = boards[:, 0, :], boards[:, 1, :]
    me, them = np.concatenate([own, opp]), np.concatenate([opp, own])  # own sides, then opp
    both, rear = _sides(me, them)  # [2N, 9]
    return np.concatenate([both[:n], both[n:], _contact(rear[:n], rear[n:])[:, None]], axis=1), me, them, rear


def hand_features(boards: np.ndarray) -> np.ndarray:
    """The 19 hand features of boards [N, 2, 26] (side 0 the viewer): float32 [N, 19]."""
    return _hand(boards)[0]


# --- The extended set (`features="extended"`): the 19 above, then 11 more per side after GNU Backgammon's
# contact inputs (Berliner's escapes and containment), each side from its owner's frame, own side first:
#
#     escapes      the fraction of 36 rolls whose two dice this side's rearmost checker can play in full
#                  past the other side's points (the landing point open, and not both single-die points
#                  blocked; doubles count their first two steps): gnubg's "escapes" of a point
#     contained    1 - the fewest escapes from any of this side's points 16-24 (how well the other side
#                  contains a checker there), and its square
#     acontained   the same over points 16 to this side's rearmost checker only (0 when it is below 16), and
#                  its square
#     mobility     sum over this side's checkers on points 7-24 and the bar of (point - 6) x escapes / 3,600
#     enter        checkers on the bar x the other side's made home points / 12
#     break        the pips this side must move to get every checker past the other side's rearmost / 152
#     back_anchor  (this side's highest made point - 1) / 24, 0 when it has none
#     fwd_anchor   (25 - this side's lowest made point among 19-24) / 6, 0 when it has none there
#     moment2      the mean squared distance (in points) of the checkers behind the mean point, / 400

EXTENDED_SIDE_NAMES = (
    "escapes", "contained", "contained2", "acontained", "acontained2", "mobility", "enter", "break",
    "back_anchor", "fwd_anchor", "moment2",
)  # fmt: skip
EXTENDED_NAMES = (
    FEATURE_NAMES + tuple(f"own_{n}" for n in EXTENDED_SIDE_NAMES) + tuple(f"opp_{n}" for n in EXTENDED_SIDE_NAMES)
)
NUM_EXTENDED = len(EXTENDED_NAMES)  # 41


def _escape_table() -> np.ndarray:
    """Escapes (of 36) by 12-bit mask of blocked points ahead (bit k - 1: the point k pips ahead): int [4096]."""
    table = np.zeros(1 << 12, dtype=np.int64)
    for mask in range(1 << 12):
        blocked = [False] + [bool(mask >> (k - 1) & 1) for k in range(1, 13)]  # [13]: index k, k pips ahead
        table[mask] = sum(
            (1 if a == b else 2)
            for a in range(1, 7)
            for b in range(1, a + 1)
            if not blocked[a + b] and not (blocked[a] and blocked[b])
        )
    return table


ESCAPES = _escape_table()
_AHEAD_SHIFT = np.uint64(26) - np.arange(1, 26, dtype=np.uint64)  # [25]: point p's 12 points ahead start at 26 - p
_TWELVE = np.uint64(0xFFF)


def escapes(me: np.ndarray, them: np.ndarray) -> np.ndarray:
    """Escapes (of 36) of a checker of `me` on each of its points 1-24 and the bar: int [N, 25] (column p - 1).

    The points ahead of my point p are their points 26 - p, 27 - p, ... (their frame), so the mask of their
    made points in their own frame, shifted down by 26 - p, has bit k - 1 for the point k pips ahead.
    """
    their_made = _bits(them[:, :25] >= 2) & _POINTS  # [N], bits 1-24 in their frame
    return ESCAPES[((their_made[:, None] >> _AHEAD_SHIFT) & _TWELVE).astype(np.int64)]


_POINT_NUMBERS = np.arange(26, dtype=np.float32)  # [26]: index i is point i (bar 25)


def _extended_sides(me: np.ndarray, them: np.ndarray, rear: np.ndarray, their_rear: np.ndarray) -> np.ndarray:
    """The 11 extended units [N, 11] of `me` against `them` (boards [N, 26]; rearmost points [N] of each)."""
    n = len(me)
    out = np.zeros((n, len(EXTENDED_SIDE_NAMES)), dtype=np.float32)
    esc = escapes(me, them).astype(np.float32)  # [N, 25]
    rows = np.arange(n)
    out[:, 0] = np.where(rear > 0, esc[rows, np.maximum(rear, 1) - 1], 0.0) / 36.0
    out[:, 1] = (36.0 - esc[:, 15:24].min(axis=1)) / 36.0
    out[:, 2] = out[:, 1] ** 2
    reach = np.where(np.arange(16, 26)[None, :] <= rear[:, None], esc[:, 15:25], 36.0)  # [N, 10]: points 16-25
    out[:, 3] = (36.0 - reach.min(axis=1)) / 36.0
    out[:, 4] = out[:, 3] ** 2
    counts = me.astype(np.float32)
    out[:, 5] = (counts[:, 7:26] * (_POINT_NUMBERS[7:26] - 6.0) * esc[:, 6:25]).sum(axis=1) / 3600.0
    out[:, 6] = counts[:, 25] * (them[:, 1:7] >= 2).sum(axis=1) / 12.0
    # their rearmost on their point s is my point 25 - s: my checkers above it have (point - (25 - s)) pips to go
    past = np.maximum(_POINT_NUMBERS[None, :] - (25.0 - their_rear[:, None]), 0.0)  # [N, 26]
    past[:, 0] = 0.0
    out[:, 7] = (counts * past).sum(axis=1) / 152.0
    made = me[:, 1:25] >= 2  # [N, 24]: points 1-24
    highest = np.where(made.any(axis=1), 24 - np.argmax(made[:, ::-1], axis=1), 1)
    out[:, 8] = (highest - 1) / 24.0
    home_made = made[:, 18:24]  # points 19-24
    lowest = 19 + np.argmax(home_made, axis=1)
    out[:, 9] = np.where(home_made.any(axis=1), (25 - lowest) / 6.0, 0.0)
    # gnubg's moment: checkers on points (0-based) above the floor of the mean, mean squared distance from it
    index = _POINT_NUMBERS[1:26] - 1.0  # [25]: 0-based point indices, the bar 24
    on_board = counts[:, 1:26]
    mean = np.floor((on_board * index).sum(axis=1) / 15.0)
    behind = index[None, :] > mean[:, None]
    weight = np.where(behind, on_board, 0.0)
    total = weight.sum(axis=1)
    spread = (weight * (index[None, :] - mean[:, None]) ** 2).sum(axis=1)
    out[:, 10] = np.floor(np.divide(spread, total, out=np.zeros(n, dtype=np.float32), where=total > 0)) / 400.0
    return out


def extended_features(boards: np.ndarray) -> np.ndarray:
    """The 41 extended features of boards [N, 2, 26] (side 0 the viewer): the 19 hand ones, then 11 per side."""
    n = len(boards)
    hand, me, them, rear = _hand(boards)
    ext = _extended_sides(me, them, rear, np.concatenate([rear[n:], rear[:n]]))  # [2N, 11]
    return np.concatenate([hand, ext[:n], ext[n:]], axis=1)


POSITION_KINDS = ("contact", "backgame", "race")


def in_contact(boards: tuple[Sequence[int], Sequence[int]]) -> bool:
    """Whether the two armies can still meet: the sides' rearmost checkers have not passed each other."""
    a, b = boards
    rear_a = next((i for i in range(25, 0, -1) if a[i]), 0)
    rear_b = next((i for i in range(25, 0, -1) if b[i]), 0)
    return rear_a + rear_b > 25


def position_kind(boards: tuple[Sequence[int], Sequence[int]]) -> str:
    """race (no contact), backgame (contact, and a side holds two or more points in the other's home board), or contact.

    `boards` are both sides' 26 counts in their own frames (a state's `boards`); the other side's home
    board is a side's own points 19-24. For telling apart where an evaluator goes wrong (benchmarks).
    """
    if not in_contact(boards):
        return "race"
    if any(sum(side[p] >= 2 for p in range(19, 25)) >= 2 for side in boards):
        return "backgame"
    return "contact"
