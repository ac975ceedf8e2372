"""Afterstates and move choice: every distinct play's afterstate, its equity (0-ply), and 1-ply lookahead.

Deeper search and move filters: training/td/search.py.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from games import TERMINAL, Game, State, Turn
from games.agent import cube_action_named
from training.td.heads import Head
from training.td.network import TDNetwork


def afterstates(state: State) -> list[Turn]:
    """One Turn per distinct afterstate (the game's own enumeration: backgammon's fast `plays()`)."""
    return state.distinct_turns()


def encode(states: Sequence[State], player: int, encoder: Game | None = None) -> np.ndarray:
    """The network input for states seen by `player`: [N, D] float32 (`encoder`'s batched `observations`).

    `encoder` is the game the network was trained on (TDNetwork.encoder); it reads the boards of
    any game of the same family, so a network trained with hand features plays the plain game and its
    cube games. Without it, the states' own game encodes them.
    """
    game = encoder if encoder is not None else states[0].game
    return game.observations(states, player).reshape(len(states), -1)


def evaluate_afterstates(net: TDNetwork, head: Head, ts: Sequence[Turn], mover: int) -> tuple[np.ndarray, list]:
    """(equity [N] from the mover's view, activations) for every turn's afterstate; exact at terminal ones."""
    return evaluate_states(net, head, [t.afterstate for t in ts], mover)


def game_over_payoff(state: State, player: int) -> float | None:
    """`player`'s payoff of a finished game, in the game's cubeless units; None while the game goes on.

    With the doubling cube a game ends at a terminal state or, within a match, at the next game's
    opening (`state.game_result` set); its payoff is the points won over the cube value (1, 2, 3).
    """
    result = getattr(state, "game_result", None)
    if result is not None:
        points = result.points / result.cube_value
        return points if result.winner == player else -points
    if state.current_player == TERMINAL:
        return state.returns()[player]
    return None


def evaluate_states(net: TDNetwork, head: Head, states: Sequence[State], mover: int) -> tuple[np.ndarray, list]:
    """(equity [N] for `mover`, activations) of states `mover` has just made; exact at finished games.

    A network trained on the cubeless game reads the first units of a cube game's observation (its
    cubeless part: docs/backgammon.md), so the same network plays money games and matches.
    """
    acts = forward(net, states, mover)
    eq = head.equity(outputs(acts))
    for i, s in enumerate(states):
        payoff = game_over_payoff(s, mover)
        if payoff is not None:
            eq[i] = head.terminal_equity(payoff)
        elif net.exact:
            exact = s.game.exact_value(s, mover)  # backgammon: the bear-off database
            if exact is not None:
                eq[i] = exact
    return eq, acts


class RaceActs(NamedTuple):
    """Activations of a batch with race positions: both networks' (every row) and which rows are races."""

    contact: list[np.ndarray]
    race: list[np.ndarray]
    is_race: np.ndarray  # [N] bool


def forward(net: TDNetwork, states: Sequence[State], player: int) -> list[np.ndarray] | RaceActs:
    """Activations for states seen by `player`; with a race network and race positions among them, a RaceActs."""
    x = encode(states, player, net.encoder)
    x = x[:, : net.sizes[0]] if x.shape[1] != net.sizes[0] else x
    acts = net.forward_np(x)
    if net.race is None:
        return acts
    is_race = np.array([s.game.position_class(s) == 1 for s in states])
    if not is_race.any():
        return acts
    return RaceActs(acts, net.race.forward_np(x), is_race)


def outputs(acts: list[np.ndarray] | RaceActs) -> np.ndarray:
    """The outputs [N, n] of `forward`'s activations (race rows from the race network)."""
    if isinstance(acts, RaceActs):
        return np.where(acts.is_race[:, None], acts.race[-1], acts.contact[-1])
    return acts[-1]


def reply_equity(net: TDNetwork, head: Head, node: State, mover: int) -> float:
    """Equity for `mover` of a state where someone is to decide and picks its best 0-ply play."""
    return replies_equity(net, head, [(1.0, node)], mover)


def past_cube(state: State) -> State:
    """The state itself, or past a 'roll or double' decision by rolling (1-ply lookahead is cubeless)."""
    if getattr(state, "cube_decision", None) == "double":
        return state.apply(cube_action_named(state, "roll"))
    return state


def lookahead_equity(net: TDNetwork, head: Head, after: State, mover: int) -> float:
    """1-ply: the afterstate's equity for `mover`, averaging the chance outcomes of the opponent's best reply."""
    payoff = game_over_payoff(after, mover)
    if payoff is not None:
        return head.terminal_equity(payoff)
    after = past_cube(after)
    if after.is_chance():
        return replies_equity(net, head, [(p, after.apply(o)) for o, p in after.chance_outcomes()], mover)
    return reply_equity(net, head, after, mover)


def replies_equity(net: TDNetwork, head: Head, nodes: Sequence[tuple[float, State]], mover: int) -> float:
    """Σ p · (equity for `mover` after the best 0-ply play at node), all replies in one forward pass per player."""
    total, live = split_finished(head, nodes, mover)
    for (p, node), (_, eq) in zip(live, best_plays(net, head, [node for _, node in live]), strict=True):
        total += p * (eq if node.current_player == mover else -eq)
    return total


def split_finished(
    head: Head, nodes: Sequence[tuple[float, State]], mover: int
) -> tuple[float, list[tuple[float, State]]]:
    """(Σ p · exact equity for `mover` over the nodes whose game is over, the (p, node) pairs still in play)."""
    total, live = 0.0, []
    for p, node in nodes:
        payoff = game_over_payoff(node, mover)
        if payoff is not None:
            total += p * head.terminal_equity(payoff)
        else:
            live.append((p, node))
    return total, live


def best_plays(net: TDNetwork, head: Head, nodes: Sequence[State]) -> list[tuple[State, float]]:
    """For each decision node: (its player's best 0-ply afterstate, that afterstate's equity for the player).

    Every node's afterstates go through the network together, one forward pass per deciding player.
    """
    out: list[tuple[State, float] | None] = [None] * len(nodes)
    groups: dict[int, tuple[list[tuple[int, int, int]], list[State]]] = {}  # player -> [(node, lo, hi)], states
    for i, node in enumerate(nodes):
        spans, states = groups.setdefault(node.current_player, ([], []))
        ts = afterstates(node)
        spans.append((i, len(states), len(states) + len(ts)))
        states.extend(t.afterstate for t in ts)
    for player, (spans, states) in groups.items():
        eq, _ = evaluate_states(net, head, states, player)
        for i, lo, hi in spans:
            j = lo + int(np.argmax(eq[lo:hi]))
            out[i] = (states[j], float(eq[j]))
    return out  # type: ignore[return-value]


def best_index(eq: np.ndarray, rng: random.Random) -> int:
    """The index of the highest equity, ties broken by `rng`."""
    values = eq.tolist()  # Python floats: faster than numpy calls at a turn's 10-40 entries
    bar = max(values) - 1e-7
    top = [i for i, v in enumerate(values) if v >= bar]
    return top[0] if len(top) == 1 else top[rng.randrange(len(top))]
