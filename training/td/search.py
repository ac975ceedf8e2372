"""Move choice by n-ply search with gnubg-style move filters: 0-ply prunes, 1-ply re-ranks, 2-ply decides.

Plies count the opponent's replies looked at, as gnubg counts them:
- 0-ply: the network's equity of each afterstate.
- 1-ply: the mean, over the opponent's 21 rolls, of the equity after its best 0-ply reply.
- 2-ply: the mean, over the opponent's 21 rolls, of the 1-ply value of the position after its
  best 0-ply reply (so the mean over our 21 rolls after that of our best 0-ply play): the
  opponent's reply is picked by 0-ply, the position it leaves is valued by looking one more roll
  ahead. Every reply of one candidate goes through the network in one forward pass per player.

The move filter, level by level (`MoveFilter`): after 0-ply keep at most `top` plays within `within`
equity of the best; with ply 2, after 1-ply keep at most `top1` within `within1` of the best,
and only those are searched to 2-ply. gnubg's default filter for its 2-ply is 8 within 0.16, then 2
within 0.04 (its "Normal" setting); equities here are cubeless points per game, or with `cubeful`
(training/td/cubeful.py, `plays=cubeful`) cubeful points per unit of cube (money) or gnubg's normalised
match equity (a match), the cube as at the root in every ply.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from games import State, Turn
from training.td.heads import Head
from training.td.lookahead import (
    afterstates,
    best_plays,
    evaluate_afterstates,
    game_over_payoff,
    lookahead_equity,
    past_cube,
    replies_equity,
    rolls_equity,
    split_finished,
    terminal_value,
)
from training.td.network import TDNetwork

if TYPE_CHECKING:
    from training.td.cubeful import CubefulValues


@dataclass(frozen=True)
class MoveFilter:
    """Which plays survive each level: at most `top` within `within` after 0-ply (0 / inf: all), `top1`/`within1` after 1-ply."""

    top: int = 0
    within: float = math.inf
    top1: int = 2
    within1: float = 0.04


def survivors(eq: np.ndarray, top: int, within: float) -> np.ndarray:
    """Indices of the plays kept: best first, at most `top` (0: all), equity within `within` of the best."""
    order = np.argsort(-eq, kind="stable")
    order = order[np.isfinite(eq[order])]
    if len(order) == 0:
        return order
    keep = order[eq[order] >= eq[order[0]] - within]
    return keep[:top] if top else keep


def best_replies(
    net: TDNetwork, head: Head, nodes: Sequence[tuple[float, State]], cubeful: CubefulValues | None = None
) -> list[tuple[float, State]]:
    """For each (p, decision node): (p, the afterstate of its player's best 0-ply play); one pass per player."""
    best = best_plays(net, head, [node for _, node in nodes], cubeful)
    return [(p, after) for (p, _), (after, _) in zip(nodes, best, strict=True)]


def two_ply(net: TDNetwork, head: Head, after: State, mover: int, cubeful: CubefulValues | None = None) -> float:
    """2-ply equity for `mover` of its afterstate (see the module docstring)."""
    payoff = game_over_payoff(after, mover)
    if payoff is not None:
        return terminal_value(head, payoff, mover, cubeful)
    node = past_cube(after)
    rolls = [(p, node.apply(o)) for o, p in node.chance_outcomes()] if node.is_chance() else [(1.0, node)]
    total, live = split_finished(head, rolls, mover, cubeful)
    done, replies = split_finished(head, best_replies(net, head, live, cubeful), mover, cubeful)
    total += done
    ours = [(p, past_cube(reply)) for p, reply in replies]  # (probability, the position before our roll)
    if ours and all(node.is_chance() for _, node in ours):
        return total + rolls_equity(net, head, ours, mover, cubeful)  # every roll of every reply in one batch
    deeper: list[tuple[float, State]] = []  # (probability, our decision node after the opponent's reply and our roll)
    for p, node in ours:
        if node.is_chance():
            deeper.extend((p * q, node.apply(o)) for o, q in node.chance_outcomes())
        else:
            deeper.append((p, node))
    return total + (replies_equity(net, head, deeper, mover, cubeful) if deeper else 0.0)


def search_plies(
    net: TDNetwork, head: Head, state: State, ply: int, move_filter: MoveFilter, cubeful: CubefulValues | None = None
) -> tuple[list[Turn], np.ndarray, np.ndarray, np.ndarray]:
    """Every distinct play at `state`, its equity for the mover at the deepest ply it reached, that ply, the finalists.

    (turns, equities [N], plies [N] int, final [N] bool): plays the filter dropped after 0-ply keep
    their 0-ply value, those dropped after 1-ply their 1-ply value; `final` marks the plays the search
    chose among (at ply 2 valued at 2-ply, or the lone 1-ply survivor when the 1-ply filter decided).
    """
    mover = state.current_player
    ts = afterstates(state)
    eq, _ = evaluate_afterstates(net, head, ts, mover, cubeful)
    plies = np.zeros(len(ts), dtype=np.int64)
    final = np.ones(len(ts), dtype=bool)
    if ply == 0 or len(ts) == 1:
        return ts, eq, plies, final
    kept = survivors(eq, move_filter.top, move_filter.within)
    for i in kept:
        eq[i], plies[i] = lookahead_equity(net, head, ts[i].afterstate, mover, cubeful), 1
    final[:] = plies == 1
    if ply == 1 or len(kept) == 1:
        return ts, eq, plies, final
    finalists = survivors(np.where(final, eq, -np.inf), move_filter.top1, move_filter.within1)
    final[:] = False
    final[finalists] = True
    if len(finalists) > 1:  # else the 1-ply filter has decided: no 2-ply search needed
        for i in finalists:
            eq[i], plies[i] = two_ply(net, head, ts[i].afterstate, mover, cubeful), 2
    return ts, eq, plies, final


def search_equities(
    net: TDNetwork, head: Head, state: State, ply: int, move_filter: MoveFilter, cubeful: CubefulValues | None = None
) -> tuple[list[Turn], np.ndarray]:
    """Every distinct play at `state` and its equity for the mover at the deepest ply it reached (-inf: pruned)."""
    ts, eq, _, final = search_plies(net, head, state, ply, move_filter, cubeful)
    return ts, np.where(final, eq, -np.inf)


def afterstate_equity(
    net: TDNetwork, head: Head, after: State, mover: int, ply: int, cubeful: CubefulValues | None = None
) -> float:
    """`mover`'s equity of one afterstate it made, at `ply` (0, 1 or 2): the value the search gives a finalist."""
    if ply >= 2:
        return two_ply(net, head, after, mover, cubeful)
    if ply == 1:
        return lookahead_equity(net, head, after, mover, cubeful)
    eq, _ = evaluate_afterstates(net, head, [Turn((), after)], mover, cubeful)
    return float(eq[0])
