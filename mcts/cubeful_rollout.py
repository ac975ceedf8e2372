"""Cubeful rollouts (money play): a position's value with the doubling cube, the agent making the cube decisions too.

`cubeful_rollout(agent, state, trials, ...)` plays `trials` games from `state` in a money game with the cube
(`game.cube.kind == "money"`), the agent choosing both sides' checker plays and cube actions (double / roll,
take / drop / beaver: its `act` at every cube decision), and scores each trial by the points it paid `player`
(by default the side to move, or to roll, at `state`) divided by the cube's value at `state`: gnubg's cubeful
equity per unit of the cube, comparable with the cubeless equity (a double that is passed is worth +1).

Where the side on roll decides whether to double (`state.cube.decision == "double"`) the rollout gives gnubg's
three cube choices, each trial played on the same dice (common random numbers) from the choice on:

- **no double**: trials that roll at once (the first decision forced to "roll"), then play on normally;
- **double, take**: trials that double and take (forced), then play on normally (the taker owns the cube at 2x);
- **double, pass**: +1 exactly (the doubler wins the cube's value before the double);

and the proper cube action from them (`CubefulRollout.action`: double if min(double/take, double/pass) beats no
double; the taker passes when double/take is worth more than +1 to the doubler). **As played** is the
agent's own first decision(s) (asked once before the trials), the trials of the matching choice.

- **Variance reduction** (gnubg's, with the cube): at every roll the luck taken off a trial is the evaluator's
  value of the roll that came (the mover's best play by its static values, from `player`'s side) minus the
  probability-weighted mean over all 21 rolls, times the cube's value at that roll over the cube at the start.
  The evaluator's values are cubeless (`Agent.afterstate_values`: per unit of the cube), or P(win) - P(lose)
  while the Jacoby rule keeps gammons out (the cube not yet turned, where the agent gives probabilities): the
  cube's value is fixed before the roll, so each term is a function of the position before the roll times
  (value of the roll - its exact mean over the roll's outcomes): mean zero whatever came before, whatever the
  agent's cube decisions, and the estimator stays unbiased; the cube scaling only makes it track the stake so
  that less variance is left (a perfect cubeful evaluator would leave none; a cubeless one leaves the cube's).
- **Quasi-random dice**: the first `stratify` rolls of the trials are stratified as in cubeless rollouts
  (mcts/rollout.py; the same dice streams, trial by trial). The cube decisions are no chance nodes.
- **Truncation is not supported** (refused): scoring a truncated trial needs a cubeful evaluator of the position
  with the cube where it then stands; the cubeless static values would bias it.
- **Match play (match-winning chances) is not supported** (refused): money play only.

The trials advance in lockstep as the cubeless ones: an agent with batched static values (td) has every roll's
plays of the live trials valued in one call (`Game.roll_batch`; the cube game's generic one, slower than the
cubeless arrays), and at 0-ply (`plays_afterstate_values`) plays from the same batch; its cube decisions go
through `act`, one position at a time (td: a network call over the 21 rolls' plays, as costly as a roll's luck).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from games.agent import Agent, cube_action_named
from games.base import Game, NoDecisionError, State, derive_seed
from mcts.rollout import (
    CHUNK,
    BestPlays,
    RolloutError,
    RolloutResult,
    Trials,
    draw_outcome,
    first_best,
    play_turn,
    start_player,
    weighted_mean,
)

NO_DOUBLE = "no double"
DOUBLE_TAKE = "double, take"
DOUBLE_PASS = "double, pass"


@dataclass
class CubefulRollout:
    """A cubeful rollout: the position as the agent plays it and, where the side on roll may double, its cube choices."""

    played: RolloutResult  # the trials as the agent plays from the position (its own cube decisions)
    played_as: str  # the agent's own first cube decision(s) ("no double", "double, take", ...; "" where none)
    no_double: RolloutResult | None  # first decision forced to "roll"; None where the side on roll may not double
    double_take: RolloutResult | None  # first decisions forced to "double" and "take"
    cube: int  # the cube's value at the position: the unit of every equity here
    beaver: bool = False  # whether the taker could beaver the double here (money play with beavers on)

    @property
    def double_pass(self) -> float | None:
        """The equity of double, pass: +1 (the cube's value, per unit of the cube); None where nobody may double."""
        return 1.0 if self.no_double is not None else None

    @property
    def take_minus_no_double(self) -> tuple[float, float] | None:
        """(mean, s.e.) of double/take - no double over the paired trials (the same dice): the double's gain."""
        if self.no_double is None or self.double_take is None:
            return None
        d = self.double_take.values[:, 0] - self.no_double.values[:, 0]
        se = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else 0.0
        return float(d.mean()), se

    def action(self) -> str | None:
        """The proper cube action by the rolled-out equities, in gnubg's words; None where nobody may double."""
        if self.no_double is None or self.double_take is None:
            return None
        return proper_cube_action(self.no_double.equity, self.double_take.equity, self.beaver)

    def to_json(self) -> dict[str, Any]:
        """The summary, each choice's result with its trials' equities, JSON-able."""
        out: dict[str, Any] = {"cubeful": True, "cube": self.cube, "played_as": self.played_as,
                               **self.played.to_json()}  # fmt: skip
        if self.no_double is not None and self.double_take is not None:
            gain = self.take_minus_no_double
            out["cube_decision"] = {
                "no_double": {"equity": self.no_double.equity, "equity_se": self.no_double.equity_se},
                "double_take": {"equity": self.double_take.equity, "equity_se": self.double_take.equity_se},
                "double_pass": {"equity": 1.0, "equity_se": 0.0},
                "double_take_minus_no_double": {"mean": gain[0], "se": gain[1]} if gain else None,
                "action": self.action(),
                "no_double_trials": self.no_double.values[:, 0].tolist(),
                "double_take_trials": self.double_take.values[:, 0].tolist(),
            }
        return out


def proper_cube_action(no_double: float, double_take: float, beaver: bool = False) -> str:
    """gnubg's cube action from the equities of no double and double/take (double/pass: +1) for the doubler."""
    dp = 1.0
    taker_passes = double_take > dp  # the taker's best answer: the smaller of take and pass for the doubler
    best_double = min(double_take, dp)
    answer = "pass" if taker_passes else "beaver" if beaver and double_take < 0 else "take"
    if best_double > no_double:
        return f"double, {answer}"
    if no_double > dp:  # better than the double's best: playing on for the gammon
        return f"too good to double, {answer}"
    return f"no double, {answer}"


def cubeful_rollout(
    agent: Agent,
    state: State,
    trials: int = 1296,
    seed: int = 0,
    variance_reduction: bool = True,
    player: int | None = None,
    stratify: int = 2,
    progress: Callable[[int], None] | None = None,
    truncate: int = 0,
) -> CubefulRollout:
    """Roll `state` of a money game with the cube out `trials` times (see the module docstring); `progress(n)`
    after n more trials end (counting each cube choice's trials)."""
    game = state.game
    rules, cube = game.cube, state.cube
    if rules is None or cube is None:
        raise RolloutError(f"cubeful rollouts need a game with the doubling cube; {game!r} has none")
    if rules.kind != "money":
        raise RolloutError("cubeful rollouts are for money play; match play (match-winning chances) is not supported")
    if truncate:
        raise RolloutError("cubeful rollouts play every trial to the end: truncation is not supported with the cube")
    if trials < 1:
        raise RolloutError(f"trials must be >= 1, got {trials}")
    if stratify not in (0, 1, 2):
        raise RolloutError(f"stratify must be 0, 1 or 2 (chance nodes with quasi-random outcomes), got {stratify}")
    if state.is_terminal():
        raise RolloutError("the game is over: there is nothing to roll out")
    view = start_player(state) if player is None else player
    batched = _has_values(agent, state)
    if not batched and variance_reduction and type(agent).evaluate is Agent.evaluate:
        raise RolloutError(f"agent {agent.name!r} gives no values: roll out without variance reduction")
    agent.reseed(derive_seed(seed, "agent"))
    starts: dict[str, State] = {}
    beaver = False
    if cube.decision == "double":  # the side on roll may double: its two choices, on the same dice
        offer = state.apply(cube_action_named(state, "double"))
        beaver = "beaver" in (offer.action_to_string(a) for a in offer.legal_actions())
        starts[NO_DOUBLE] = state.apply(cube_action_named(state, "roll"))
        starts[DOUBLE_TAKE] = offer.apply(cube_action_named(offer, "take"))
    played_as, played = _own_decisions(agent, state)
    key = next((k for k, s in starts.items() if s.key() == played.key()), None)
    if key is None:  # the agent's choice is none of the forced ones (a drop, a beaver, no cube decision)
        key = "played"
        starts[key] = played
    agent.reseed(derive_seed(seed, "agent"))  # the trials' agent stream whatever its first decisions drew
    began = time.perf_counter()
    results = _run(agent, list(starts.values()), view, trials, cube.value, seed, variance_reduction, stratify,
                   batched, progress)  # fmt: skip
    seconds = time.perf_counter() - began
    by = dict(zip(starts, results, strict=True))
    for r in results:
        r.seconds = seconds
    return CubefulRollout(by[key], played_as, by.get(NO_DOUBLE), by.get(DOUBLE_TAKE), cube.value, beaver)


def _own_decisions(agent: Agent, state: State) -> tuple[str, State]:
    """The agent's own cube decisions at `state` (double, then the taker's answer), in words, and the state after."""
    words = []
    while not state.is_terminal() and state.cube is not None and state.cube.decision is not None:
        a = agent.act(state)
        word = state.action_to_string(a)
        words.append({"roll": NO_DOUBLE, "drop": "pass"}.get(word, word))
        state = state.apply(a)
    return ", ".join(words), state


def _has_values(agent: Agent, state: State) -> bool:
    """Whether the agent gives batched static values for the plays of `state`'s game (one play node is tried)."""
    if type(agent).afterstate_values is Agent.afterstate_values:
        return False
    probe = state
    while not probe.is_terminal():  # down to a checker play: roll, take, first outcome
        if probe.is_chance():
            probe = probe.apply(probe.chance_outcomes()[0][0])
        elif probe.cube is not None and probe.cube.decision is not None:
            probe = probe.apply(cube_action_named(probe, "roll" if probe.cube.decision == "double" else "take"))
        else:
            break
    if probe.is_terminal():
        return True
    batch = state.game.afterstate_batch([probe])
    return agent.afterstate_values(batch, np.full(len(batch), probe.current_player)) is not None


def _run(
    agent: Agent,
    states: Sequence[State],
    view: int,
    trials: int,
    cube0: int,
    seed: int,
    variance_reduction: bool,
    stratify: int,
    batched: bool,
    progress: Callable[[int], None] | None,
) -> list[RolloutResult]:
    """Every start's `trials` trials in one lockstep batch (trial i of each start on the same dice)."""
    greedy = batched and agent.plays_afterstate_values()
    jacoby = bool(states[0].game.cube.jacoby) if states[0].game.cube is not None else False
    t = Trials(states, [view] * len(states), trials, 1, seed)
    live = list(range(len(t.state)))
    while live:
        chance, plays = [], []
        for i in live:
            s = t.state[i]
            if s.is_terminal():
                t.final[i, 0] = s.returns()[t.view[i]] / cube0 - t.luck[i, 0]
            elif s.is_chance():
                chance.append(i)
            elif s.cube is not None and s.cube.decision is not None:
                t.state[i] = s.apply(agent.act(s))  # the agent's cube action: no ply, no chance
            else:
                plays.append(i)
        if plays:
            _play(agent, t, plays, greedy)
        if chance:
            _roll(agent, t, chance, cube0, variance_reduction, batched, greedy, jacoby, stratify, seed)
        before = len(live)
        live = [i for i in live if np.isnan(t.final[i, 0])]
        if progress is not None and before > len(live):
            progress(before - len(live))
    out = []
    for k in range(len(states)):
        rows = slice(k * trials, (k + 1) * trials)
        out.append(RolloutResult(t.final[rows], view, variance_reduction, 0, seed, stratify, t.plies[rows],
                                 0.0, t.luck[rows]))  # fmt: skip
    return out


def _play(agent: Agent, t: Trials, rows: list[int], greedy: bool) -> None:
    """Trials at a checker play: the agent's best afterstate by its static values (0-ply), else its turn by `act`."""
    if greedy:
        nodes = [t.state[i] for i in rows]
        batch = nodes[0].game.afterstate_batch(nodes)
        players = np.array([nodes[k].current_player for k in batch.node.tolist()], dtype=np.int64)
        values = np.asarray(agent.afterstate_values(batch, players), dtype=np.float64)
        for i, j in zip(rows, first_best(values[:, 0], batch.node, len(nodes)).tolist(), strict=True):
            t.state[i] = batch.state(j)
            t.plies[i] += 1
        return
    for i in rows:
        t.state[i] = play_turn(agent, t.state[i])
        t.plies[i] += 1


def _roll(
    agent: Agent,
    t: Trials,
    rows: list[int],
    cube0: int,
    variance_reduction: bool,
    batched: bool,
    greedy: bool,
    jacoby: bool,
    stratify: int,
    seed: int,
) -> None:
    """Trials at a roll: the outcome drawn (quasi-random at first), its luck at the cube's stake taken off, and (0-ply,
    variance reduction) the play made from the same batch."""
    valued: list[tuple[np.ndarray | None, BestPlays | None]] = [(None, None)] * len(rows)
    if variance_reduction:
        nodes = [t.state[i] for i in rows]
        valued = _stakes(agent, nodes, [t.view[i] for i in rows], batched, jacoby)
    for i, (stakes, afters) in zip(rows, valued, strict=True):
        node = t.state[i]
        outcomes = node.chance_outcomes()
        k = draw_outcome(t, i, outcomes, stratify, seed)
        if stakes is not None:
            # The stake is fixed before the roll: the scaled term keeps its mean of zero (see the module docstring).
            t.luck[i, 0] += node.cube.value / cube0 * float(stakes[k] - weighted_mean(stakes, outcomes))
            if greedy and afters is not None:
                t.state[i] = afters[k]
                t.plies[i] += 1
                continue
        t.state[i] = node.apply(outcomes[k][0])


def _stakes(
    agent: Agent, nodes: list[State], views: list[int], batched: bool, jacoby: bool
) -> list[tuple[np.ndarray | None, BestPlays | None]]:
    """Per chance node: each outcome's value per unit of the cube for its side in `views` (the mover's best play by
    the agent's static values; P(win) - P(lose) while the Jacoby rule leaves gammons out) and, batched, the
    afterstate of that play; (None, None) where an outcome leads to no decision (no luck taken there)."""
    if batched and len(nodes) > CHUNK:
        chunks = (slice(lo, lo + CHUNK) for lo in range(0, len(nodes), CHUNK))
        return [e for c in chunks for e in _stakes(agent, nodes[c], views[c], batched, jacoby)]
    if not batched:
        return [(_evaluated_stakes(agent, n, w), None) for n, w in zip(nodes, views, strict=True)]
    game: Game = nodes[0].game
    try:
        rolled = game.roll_batch(nodes)
    except NoDecisionError:
        if len(nodes) == 1:
            return [(None, None)]
        return [e for n, w in zip(nodes, views, strict=True) for e in _stakes(agent, [n], [w], batched, jacoby)]
    batch = rolled.afterstates
    d = len(rolled.owner)
    values = np.asarray(agent.afterstate_values(batch, rolled.player[batch.node]), dtype=np.float64)  # [M, w]
    best = first_best(values[:, 0], batch.node, d)  # [D] the mover's play (its highest equity)
    v = values[best, 0]
    m = (values.shape[1] - 1) // 2
    if m and not np.isnan(values[:, 1 : 2 * m + 1]).any():
        wins = values[best, 1] - values[best, 1 + m]  # P(win) - P(lose): the points while gammons do not count
        unturned = np.array([jacoby and nodes[o].cube.value == 1 for o in rolled.owner.tolist()])
        v = np.where(unturned, wins, v)
    v = np.where(rolled.player == np.asarray(views)[rolled.owner], v, -v)  # [D] for each node's side
    starts = np.searchsorted(rolled.owner, np.arange(len(nodes)))
    out: list[tuple[np.ndarray | None, BestPlays | None]] = []
    for n, lo in enumerate(starts.tolist()):
        hi = int(starts[n + 1]) if n + 1 < len(nodes) else d
        out.append((v[lo:hi], BestPlays(batch, best[lo:hi])))
    return out


def _evaluated_stakes(agent: Agent, node: State, view: int) -> np.ndarray | None:
    """Each outcome's value for `view` by `evaluate_many` of its decision node (an agent without static values)."""
    children = [node.apply(o) for o, _ in node.chance_outcomes()]
    if any(c.current_player not in (0, 1) for c in children):
        return None
    out = np.empty(len(children))
    for k, (c, ev) in enumerate(zip(children, agent.evaluate_many(children), strict=True)):
        if ev is None or ev.value is None:
            raise RolloutError(f"agent {agent.name!r} gave no value for {c!r}")
        out[k] = ev.value if c.current_player == view else -ev.value
    return out


__all__ = [
    "DOUBLE_PASS",
    "DOUBLE_TAKE",
    "NO_DOUBLE",
    "CubefulRollout",
    "cubeful_rollout",
    "proper_cube_action",
]
