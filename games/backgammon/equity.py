"""Cube decisions from cubeless probabilities: Janowski's money formulas and match equity tables.

Pure arithmetic: every function takes the five cubeless probabilities of the player *on roll*
(`Probabilities`: win, win a gammon or more, win a backgammon, lose a gammon or more, lose a
backgammon, gnubg's output convention) and the cube, and returns equities or decisions; the one
exception is the two-sided bear-off (both sides home with at most 6 checkers), where `analyse`
reads exact values from games/backgammon/bearoff2.py as gnubg reads its gnubg_ts0.bd: exact cubeful
money equities in money play (`exact_money_cube`), and in a match the exact P(win) with the cube
efficiency the exact money values imply, capped at 0.6 (`exact_match_cube`, gnubg's CLASS_BEAROFF2).

Money play (Rick Janowski, "Take-Points in Money Games", 1993; the formulas gnubg implements,
eval.c `getMoneyPoints`/`Cl2CfMoney`): with W, L the average cubeless value of the games the
player wins and loses, the dead-cube equity is p(W+L) − L; the fully live cube gives the
piecewise-linear equity through the live take point (L−½)/(W+L+½) and cash point
(L+1)/(W+L+½); the cubeful equity is x·live + (1−x)·dead, x the cube efficiency. Published
efficiencies (gnubg 1.07, eval.c `EvalEfficiency`): 0.68 in contact and crashed positions; in a
race 0.55 + 0.00125·(pips of the player on roll), kept inside [0.6, 0.7] — a long race is *more*
efficient than the 0.6 of a short one, where the last rolls leave no time to redouble; 0.6 once
both sides are bearing off (every checker home: gnubg's one-sided bear-off class, rOSCubeX); a
last-roll position is x = 0 (a dead cube). With x = 0 and no gammons the take point is 25 %
and the double point 50 %, the textbook last-roll figures.

Match play: the match equity table (MET) gives the chance to win the match from each pair of
away scores; `MatchEquityTable.load()` reads the published Kazaross-XG2 table (Neil Kazaross
2011, XG rollouts to 9 points; gnubg's default, games/backgammon/data/met-kazaross-xg2.json, converted by
tools/cube_met_convert.py). Outcomes become match-winning chances (MWC) through the table;
the cubeful MWC uses the same Janowski interpolation, in MWC instead of points, between the dead
cube and a live cube whose take and cash points come, level by level from the highest useful
cube down, from the table (gnubg's `GetPoints` method); a centred cube whose first double would
end all doubling (2-away/2-away) is valued dead, as gnubg does. Dead cubes: nobody doubles when winning
the current cube already wins the match; the Crawford game has no cube; post-Crawford the
trailer doubles at once (an automatic double: the cube is worthless to the 1-away leader) unless
it is too good to double (the leader would drop, and playing on for the gammon is worth more than
the drop's point), and the leader's take or free drop comes from the table.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache, lru_cache
from importlib import resources

from games.backgammon import bearoff2

CONTACT_X = 0.68  # gnubg eval.c rContactX (and rCrashedX)
RACE_MIN_X, RACE_MAX_X = 0.6, 0.7  # gnubg eval.c rRaceMin, rRaceMax
RACE_BASE_X, RACE_PER_PIP_X = 0.55, 0.00125  # gnubg eval.c rRaceCoefficientX, rRaceFactorX
BEAROFF_X = 0.6  # gnubg eval.c rOSCubeX (one-sided bear-off) and rTSCubeX (two-sided, match play's ceiling)
MET_FILE = "data/met-kazaross-xg2.json"
TIE = 1e-9  # equities closer than this are equal (sums of many roll-weighted terms round differently)

NO_DOUBLE, DOUBLE_TAKE, DOUBLE_DROP, DOUBLE_BEAVER = "no double", "double, take", "double, drop", "double, beaver"


@dataclass(frozen=True)
class Probabilities:
    """Cubeless outcome probabilities for the player on roll (gammons include backgammons, as in gnubg)."""

    win: float
    win_gammon: float = 0.0
    win_backgammon: float = 0.0
    lose_gammon: float = 0.0
    lose_backgammon: float = 0.0

    def __post_init__(self) -> None:
        w, wg, wb, lg, lb = self.win, self.win_gammon, self.win_backgammon, self.lose_gammon, self.lose_backgammon
        eps = 1e-6
        if not (
            -eps <= wb <= wg + eps and wg <= w + eps and w <= 1 + eps and -eps <= lb <= lg + eps and lg <= 1 - w + eps
        ):
            raise ValueError(f"inconsistent probabilities: {self}")

    def flipped(self) -> Probabilities:
        """The same game from the opponent's side."""
        return Probabilities(
            1.0 - self.win, self.lose_gammon, self.lose_backgammon, self.win_gammon, self.win_backgammon
        )

    @property
    def W(self) -> float:  # noqa: N802 - Janowski's names
        """Average cubeless value of the games the player wins (1 when it wins none)."""
        return 1.0 + (self.win_gammon + self.win_backgammon) / self.win if self.win > 1e-9 else 1.0

    @property
    def L(self) -> float:  # noqa: N802 - Janowski's names
        """Average cubeless value of the games the player loses (1 when it loses none)."""
        lose = 1.0 - self.win
        return 1.0 + (self.lose_gammon + self.lose_backgammon) / lose if lose > 1e-9 else 1.0

    def equity(self) -> float:
        """Cubeless equity: E[points] at cube 1 with gammons counting."""
        return 2.0 * self.win - 1.0 + self.win_gammon - self.lose_gammon + self.win_backgammon - self.lose_backgammon

    def gammon_rates(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((player's gammon-only, backgammon) share of its wins, (the same for the opponent's wins))."""
        lose = 1.0 - self.win
        mine = (
            ((self.win_gammon - self.win_backgammon) / self.win, self.win_backgammon / self.win)
            if self.win > 1e-9
            else (0.0, 0.0)
        )
        theirs = (
            ((self.lose_gammon - self.lose_backgammon) / lose, self.lose_backgammon / lose)
            if lose > 1e-9
            else (0.0, 0.0)
        )
        return mine, theirs


def cube_efficiency(race: bool, pips: int = 0) -> float:
    """gnubg's cube efficiency x: 0.68 in contact, the race value from the pips of the player on roll."""
    return race_efficiency(pips) if race else CONTACT_X


def race_efficiency(pips: int) -> float:
    """gnubg's cube efficiency of a race, from the pip count of the player on roll."""
    return min(RACE_MAX_X, max(RACE_MIN_X, RACE_BASE_X + RACE_PER_PIP_X * pips))


def _interpolate(knots: list[tuple[float, float]], p: float) -> float:
    """The piecewise-linear function through `knots` ((p, value), from p = 0 to p = 1) at p."""
    knots = sorted(knots)
    for (p0, v0), (p1, v1) in zip(knots, knots[1:], strict=False):
        if p <= p1:
            return v0 if p1 <= p0 else v0 + (v1 - v0) * (max(p, p0) - p0) / (p1 - p0)
    return knots[-1][1]


# -- money play ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MoneyPoints:
    """Janowski's points (win probability of the player on roll) at cube efficiency x."""

    take: float  # the least the player needs to take a double
    beaver: float  # above this, a take is also a beaver
    double: float  # the initial double point (centred cube; Jacoby and beavers as given)
    redouble: float  # the redouble point (the player owns the cube)
    cash: float  # the opponent's take point, seen from here: above it, a double is dropped
    too_good: float  # above it, playing on for the gammon beats cashing


def money_points(probs: Probabilities, x: float, jacoby: bool = False, beavers: bool = False) -> MoneyPoints:
    """Take, beaver, double, redouble, cash and too-good points of money play (Janowski; gnubg's getMoneyPoints)."""
    w, l = probs.W, probs.L  # noqa: E741 - Janowski's names
    h = 0.5 * x
    dead_double = l / (w + l)
    if jacoby:
        dead_double = (l - 0.25) / (l + w - 0.5) if beavers else (l - 0.5) / (l + w - 1.0)

    def between(dead: float, live: float) -> float:
        return (1.0 - x) * dead + x * live

    return MoneyPoints(
        take=(l - 0.5) / (w + l + h),
        beaver=l / (w + l + h),
        double=between(dead_double, (l + 1.0) / (w + l + 0.5)),
        redouble=between(l / (w + l), (l + 1.0) / (w + l + 0.5)),
        cash=(l + 0.5 + h) / (w + l + h),
        too_good=(l + 1.0) / (w + l + h),
    )


def money_equity(probs: Probabilities, owner: str, x: float, jacoby: bool = False) -> float:
    """Janowski's cubeful equity per unit of cube for the player on roll; owner 'centre', 'me' or 'opponent'.

    Jacoby applies to the centred cube only: gammons count for nothing until someone doubles.
    """
    if owner not in ("centre", "me", "opponent"):
        raise ValueError(f"owner must be 'centre', 'me' or 'opponent', got {owner!r}")
    p, w, l = probs.win, probs.W, probs.L  # noqa: E741
    take = (l - 0.5) / (w + l + 0.5)  # live take point: below it the opponent cashes
    cash = (l + 1.0) / (w + l + 0.5)  # live cash point: above it the player cashes
    lose, win = -l, w
    if owner == "centre" and jacoby:
        lose, win = -1.0, 1.0
    knots = [(0.0, lose)]
    if owner in ("centre", "opponent"):
        knots.append((take, -1.0))
    if owner in ("centre", "me"):
        knots.append((cash, 1.0))
    knots.append((1.0, win))
    live = _interpolate(knots, p)
    dead = 2.0 * p - 1.0 if owner == "centre" and jacoby else p * (w + l) - l
    return x * live + (1.0 - x) * dead


@dataclass(frozen=True)
class CubeAnalysis:
    """A cube decision: the equities of no double, double/take, double/drop for the player on roll.

    `units` is "points" (money: per the cube value on the table, times that value) or "mwc"
    (match-winning chance). `take` is the equity of double/take after any beaver.
    """

    no_double: float
    take: float
    drop: float
    units: str
    beaver: bool = False  # the taker's right reply is a beaver
    may_double: bool = True  # False: the cube is dead for the player (doubling can gain nothing)
    auto_double: bool = False  # post-Crawford trailer: double at once unless too good to double

    @property
    def should_double(self) -> bool:
        """Whether doubling beats not doubling, against the opponent's best reply."""
        # The post-Crawford trailer loses nothing by doubling (the 1-away leader's cube is dead), so it
        # doubles even where Janowski prices its own cube higher than the take; but a double that the
        # leader drops is still wrong when playing on wins more (the gammon wins what the drop gives away).
        # Ties double, as gnubg's do (a sure single win is worth the drop's MWC, to rounding).
        if self.auto_double and not (self.too_good and self.no_double > self.drop + TIE):
            return self.may_double
        return self.may_double and min(self.take, self.drop) >= self.no_double

    @property
    def should_take(self) -> bool:
        """Whether the opponent should take a double (its equity after taking is at least a drop's)."""
        return self.take <= self.drop

    @property
    def too_good(self) -> bool:
        """Too good to double: not doubling beats the drop the double would get."""
        return self.no_double > self.drop and self.take > self.drop

    @property
    def decision(self) -> str:
        """gnubg's wording: 'no double, take', 'double, drop', 'too good to double, drop', ..."""
        reply = "beaver" if self.beaver else "take" if self.should_take else "drop"
        if not self.may_double:
            return f"no double (cube unavailable), {reply}"
        if self.should_double:
            return f"double, {reply}"
        return f"{'too good to double' if self.too_good else 'no double'}, {reply}"

    def as_dict(self) -> dict[str, float]:
        """{'no double': e, 'double, take': e, 'double, drop': e} (the shape `Evaluation.cube` carries)."""
        return {NO_DOUBLE: self.no_double, DOUBLE_TAKE: self.take, DOUBLE_DROP: self.drop}


def money_cube(
    probs: Probabilities, cube: int, owner: str, x: float, jacoby: bool = False, beavers: bool = False
) -> CubeAnalysis:
    """The money cube decision of the player on roll at cube value `cube` ('centre' or 'me' owning it), in points."""
    if owner == "opponent":
        raise ValueError("the player on roll cannot double a cube the opponent owns")
    no_double = cube * money_equity(probs, owner, x, jacoby)
    take = 2 * cube * money_equity(probs, "opponent", x)
    beaver = beavers and take < 0.0  # the taker's equity after the take is positive: it beavers
    if beaver:
        take *= 2.0
    return CubeAnalysis(no_double, take, float(cube), "points", beaver=beaver)


# -- match play ------------------------------------------------------------------------------------


class MatchEquityTable:
    """A match equity table: `mwc(away, opp_away, post_crawford)` for the player `away` points from winning."""

    def __init__(self, pre: list[list[float]], post: list[float], name: str = "", source: str = ""):
        self.pre, self.post, self.name, self.source = pre, post, name, source
        self.length = len(pre)

    @classmethod
    @cache
    def load(cls, path: str = MET_FILE) -> MatchEquityTable:
        """The shipped table (Kazaross-XG2), from package data."""
        data = json.loads(resources.files("games.backgammon").joinpath(path).read_text())
        return cls(data["pre"], data["post"], data["name"], data["source"])

    def mwc(self, away: int, opp_away: int, post_crawford: bool = False) -> float:
        """The chance that the player `away` points short wins the match (`post_crawford`: the Crawford game is over)."""
        if away <= 0:
            return 1.0
        if opp_away <= 0:
            return 0.0
        if max(away, opp_away) > self.length:
            raise ValueError(f"the table covers matches to {self.length} away, not {max(away, opp_away)}")
        if post_crawford and opp_away == 1:
            return self.post[away - 1]
        if post_crawford and away == 1:
            return 1.0 - self.post[opp_away - 1]
        return self.pre[away - 1][opp_away - 1]


@dataclass(frozen=True)
class MatchScore:
    """The score seen by the player on roll: points still needed by it and its opponent, and the Crawford state."""

    away: int
    opp_away: int
    crawford: bool = False  # this game is the Crawford game (no cube)
    post_crawford: bool = False  # the Crawford game has been played (someone is 1-away)

    def flipped(self) -> MatchScore:
        """The same score from the opponent's side."""
        return MatchScore(self.opp_away, self.away, self.crawford, self.post_crawford)

    @property
    def next_post_crawford(self) -> bool:
        """Whether the games after this one are post-Crawford (this one is Crawford or later)."""
        return self.crawford or self.post_crawford


@lru_cache(maxsize=1 << 12)  # a pure table lookup, asked ~50 times per leaf by cubeful checker play's search
def _outcome_mwc(met: MatchEquityTable, score: MatchScore, points: int) -> float:
    """The player's MWC after this game ends with `points` to the player (< 0: to the opponent)."""
    post = score.next_post_crawford
    if points > 0:
        return met.mwc(score.away - points, score.opp_away, post)
    return met.mwc(score.away, score.opp_away + points, post)


def _mwc_win_lose(
    met: MatchEquityTable, score: MatchScore, rates: tuple[tuple[float, float], tuple[float, float]], cube: int
) -> tuple[float, float]:
    """(MWC when the player wins at `cube`, when it loses), weighted by the gammon rates."""
    (g, b), (og, ob) = rates
    win = (1 - g - b) * _outcome_mwc(met, score, cube) + g * _outcome_mwc(met, score, 2 * cube)
    win += b * _outcome_mwc(met, score, 3 * cube)
    lose = (1 - og - ob) * _outcome_mwc(met, score, -cube) + og * _outcome_mwc(met, score, -2 * cube)
    lose += ob * _outcome_mwc(met, score, -3 * cube)
    return win, lose


def can_double(score: MatchScore, cube: int) -> bool:
    """Whether a double has any value for the player: not in the Crawford game, and winning `cube` does not already win."""
    return not score.crawford and score.away > cube


@lru_cache(maxsize=1 << 14)  # keyed by gammon rates too: bounded, as every position has its own
def _cash_point(
    met: MatchEquityTable, score: MatchScore, rates: tuple[tuple[float, float], tuple[float, float]], cube: int
) -> float:
    """The player's live cash point owning `cube` (its doubles are dropped above it); 1 when it cannot double."""
    if not can_double(score, cube):
        return 1.0
    return 1.0 - _take_point(met, score.flipped(), (rates[1], rates[0]), cube)


@lru_cache(maxsize=1 << 14)
def _take_point(
    met: MatchEquityTable, score: MatchScore, rates: tuple[tuple[float, float], tuple[float, float]], cube: int
) -> float:
    """The player's live take point when the opponent doubles `cube` to 2·cube (gnubg's GetPoints recursion)."""
    drop = _outcome_mwc(met, score, -cube)
    win, lose = _mwc_win_lose(met, score, rates, 2 * cube)
    if can_double(score, 2 * cube):  # the taker owns 2·cube and redoubles at its cash point
        cash_point = _cash_point(met, score, rates, 2 * cube)
        cash = _outcome_mwc(met, score, 2 * cube)
        top = cash_point * (drop - lose) / (cash - lose) if cash > lose else 0.0
    else:
        top = (drop - lose) / (win - lose) if win > lose else 0.0
    return min(1.0, max(0.0, top))


def match_mwc(probs: Probabilities, score: MatchScore, cube: int, owner: str, x: float, met: MatchEquityTable) -> float:
    """Cubeful match-winning chance of the player on roll (owner 'centre', 'me' or 'opponent'; Janowski in MWC)."""
    if owner not in ("centre", "me", "opponent"):
        raise ValueError(f"owner must be 'centre', 'me' or 'opponent', got {owner!r}")
    rates = tuple(tuple(round(r, 6) for r in side) for side in probs.gammon_rates())
    win, lose = _mwc_win_lose(met, score, rates, cube)  # type: ignore[arg-type]
    dead = probs.win * win + (1.0 - probs.win) * lose
    if score.crawford:
        return dead
    if owner == "centre" and not score.post_crawford and 2 * cube >= max(score.away, score.opp_away):
        return dead  # a double would be the last of the game for both sides (2-away/2-away): gnubg values it dead
    knots = [(0.0, lose)]
    if owner in ("centre", "opponent") and can_double(score.flipped(), cube):
        knots.append((_take_point(met, score, rates, cube), _outcome_mwc(met, score, -cube)))  # type: ignore[arg-type]
    if owner in ("centre", "me") and can_double(score, cube):
        knots.append((_cash_point(met, score, rates, cube), _outcome_mwc(met, score, cube)))  # type: ignore[arg-type]
    knots.append((1.0, win))
    live = _interpolate(knots, probs.win)
    return x * live + (1.0 - x) * dead


def dead_mwc(probs: Probabilities, score: MatchScore, cube: int, met: MatchEquityTable) -> float:
    """The player's MWC if the game is played out at `cube` with no more doubling (outcomes through the table)."""
    rates = probs.gammon_rates()
    win, lose = _mwc_win_lose(met, score, rates, cube)
    return probs.win * win + (1.0 - probs.win) * lose


def match_take_point(
    probs: Probabilities, score: MatchScore, cube: int, met: MatchEquityTable, live: bool = False
) -> float:
    """The least win probability with which the player takes the opponent's double of `cube` (dead cube unless `live`)."""
    rates = tuple(tuple(round(r, 6) for r in side) for side in probs.gammon_rates())
    if live:
        return _take_point(met, score, rates, cube)  # type: ignore[arg-type]
    drop = _outcome_mwc(met, score, -cube)
    win, lose = _mwc_win_lose(met, score, rates, 2 * cube)  # type: ignore[arg-type]
    return (drop - lose) / (win - lose) if win > lose else 0.0


@dataclass(frozen=True)
class MatchPoints:
    """The player's take points (dead and live cube) against a double of `cube`, and its own live cash point."""

    take_dead: float
    take_live: float
    cash: float  # above it the player's double is dropped (1: the player cannot usefully double)


def match_points(
    probs: Probabilities, score: MatchScore, cube: int, met: MatchEquityTable | None = None
) -> MatchPoints:
    """Take and cash points at a match score (gammon rates from `probs`): the match doubling window's ends."""
    met = met or MatchEquityTable.load()
    rates = tuple(tuple(round(r, 6) for r in side) for side in probs.gammon_rates())
    return MatchPoints(
        match_take_point(probs, score, cube, met),
        match_take_point(probs, score, cube, met, live=True),
        _cash_point(met, score, rates, cube),  # type: ignore[arg-type]
    )


def match_cube(
    probs: Probabilities,
    score: MatchScore,
    cube: int,
    owner: str,
    x: float,
    met: MatchEquityTable | None = None,
    x_take: float | None = None,
) -> CubeAnalysis:
    """The match cube decision of the player on roll, in MWC (dead-cube rules in the module docstring).

    `x_take`: the cube efficiency after a take, where it differs from `x` (the two-sided bear-off's).
    """
    met = met or MatchEquityTable.load()
    if owner == "opponent":
        raise ValueError("the player on roll cannot double a cube the opponent owns")
    no_double = match_mwc(probs, score, cube, owner, x, met)
    take = match_mwc(probs, score, 2 * cube, "opponent", x if x_take is None else x_take, met)
    drop = _outcome_mwc(met, score, cube)
    useful = can_double(score, cube)
    auto = useful and score.post_crawford and score.opp_away == 1
    return CubeAnalysis(no_double, take, drop, "mwc", may_double=useful, auto_double=auto)


def mwc_to_equity(mwc: float, score: MatchScore, cube: int, met: MatchEquityTable | None = None) -> float:
    """gnubg's normalised match equity: MWC mapped linearly so that winning `cube` is +1 and losing it −1."""
    met = met or MatchEquityTable.load()
    win, lose = _outcome_mwc(met, score, cube), _outcome_mwc(met, score, -cube)
    return 2.0 * (mwc - lose) / (win - lose) - 1.0 if not math.isclose(win, lose) else 0.0


def equity_to_mwc(equity: float, score: MatchScore, cube: int, met: MatchEquityTable | None = None) -> float:
    """The inverse of `mwc_to_equity`: a normalised equity (per cube value) as the match-winning chance, linearly
    between the chances after losing the cube's points (−1) and after winning them (+1)."""
    met = met or MatchEquityTable.load()
    win, lose = _outcome_mwc(met, score, cube), _outcome_mwc(met, score, -cube)
    return lose + (equity + 1.0) / 2.0 * (win - lose)


# -- exact two-sided bear-off cube values (games/backgammon/bearoff2.py: both sides home, <= 6 checkers) --


@dataclass(frozen=True)
class BearoffEquities:
    """Exact money equities per unit cube of the side on roll, before its cube decision and without doubling now."""

    cubeless: float
    centre: float
    owned: float
    opponent: float  # the opponent owns the cube

    def cubeful(self, owner: str) -> float:
        """The no-double equity with the cube 'centre', 'me' (owned) or 'opponent'."""
        return {"centre": self.centre, "me": self.owned, "opponent": self.opponent}[owner]

    @property
    def probabilities(self) -> Probabilities:
        """The exact cubeless probabilities: no gammons are left, so P(win) = (equity + 1) / 2."""
        return Probabilities(min(1.0, max(0.0, (self.cubeless + 1.0) / 2.0)))


def exact_money_cube(eq: BearoffEquities, cube: int, owner: str, beavers: bool = False) -> CubeAnalysis:
    """The money cube decision from exact cubeful equities (gnubg's CFMONEY for its two-sided database), in points."""
    if owner == "opponent":
        raise ValueError("the player on roll cannot double a cube the opponent owns")
    no_double = cube * eq.cubeful(owner)
    take = 2 * cube * eq.opponent
    beaver = beavers and take < 0.0  # the taker's equity after the take is positive: it beavers
    if beaver:
        take *= 2.0
    return CubeAnalysis(no_double, take, float(cube), "points", beaver=beaver)


def bearoff_efficiency(eq: BearoffEquities, owner: str) -> float:
    """gnubg's match cube efficiency in a two-sided bear-off: the x that makes Janowski give the exact money value.

    x = (exact cubeful − cubeless) / (fully live − cubeless) for the cube as `owner` holds it, kept in
    [0, 0.6] (eval.c, CLASS_BEAROFF2 in match play); 0.6 where the live cube adds nothing.
    """
    live = money_equity(eq.probabilities, owner, 1.0)
    if abs(live - eq.cubeless) <= 1e-4:
        return BEAROFF_X
    return min(BEAROFF_X, max(0.0, (eq.cubeful(owner) - eq.cubeless) / (live - eq.cubeless)))


def exact_match_cube(
    eq: BearoffEquities, score: MatchScore, cube: int, owner: str, met: MatchEquityTable | None = None
) -> CubeAnalysis:
    """The match cube decision in a two-sided bear-off: exact P(win), efficiencies from the exact money values."""
    probs = eq.probabilities
    x, x_take = bearoff_efficiency(eq, owner), bearoff_efficiency(eq, "opponent")
    return match_cube(probs, score, cube, owner, x, met, x_take=x_take)


def two_sided(own: tuple[int, ...], opp: tuple[int, ...]) -> bool:
    """Whether both sides (26 counts, own frames) are home with 1..6 checkers: the exact two-sided database's range."""
    return bearoff2.in_database(own, opp)


def bearoff_equities(own: tuple[int, ...], opp: tuple[int, ...]) -> BearoffEquities:
    """The exact two-sided values of `own` on roll against `opp` (built and cached on first use: seconds)."""
    return BearoffEquities(*bearoff2.board_equities(own, opp))


# -- positions and decisions (duck-typed on the engine's state facts; no engine import) -----------


def no_contact(own: tuple[int, ...], opp: tuple[int, ...]) -> bool:
    """A race: every checker of each side (bar included) has passed every opposing one; boards in own frames."""
    own_back = max((i for i in range(25, 0, -1) if own[i]), default=0)
    opp_back = max((i for i in range(25, 0, -1) if opp[i]), default=0)
    # An opposing checker on its point q stands on own point 25 - q; contact iff 25 - opp_back < own_back.
    return own_back < 25 - opp_back if opp_back else True


def pips(board: tuple[int, ...]) -> int:
    """The pip count of a side (its own frame, 25 = bar)."""
    return sum(p * board[p] for p in range(1, 26))


def finishes_next_roll(board: tuple[int, ...]) -> bool:
    """Whether a side (own frame) in a race bears off its last checkers with every roll (1 or 2 checkers left)."""
    left = sorted((p for p in range(1, 26) for _ in range(board[p])), reverse=True)
    if not left or len(left) > 2 or left[0] > 6:
        return False
    for a in range(1, 7):
        for b in range(1, a + 1):
            if a == b:
                ok = sum(-(-p // a) for p in left) <= 4
            elif len(left) == 1:
                ok = a + b >= left[0]
            else:
                ok = a >= left[0] and b >= left[1]
            if not ok:
                return False
    return True


def last_roll(own: tuple[int, ...], opp: tuple[int, ...]) -> bool:
    """The roller's last roll: a race where the opponent bears off with any roll next, so the cube is dead."""
    return no_contact(own, opp) and finishes_next_roll(opp)


def bearing_off(own: tuple[int, ...], opp: tuple[int, ...]) -> bool:
    """Whether both sides (own frames) have every checker home or off: gnubg's one-sided bear-off class."""
    return not any(own[7:26]) and not any(opp[7:26])


def position_efficiency(own: tuple[int, ...], opp: tuple[int, ...]) -> float:
    """The cube efficiency x with `own` on roll: 0 at the last roll; 0.6 bearing off; else gnubg's race/contact value."""
    if last_roll(own, opp):
        return 0.0
    if bearing_off(own, opp):
        return BEAROFF_X  # gnubg's rOSCubeX, not the race formula (which gives up to 0.6625 at 90 pips)
    return cube_efficiency(no_contact(own, opp), pips(own))


def match_score_of(state: object, player: int) -> MatchScore:
    """The match score seen by `player` in a match state (its away score first)."""
    n = state.match_length  # type: ignore[attr-defined]
    score = state.score  # type: ignore[attr-defined]
    crawford = bool(state.crawford)  # type: ignore[attr-defined]
    post = not crawford and max(score) == n - 1
    return MatchScore(n - score[player], n - score[1 - player], crawford, post)


def analyse(
    state: object, probs: Probabilities, x: float, met: MatchEquityTable | None = None, exact: bool = True
) -> CubeAnalysis:
    """The cube decision at a cube state for its player on roll (`state.turn`), from that player's probabilities.

    With `exact`, a two-sided bear-off (both sides home with <= 6 checkers) ignores `probs` and `x`
    and takes the exact values, as gnubg does: money from the exact cubeful equities, a match from
    the exact P(win) with the efficiencies they imply.
    """
    roller = state.turn  # type: ignore[attr-defined]
    cube, owner = state.cube_value, state.cube_owner  # type: ignore[attr-defined]
    mine = "centre" if owner is None else "me" if owner == roller else "opponent"
    if state.cube_decision == "take":  # type: ignore[attr-defined]
        mine = "centre" if owner is None else "me"  # the doubler's cube before the double
    if mine == "opponent":
        raise ValueError("the player on roll does not hold the cube here")
    own, opp = state.boards[roller], state.boards[1 - roller]  # type: ignore[attr-defined]
    eq = bearoff_equities(own, opp) if exact and two_sided(own, opp) else None
    game = state.game  # type: ignore[attr-defined]
    if state.match_length:  # type: ignore[attr-defined]
        score = match_score_of(state, roller)
        if eq is not None:
            return exact_match_cube(eq, score, cube, mine, met)
        return match_cube(probs, score, cube, mine, x, met)
    if eq is not None:
        return exact_money_cube(eq, cube, mine, beavers=game.beavers)
    return money_cube(probs, cube, mine, x, jacoby=game.jacoby, beavers=game.beavers)


def decision_word(state: object, analysis: CubeAnalysis) -> str:
    """The cube action the analysis calls for at `state`: 'roll' or 'double'; 'take', 'drop' or 'beaver'."""
    if state.cube_decision == "double":  # type: ignore[attr-defined]
        return "double" if analysis.should_double else "roll"
    if analysis.beaver and "beaver" in (state.action_to_string(a) for a in state.legal_actions()):  # type: ignore[attr-defined]
        return "beaver"
    return "take" if analysis.should_take else "drop"


def mover_value(state: object, analysis: CubeAnalysis) -> float:
    """The value of the cube decision for the player deciding, in payoff units (money points; match ±1)."""
    doubled = min(analysis.take, analysis.drop)
    best = doubled if analysis.should_double or state.cube_decision == "take" else analysis.no_double  # type: ignore[attr-defined]
    if analysis.units == "mwc":
        best = 2.0 * best - 1.0
    roller = state.turn  # type: ignore[attr-defined]
    return best if state.current_player == roller else -best  # type: ignore[attr-defined]
