"""Afterstates and move choice: every distinct play's afterstate, its equity (0-ply), and 1-ply lookahead.

Deeper search and move filters: training/td/search.py. Every value function takes an optional `cubeful`
(training/td/cubeful.py: the root's cube, `plays=cubeful`): given, leaves and finished games are valued with
the cube and the score instead of cubelessly, in the same normalised units; None keeps the cubeless values.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from games import TERMINAL, Game, State, Turn
from games.agent import cube_action_named
from games.base import Afterstates, NoDecisionError, Rolled
from training.td.heads import Head
from training.td.network import TDNetwork

if TYPE_CHECKING:  # cubeful.py imports this module
    from training.td.cubeful import CubefulValues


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


def evaluate_afterstates(
    net: TDNetwork, head: Head, ts: Sequence[Turn], mover: int, cubeful: CubefulValues | None = None
) -> tuple[np.ndarray, list]:
    """(equity [N] from the mover's view, activations) for every turn's afterstate; exact at terminal ones."""
    return evaluate_states(net, head, [t.afterstate for t in ts], mover, cubeful)


def game_over_payoff(state: State, player: int) -> float | None:
    """`player`'s payoff of a finished game, in the game's cubeless units; None while the game goes on.

    With the doubling cube a game ends at a terminal state or, within a match, at the next game's
    opening (`state.cube.game_result` set); its payoff is the points won over the cube value (1, 2, 3).
    """
    cube = state.cube
    result = None if cube is None else cube.game_result
    if result is not None:
        points = result.points / result.cube_value
        return points if result.winner == player else -points
    if state.current_player == TERMINAL:
        return state.returns()[player]
    return None


def evaluate_states(
    net: TDNetwork, head: Head, states: Sequence[State], mover: int, cubeful: CubefulValues | None = None
) -> tuple[np.ndarray, list]:
    """(equity [N] for `mover`, activations) of states `mover` has just made; exact at finished games.

    A network trained on the cubeless game reads the first units of a cube game's observation (its
    cubeless part: docs/backgammon.md), so the same network plays money games and matches.
    """
    acts = forward(net, states, mover)
    out = outputs(acts)  # [N, n]
    rows = range(len(states))
    if cubeful is not None:
        return cubeful.values(head, out, states.__getitem__, rows, rows if net.exact else (), mover), acts
    eq = head.equity(out)
    _exact_rows(head, eq, states.__getitem__, rows, rows if net.exact else (), mover)
    return eq, acts


def _exact_rows(
    head: Head,
    eq: np.ndarray,
    state_of: Callable[[int], State],
    over: Iterable[int],
    exact: Iterable[int],
    mover: int,
) -> None:
    """Overwrite eq [N] in place: the payoff where a game is over (rows `over`), the game's exact value (rows `exact`)."""
    done = set()
    for i in over:
        payoff = game_over_payoff(state_of(i), mover)
        if payoff is not None:
            eq[i] = head.terminal_equity(payoff)
            done.add(i)
    for i in exact:
        if i not in done:
            s = state_of(i)
            value = s.game.exact_value(s, mover)  # backgammon: the bear-off database
            if value is not None:
                eq[i] = value


def evaluate_batch(
    net: TDNetwork, head: Head, batch: Afterstates, mover: int, cubeful: CubefulValues | None = None
) -> np.ndarray:
    """Equity [M] for `mover` of every row of an afterstate batch `mover` has made (as `evaluate_states`)."""
    return batch_values(net, head, batch, mover, cubeful)[0]


