"""Cubeful checker play (`td:...,plays=cubeful`): each afterstate valued with the cube and the score, not cubeless.

A leaf of the search is an afterstate made by one player (the maker) with the other (the roller) to
roll next. Its value for the maker comes from the network's cubeless probabilities (the maker's
view, flipped to the roller's) through games.backgammon.equity, the same functions the cube
decisions use (training/td/cube.py), at the cube of the search's root (the lookahead rolls past
every cube decision, so the cube does not change inside it):

- money: Janowski's cubeful equity for the roller after its own right cube action (`money_cube`
  where it may double, `money_equity` when the maker owns the cube), with the cube efficiency of
  the position class (`position_efficiency`: 0.68 contact, the race formula, 0.6 bearing off,
  0 at the last roll), Jacoby and beavers as the game plays them; negated for the maker. Units:
  points per unit of cube (normalised to the cube, as gnubg's cubeful equities; the cubeless
  equity is in the same units, so the move filter's margins keep their meaning).
- a match: the roller's cubeful match-winning chance after its right cube action (`match_cube` /
  `match_mwc`: the match equity table after each single/gammon/backgammon win or loss at the
  cube, Crawford and post-Crawford, and the live cube by Janowski in MWC, gnubg's method), turned
  into the root mover's MWC and then into gnubg's normalised match equity (`mwc_to_equity` at the
  root's score and cube: winning the cube's points = +1, losing them = −1), a linear map of the
  mover's MWC, so the best play is the one of highest MWC and the opponent's best reply the one
  of lowest.

A finished game is worth its exact outcome (money: its points per cube; a match: the table's MWC at
the root score). With `exact` (the agent's exact=true) a two-sided bear-off takes the exact
cubeful values, as the cube decisions do (`exact_money_cube`, `exact_match_cube`), and a one-sided
bear-off the database's exact cubeless P(win).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from games import State
from games.backgammon.equity import (
    CubeAnalysis,
    MatchEquityTable,
    MatchScore,
    Probabilities,
    bearoff_efficiency,
    bearoff_equities,
    dead_mwc,
    exact_match_cube,
    exact_money_cube,
    match_cube,
    match_mwc,
    match_score_of,
    money_cube,
    money_equity,
    mwc_to_equity,
    position_efficiency,
    two_sided,
)
from training.td.cube import probabilities
from training.td.heads import Head
from training.td.lookahead import game_over_payoff  # lookahead imports this module for its type hints only


def acted(analysis: CubeAnalysis) -> float:
    """The value of a cube decision for the player on roll after its right action (against the best reply)."""
    return min(analysis.take, analysis.drop) if analysis.should_double else analysis.no_double


def outcome(payoff: float) -> Probabilities:
    """The probabilities of a finished game with `payoff` (±1, ±2, ±3 per cube) to the player."""
    k = round(abs(payoff))
    if payoff > 0:
        return Probabilities(1.0, float(k >= 2), float(k >= 3))
    return Probabilities(0.0, 0.0, 0.0, float(k >= 2), float(k >= 3))


@dataclass(frozen=True)
class CubefulValues:
    """The cube at a search's root, and the cubeful value of a leaf for its maker in the root mover's units."""

    mover: int  # the root's mover: values are normalised by its score and the cube
    cube: int  # the cube's value (fixed inside the search)
    owner: int | None  # who owns the cube (None: centred)
    score: MatchScore | None  # the root mover's match score; None in money play
    jacoby: bool = False
    beavers: bool = False
    exact: bool = False  # bear-offs from the exact databases (the agent's exact=true)

    @classmethod
    def at(cls, state: State, mover: int, exact: bool = False) -> CubefulValues | None:
        """The cube of a cube game's `state`, searched by `mover`; None in a game without the cube (cubeless play)."""
        cube = state.cube
        if cube is None:
            return None
        rules = state.game.cube  # declared with the state's cube: the money rules (a match has neither)
        score = match_score_of(state, mover) if cube.match_length else None
        jacoby, beavers = bool(rules.jacoby), bool(rules.beavers)
        return cls(mover, cube.value, cube.owner, score, jacoby, beavers, exact)

    @property
    def met(self) -> MatchEquityTable:
        """The match equity table the cube decisions use (Kazaross-XG2)."""
        return MatchEquityTable.load()

    def _owner(self, roller: int) -> str:
        """The cube's owner as `roller` sees it: 'centre', 'me' or 'opponent'."""
        return "centre" if self.owner is None else "me" if self.owner == roller else "opponent"

    def _from_mover_mwc(self, mwc: float, player: int) -> float:
        """The root mover's MWC as `player`'s normalised match equity (antisymmetric: the opponent's is its negation)."""
        e = mwc_to_equity(mwc, self.score, self.cube, self.met)
        return e if player == self.mover else -e

    def terminal(self, payoff: float, player: int) -> float:
        """`player`'s value of a finished game that paid it `payoff` per cube (money: that payoff)."""
        if self.score is None:
            return float(payoff)
        mover_payoff = payoff if player == self.mover else -payoff
        mwc = dead_mwc(outcome(mover_payoff), self.score, self.cube, self.met)
        return self._from_mover_mwc(mwc, player)

    def leaf(self, probs: Probabilities, boards: tuple, maker: int) -> float:
        """The maker's value of its afterstate (`boards`: both players' own-frame boards) from its cubeless `probs`."""
        roller = 1 - maker
        own, opp = boards[roller], boards[maker]
        owner = self._owner(roller)
        bear = bearoff_equities(own, opp) if self.exact and two_sided(own, opp) else None
        theirs = probs.flipped()  # the roller's probabilities
        if self.score is None:  # money: the roller's cubeful points per cube, after its cube action
            if bear is not None and owner == "opponent":
                value = bear.cubeful(owner)
            elif bear is not None:
                value = acted(exact_money_cube(bear, 1, owner, self.beavers))
            else:
                x = position_efficiency(own, opp)
                if owner == "opponent":
                    value = money_equity(theirs, owner, x)
                else:
                    value = acted(money_cube(theirs, 1, owner, x, self.jacoby, self.beavers))
            return -value
        score = self.score if roller == self.mover else self.score.flipped()  # the roller's
        met = self.met
        if bear is not None:
            if owner == "opponent":
                mwc = match_mwc(bear.probabilities, score, self.cube, owner, bearoff_efficiency(bear, owner), met)
            else:
                mwc = acted(exact_match_cube(bear, score, self.cube, owner, met))
        else:
            x = position_efficiency(own, opp)
            if owner == "opponent":
                mwc = match_mwc(theirs, score, self.cube, owner, x, met)
            else:
                mwc = acted(match_cube(theirs, score, self.cube, owner, x, met))
        return self._from_mover_mwc(mwc if roller == self.mover else 1.0 - mwc, maker)

    def values(
        self,
        head: Head,
        out: np.ndarray,
        state_of: Callable[[int], State],
        over: Iterable[int],
        exact: Iterable[int],
        maker: int,
    ) -> np.ndarray:
        """The maker's cubeful value [M] of rows whose network outputs (its view) are `out` [M, n].

        Rows `over` may be finished games (their exact outcome), rows `exact` may have the game's exact
        cubeless value (the one-sided bear-off database): both as `lookahead._exact_rows` treats them.
        """
        over, exact = set(over), set(exact)
        values = np.empty(len(out))  # [M] float64
        for j in range(len(out)):
            s = state_of(j)
            payoff = game_over_payoff(s, maker) if j in over else None
            if payoff is not None:
                values[j] = self.terminal(payoff, maker)
                continue
            known = s.game.exact_value(s, maker) if j in exact else None
            if known is not None:
                probs = Probabilities(min(1.0, max(0.0, (known + 1.0) / 2.0)))  # a bear-off: no gammons left
            else:
                probs = probabilities(head, out[j])
            values[j] = self.leaf(probs, s.boards, maker)
        return values


__all__ = ["CubefulValues", "acted", "outcome"]
