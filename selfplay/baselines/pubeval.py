"""pubeval: G. Tesauro's public benchmark evaluator for backgammon (1993), and the `pubeval` agent that plays by it.

A linear score W . x over Tesauro's own 122 inputs (`pubeval_inputs`), with two published
weight sets (selfplay/baselines/data/pubeval_weights.tsv): race weights when the position *before* the move
has no contact, contact weights otherwise. `best_play` (the `pubeval` agent) plays the complete play whose afterstate
scores highest (a play that bears off the last checker scores best of all, as in pubeval.c);
ties go to the first play in our enumeration order, so the agent is deterministic.

Inputs, from the view of the player who has just moved ("own"), for the afterstate:
for j = 1..24 with n = checkers on own point 25 - j (own > 0, opponent's < 0), units
5(j-1) + 0..4 are: opponent blot (n == -1), own blot (n == 1), own n >= 2, own n == 3,
own (n - 3) / 2 when n >= 4; unit 120 = opponent checkers on the bar / 2; unit 121 = own
checkers borne off / 15. Own checkers on the bar are not an input.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from games import Game, State
from games.agent import TurnAgent, check_options
from games.backgammon import PASS, BackgammonState
from games.backgammon.equity import no_contact

WIN_SCORE = 99999999.0


def load_weights() -> tuple[np.ndarray, np.ndarray]:
    """(race, contact) weight vectors, float64 [122] each, from the package data."""
    text = resources.files("selfplay.baselines").joinpath("data/pubeval_weights.tsv").read_text()
    race, contact = [], []
    for line in text.splitlines():
        if not line or line.startswith("#") or line.startswith("index"):
            continue
        _, r, c = line.split("\t")
        race.append(float(r))
        contact.append(float(c))
    if len(race) != 122:
        raise ValueError(f"pubeval_weights.tsv has {len(race)} rows, expected 122")
    return np.array(race), np.array(contact)


RACE_WEIGHTS, CONTACT_WEIGHTS = load_weights()  # [122] each


def is_race(own: tuple[int, ...], opp: tuple[int, ...]) -> bool:
    """No contact: every own checker (bar included) has passed every opposing checker (bar included)."""
    return no_contact(own, opp)


def pubeval_inputs(own: tuple[int, ...], opp: tuple[int, ...]) -> np.ndarray:
    """Tesauro's 122 inputs for the afterstate, own = the player who has just moved; float64 [122]."""
    x = np.zeros(122)
    for j in range(1, 25):
        p = 25 - j
        n = own[p] - opp[25 - p]
        b = 5 * (j - 1)
        if n == -1:
            x[b] = 1.0
        elif n == 1:
            x[b + 1] = 1.0
        elif n >= 2:
            x[b + 2] = 1.0
            if n == 3:
                x[b + 3] = 1.0
            elif n >= 4:
                x[b + 4] = (n - 3) / 2
    x[120] = opp[25] / 2
    x[121] = own[0] / 15
    return x


def pubeval_score(own: tuple[int, ...], opp: tuple[int, ...], race: bool) -> float:
    """pubeval's score of an afterstate for the player who has just moved (higher is better)."""
    if own[0] == 15:
        return WIN_SCORE
    w = RACE_WEIGHTS if race else CONTACT_WEIGHTS
    return float(w @ pubeval_inputs(own, opp))


def best_play(state: BackgammonState) -> tuple[tuple[int, ...], list[float]]:
    """The highest-scoring complete play from `state`, and every play's score (in `state.plays()` order)."""
    plays = state.plays()
    if plays[0].actions == (PASS,):
        return (PASS,), [0.0]
    mover = state.current_player
    race = is_race(state.boards[mover], state.boards[1 - mover])
    scores = [pubeval_score(t.afterstate.boards[mover], t.afterstate.boards[1 - mover], race) for t in plays]
    best = max(range(len(plays)), key=lambda i: scores[i])
    return plays[best].actions, scores


class PubevalAgent(TurnAgent):
    """Plays the complete play whose afterstate pubeval scores highest; deterministic."""

    kind = "pubeval"
    games = ("backgammon",)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> PubevalAgent:
        """`pubeval` (no options)."""
        check_options("pubeval", arg, options, {})
        return cls()

    def choose_turn(self, state: State) -> tuple[int, ...]:
        """The best play for this turn by pubeval's score."""
        if not isinstance(state, BackgammonState):
            raise ValueError("the pubeval agent plays backgammon only")
        actions, _ = best_play(state)
        return actions