def batch_values(
    net: TDNetwork, head: Head, batch: Afterstates, mover: int, cubeful: CubefulValues | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(equity [M] for `mover`, the network's outputs [M, n]) of every row of an afterstate batch `mover` has
    made; the equity exact at finished games and, with net.exact, where the game knows the value (with
    `cubeful`: the cubeful value instead of the equity; the outputs stay the network's)."""
    if len(batch) == 0:
        return np.zeros(0, dtype=np.float32), np.zeros((0, head.n), dtype=np.float32)
    encoder = net.encoder if net.encoder is not None else batch.state(0).game
    x = batch.observations(encoder, mover).reshape(len(batch), -1)
    out = outputs(_forward_encoded(net, x, batch.position_class))
    exact = np.flatnonzero(batch.maybe_exact) if net.exact else ()
    if cubeful is not None:
        return cubeful.values(head, out, batch.state, np.flatnonzero(batch.maybe_over), exact, mover), out
    eq = head.equity(out)
    _exact_rows(head, eq, batch.state, np.flatnonzero(batch.maybe_over), exact, mover)
    return eq, out


class RaceActs(NamedTuple):
    """Activations of a batch with race positions: both networks' (every row) and which rows are races."""

    contact: list[np.ndarray]
    race: list[np.ndarray]
    is_race: np.ndarray  # [N] bool


def forward(net: TDNetwork, states: Sequence[State], player: int) -> list[np.ndarray] | RaceActs:
    """Activations for states seen by `player`; with a race network and race positions among them, a RaceActs."""
    classes = lambda: np.array([s.game.position_class(s) for s in states])  # noqa: E731
    return _forward_encoded(net, encode(states, player, net.encoder), classes)


def _forward_encoded(net: TDNetwork, x: np.ndarray, classes: Callable[[], np.ndarray]) -> list[np.ndarray] | RaceActs:
    """`forward` on encoded rows x [N, D]; `classes()` gives each row's position class (asked only with a race net)."""
    x = x[:, : net.sizes[0]] if x.shape[1] != net.sizes[0] else x
    acts = net.forward_np(x)
    if net.race is None:
        return acts
    is_race = classes() == 1
    if not is_race.any():
        return acts
    return RaceActs(acts, net.race.forward_np(x), is_race)


def _node_best(eq: np.ndarray, node: np.ndarray) -> np.ndarray:
    """The best equity [D] of each node of a batch whose rows [M] are grouped by node (every node has a row)."""
    return np.maximum.reduceat(eq, np.flatnonzero(np.r_[True, node[1:] != node[:-1]]))


def node_argmax(eq: np.ndarray, node: np.ndarray) -> np.ndarray:
    """The first best row [D] of each node of a batch whose rows [M] are grouped by node (as np.argmax per node)."""
    top = np.flatnonzero(eq >= _node_best(eq, node)[node])  # rows as good as their node's best
    _, first = np.unique(node[top], return_index=True)
    return top[first]


def outputs(acts: list[np.ndarray] | RaceActs) -> np.ndarray:
    """The outputs [N, n] of `forward`'s activations (race rows from the race network)."""
    if isinstance(acts, RaceActs):
        return np.where(acts.is_race[:, None], acts.race[-1], acts.contact[-1])
    return acts[-1]


def reply_equity(net: TDNetwork, head: Head, node: State, mover: int, cubeful: CubefulValues | None = None) -> float:
    """Equity for `mover` of a state where someone is to decide and picks its best 0-ply play."""
    return replies_equity(net, head, [(1.0, node)], mover, cubeful)


def terminal_value(head: Head, payoff: float, player: int, cubeful: CubefulValues | None = None) -> float:
    """`player`'s value of a finished game that paid it `payoff`: the head's equity, or with `cubeful` the cubeful one."""
    return head.terminal_equity(payoff) if cubeful is None else cubeful.terminal(payoff, player)


def past_cube(state: State) -> State:
    """The state itself, or past a 'roll or double' decision by rolling (1-ply lookahead is cubeless)."""
    cube = state.cube
    if cube is not None and cube.decision == "double":
        return state.apply(cube_action_named(state, "roll"))
    return state


def lookahead_equity(
    net: TDNetwork, head: Head, after: State, mover: int, cubeful: CubefulValues | None = None
) -> float:
    """1-ply: the afterstate's equity for `mover`, averaging the chance outcomes of the opponent's best reply."""
    payoff = game_over_payoff(after, mover)
    if payoff is not None:
        return terminal_value(head, payoff, mover, cubeful)
    after = past_cube(after)
    if after.is_chance():
        return rolls_equity(net, head, [(1.0, after)], mover, cubeful)
    return reply_equity(net, head, after, mover, cubeful)


def rolls_equity(
    net: TDNetwork,
    head: Head,
    chances: Sequence[tuple[float, State]],
    mover: int,
    cubeful: CubefulValues | None = None,
) -> float:
    """Σ p · q · (equity for `mover` after the best 0-ply play at each outcome q of each chance node p).

    The game's `roll_batch` gives every outcome's plays at once (backgammon: as boards, no decision node
    made); summed in the order `replies_equity` would sum the same nodes.
    """
    single = single_decider_roll([c for _, c in chances])
    if single is None:  # node by node, one pass per player
        nodes = [(p * q, c.apply(o)) for p, c in chances for o, q in c.chance_outcomes()]
        return replies_equity(net, head, nodes, mover, cubeful)
    rolled, player = single
    batch = rolled.afterstates
    eq = evaluate_batch(net, head, batch, player, cubeful)  # [M]: each reply's value for its maker
    best = _node_best(eq, batch.node).tolist()  # [D]
    sign = 1.0 if player == mover else -1.0
    total = 0.0
    for owner, q, value in zip(rolled.owner.tolist(), rolled.prob.tolist(), best, strict=True):
        total += chances[owner][0] * q * (sign * value)
    return total


def single_decider_roll(chance_nodes: Sequence[State]) -> tuple[Rolled, int] | None:
    """The game's roll batch of the chance nodes and the one player deciding at every outcome; None where a node is
    no chance node, some outcome ends the game or leads to another chance node, or the outcomes have two deciders."""
    if not all(c.is_chance() for c in chance_nodes):
        return None
    try:
        rolled = chance_nodes[0].game.roll_batch(chance_nodes)
    except NoDecisionError:
        return None
    players = set(rolled.player.tolist())
    return (rolled, players.pop()) if len(players) == 1 else None


def replies_equity(
    net: TDNetwork,
    head: Head,
    nodes: Sequence[tuple[float, State]],
    mover: int,
    cubeful: CubefulValues | None = None,
) -> float:
    """Σ p · (equity for `mover` after the best 0-ply play at node), all replies in one forward pass per player."""
    total, live = split_finished(head, nodes, mover, cubeful)
    for (p, node), (_, eq) in zip(live, best_plays(net, head, [node for _, node in live], cubeful), strict=True):
        total += p * (eq if node.current_player == mover else -eq)
    return total


def split_finished(
    head: Head, nodes: Sequence[tuple[float, State]], mover: int, cubeful: CubefulValues | None = None
) -> tuple[float, list[tuple[float, State]]]:
    """(Σ p · exact equity for `mover` over the nodes whose game is over, the (p, node) pairs still in play)."""
    total, live = 0.0, []
    for p, node in nodes:
        payoff = game_over_payoff(node, mover)
        if payoff is not None:
            total += p * terminal_value(head, payoff, mover, cubeful)
        else:
            live.append((p, node))
    return total, live


def best_plays(
    net: TDNetwork, head: Head, nodes: Sequence[State], cubeful: CubefulValues | None = None
) -> list[tuple[State, float]]:
    """For each decision node: (its player's best 0-ply afterstate, that afterstate's equity for the player).

    Every node's afterstates go through the network together, one forward pass per deciding player. With
    `cubeful` each player maximises its own cubeful value (the opponent's replies minimise the mover's).
    """
    out: list[tuple[State, float] | None] = [None] * len(nodes)
    groups: dict[int, list[int]] = {}  # player -> the nodes it decides
    for i, node in enumerate(nodes):
        groups.setdefault(node.current_player, []).append(i)
    for player, idx in groups.items():
        batch = nodes[idx[0]].game.afterstate_batch([nodes[i] for i in idx])
        eq = evaluate_batch(net, head, batch, player, cubeful)  # [M]
        for k, j in zip(idx, node_argmax(eq, batch.node).tolist(), strict=True):
            out[k] = (batch.state(j), float(eq[j]))
    return out  # type: ignore[return-value]


def best_index(eq: np.ndarray, rng: random.Random) -> int:
    """The index of the highest equity, ties broken by `rng`."""
    values = eq.tolist()  # Python floats: faster than numpy calls at a turn's 10-40 entries
    bar = max(values) - 1e-7
    top = [i for i, v in enumerate(values) if v >= bar]
    return top[0] if len(top) == 1 else top[rng.randrange(len(top))]
