"""Cube decisions of a TD network: its outputs as cubeless probabilities, averaged over the roll, then Janowski.

At a cube decision the player on roll has not rolled: its probabilities are the mean, over the 21
rolls, of the outputs of its best 0-ply play for each roll (exact at plays that end the game).
Heads: `levels` gives all five probabilities (P(payoff ≥ k), P(payoff ≤ −k)); `win` gives P(win)
only, so its gammon rates are 0 (stated, not estimated: the shipped `td:builtin` is such a
network); `value` gives an expected payoff, read as a gammonless P(win) = (e + 1) / 2.
The decision is games.backgammon.equity's (money: Janowski with gnubg's cube efficiencies;
a match: the Kazaross-XG2 table).
"""

from __future__ import annotations

import numpy as np

from games import State
from games.agent import cube_action_named
from games.backgammon.equity import CubeAnalysis, Probabilities, analyse, position_efficiency
from training.td.heads import Head
from training.td.lookahead import afterstates, forward, game_over_payoff, outputs
from training.td.network import TDNetwork


def probabilities(head: Head, v: np.ndarray) -> Probabilities:
    """The cubeless probabilities that outputs `v` [n] (the player's view) stand for."""
    if head.kind == "win":
        return Probabilities(float(np.clip(v[0], 0.0, 1.0)))
    if head.kind == "value":
        e = (2.0 * float(v[0]) - 1.0) * head.max_payoff
        return Probabilities(float(np.clip((e + 1.0) / 2.0, 0.0, 1.0)))
    m = head.m
    win, lose = float(v[0]), float(v[m])
    p = win / (win + lose) if win + lose > 1e-9 else 0.5
    ups = [min(p, max(0.0, float(v[k]))) for k in range(1, min(m, 3))] + [0.0, 0.0]
    downs = [min(1.0 - p, max(0.0, float(v[m + k]))) for k in range(1, min(m, 3))] + [0.0, 0.0]
    return Probabilities(p, ups[0], min(ups[0], ups[1]), downs[0], min(downs[0], downs[1]))


def roller_chance_node(state: State) -> State:
    """The chance node of the player on roll at a cube decision (the board as it stands, any cube)."""
    return state.apply(cube_action_named(state, "roll" if state.cube.decision == "double" else "take"))


def preroll_outputs(net: TDNetwork, head: Head, state: State) -> np.ndarray:
    """The roller's mean outputs [n] over the 21 rolls, each roll's best 0-ply play (its own view).

    Finished games count exactly, and with `net.exact` (the agent's exact=true) so do bear-off races.
    """
    chance = roller_chance_node(state)
    roller = chance.turn
    rolls, rows, exact = [], [], []  # per roll: (p, first row, end row); afterstates; exact targets by row
    for outcome, p in chance.chance_outcomes():
        ts = afterstates(chance.apply(outcome))
        rolls.append((p, len(rows), len(rows) + len(ts)))
        for t in ts:
            payoff = game_over_payoff(t.afterstate, roller)
            if payoff is not None:
                exact.append(head.target(payoff))
            elif net.exact and (value := t.afterstate.game.exact_value(t.afterstate, roller)) is not None:
                exact.append(head.gammonless_target(value))  # the bear-off database, as in the search
            else:
                exact.append(None)
            rows.append(t.afterstate)
    v = outputs(forward(net, rows, roller)).astype(np.float64)  # [R, n]
    for i, target in enumerate(exact):
        if target is not None:
            v[i] = target
    eq = head.equity(v)
    out = np.zeros(head.n)
    for p, lo, hi in rolls:
        out += p * v[lo + int(np.argmax(eq[lo:hi]))]
    return out


def cube_analysis(net: TDNetwork, head: Head, state: State) -> CubeAnalysis:
    """The cube decision at `state` for its player on roll, from the network."""
    probs = probabilities(head, preroll_outputs(net, head, state))
    roller = state.turn
    x = position_efficiency(state.boards[roller], state.boards[1 - roller])
    return analyse(state, probs, x)
