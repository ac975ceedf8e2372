"""Rollouts: a position's value as the mean of many games played out by an agent, with gnubg's variance reduction.

`rollout(agent, state, trials, ...)` plays `trials` games from `state`, the agent choosing both sides' plays,
and scores each from one fixed side's view (`player`: by default the side to move, or to roll, at `state`).
A trial's value is a vector [1 + 2m] (m = round(max_payoff)): the equity (payoff units: backgammon points,
cubeless), then P(payoff >= k) and P(payoff <= -k), k = 1..m (backgammon: win, gammon, backgammon, then the
same three losses). The result is their mean with its standard error.

- **Variance reduction** (gnubg's): at every chance node of a trial the evaluator values each outcome (the
  mover's best play after it, seen from `player`'s side) and the trial gives back the roll's *luck*: the
  value of the outcome that came minus the probability-weighted mean over all of them. Each luck term has
  mean zero whatever came before, so the estimator stays unbiased; the closer the evaluator is to the truth,
  the less variance is left (a perfect evaluator makes every trial the exact value).
- **Quasi-random dice**: the first `stratify` (0, 1 or 2) chance nodes of the trials are stratified, as
  gnubg's rotation of the dice: trial i's first outcome comes from stratum i mod K of [0, 1) (K: the
  outcomes' common denominator, 36 for backgammon's rolls, so every 36 trials have each roll exactly once, a
  non-double as its two orders), its second from stratum (i // K + i) mod K' (every K trials have K distinct
  second rolls, every K·K' trials each pair once); strata are shuffled by the seed and the point within one is
  uniform, so any distribution stays unbiased. Later outcomes are pseudo-random, from `derive_seed(seed, trial)`.
- **Truncation**: `truncate=T` stops a trial after T plies (plays, both sides counted) and scores it by the
  evaluator there: at the next roll, the mean over its outcomes (the luck's baseline, so it costs nothing more).

The trials advance in lockstep. Where the agent has batched static values (`Agent.afterstate_values`: td),
one `Game.roll_batch` holds every outcome's plays of every live trial and one call values them all; an
agent that plays by those values (`plays_afterstate_values`: td at 0-ply) plays from the same batch, so the
variance reduction is nearly free. An agent that searches (td at ply 1 or 2) plays by `act`, and its static
values still give the luck and the truncated values: 21 searches a roll would cost 21 times the play, and the
estimator stays unbiased whatever the evaluator (a worse one only reduces less variance). An agent without static
values plays by `act` and (with variance reduction or truncation) values each outcome's decision node by
`evaluate_many` (equity only: no probabilities then).
The standard error is the trials' sample s.e., as gnubg reports it (stratified dice make it a little
conservative). Games with the doubling cube are refused: rollouts here are cubeless (money play with the cube:
mcts/cubeful_rollout.py, which reuses these trials, dice and helpers).
"""

from __future__ import annotations

import functools
import math
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from games.agent import Agent
from games.base import Afterstates, Game, NoDecisionError, State, derive_seed

CHUNK = (
    32  # chance nodes valued in one batch (backgammon: ~13,000 afterstates; larger batches cost more in page faults)
)
MAX_STRATA = 1296  # the largest common denominator of a node's outcome probabilities stratified exactly


class RolloutError(ValueError):
    """A rollout that cannot be made: a cube game, bad settings, an agent that cannot value positions."""


@dataclass
class RolloutResult:
    """A rollout's trials: each trial's value vector for `player`, and how they were made."""

    values: np.ndarray  # [N, 1 + 2m]: equity, P(payoff >= k), P(payoff <= -k), k = 1..m (NaN: not known)
    player: int  # the side whose view the values take
    variance_reduction: bool
    truncate: int  # 0: every trial played to the end
    seed: int
    stratify: int
    plies: np.ndarray  # [N] plies each trial played
    seconds: float = 0.0
    luck: np.ndarray | None = None  # [N, 1 + 2m] the luck each trial gave back (values + luck: the plain results)

    @property
    def trials(self) -> int:
        """How many trials were played."""
        return len(self.values)

    @property
    def mean(self) -> np.ndarray:
        """[1 + 2m] the mean of the trials' vectors."""
        return self.values.mean(axis=0)

    @property
    def se(self) -> np.ndarray:
        """[1 + 2m] the standard error of `mean` (sample standard deviation / sqrt(trials); 0 for one trial)."""
        if self.trials < 2:
            return np.zeros(self.values.shape[1])
        return self.values.std(axis=0, ddof=1) / math.sqrt(self.trials)

    @property
    def equity(self) -> float:
        """The mean equity for `player`."""
        return float(self.mean[0])

    @property
    def equity_se(self) -> float:
        """The standard error of `equity`."""
        return float(self.se[0])

    def probabilities(self) -> dict[str, tuple[float, float]] | None:
        """{"win": (p, s.e.), "win 2": ..., "lose 2": ...}: P(payoff >= k) and P(payoff <= -k) for `player`, k >= 1
        (backgammon names k = 2, 3 gammon and backgammon); None where the evaluator gave no probabilities."""
        mean, se = self.mean, self.se
        if np.isnan(mean[1:]).any() or len(mean) < 3:
            return None
        m = (len(mean) - 1) // 2
        out = {}
        for k in range(1, m + 1):
            out[level_name("win", k, m)] = (float(mean[k]), float(se[k]))
        for k in range(1, m + 1):
            out[level_name("lose", k, m)] = (float(mean[m + k]), float(se[m + k]))
        return out

    def to_json(self) -> dict[str, Any]:
        """The summary and every trial's equity, JSON-able."""
        return {
            "trials": self.trials,
            "player": self.player,
            "equity": self.equity,
            "equity_se": self.equity_se,
            "probabilities": {k: {"p": p, "se": s} for k, (p, s) in (self.probabilities() or {}).items()} or None,
            "variance_reduction": self.variance_reduction,
            "truncate": self.truncate,
            "stratify": self.stratify,
            "seed": self.seed,
            "mean_plies": float(self.plies.mean()) if self.trials else 0.0,
            "seconds": self.seconds,
            "trial_equities": self.values[:, 0].tolist(),
        }


def level_name(side: str, k: int, m: int) -> str:
    """'win', 'win gammon', 'win backgammon' for backgammon's m = 3; 'win 2', ... beyond."""
    if k == 1:
        return side
    names = {2: "gammon", 3: "backgammon"} if m == 3 else {}
    return f"{side} {names.get(k, k)}"


def value_width(game: Game) -> int:
    """1 + 2m, m = round(max_payoff): the length of a trial's value vector."""
    return 1 + 2 * max(1, round(game.max_payoff))


def flip(v: np.ndarray) -> np.ndarray:
    """Value vectors [..., 1 + 2m] seen by the other player: the equity negated, wins and losses swapped."""
    m = (v.shape[-1] - 1) // 2
    return np.concatenate([-v[..., :1], v[..., 1 + m :], v[..., 1 : 1 + m]], axis=-1)


def terminal_vector(state: State, player: int, width: int) -> np.ndarray:
    """The value vector [width] of a finished game for `player`: its payoff and the indicators of its levels."""
    payoff = float(state.returns()[player])
    ks = np.arange(1, (width - 1) // 2 + 1)
    return np.concatenate([[payoff], payoff >= ks - 1e-9, payoff <= -ks + 1e-9]).astype(np.float64)


def strata(outcomes: Sequence[tuple[int, float]]) -> int:
    """K: the outcomes' common probability denominator (36 for backgammon's rolls), or 36 where it is larger."""
    return _strata(tuple(p for _, p in outcomes))


@functools.lru_cache(maxsize=256)
def _strata(probs: tuple[float, ...]) -> int:
    k = 1
    for p in probs:
        k = math.lcm(k, Fraction(p).limit_denominator(MAX_STRATA).denominator)
        if k > MAX_STRATA:
            return 36
    return k


def pick(outcomes: Sequence[tuple[int, float]], u: float) -> int:
    """The index of the outcome whose stretch of the cumulative probability holds u in [0, 1)."""
    acc = 0.0
    for i, (_, p) in enumerate(outcomes):
        acc += p
        if u < acc:
            return i
    return len(outcomes) - 1


def first_best(values: np.ndarray, node: np.ndarray, nodes: int) -> np.ndarray:
    """The first row of highest value [D] of each node of a batch whose rows [M] are grouped by node."""
    starts = np.searchsorted(node, np.arange(nodes))  # [D] each node's first row
    best = np.maximum.reduceat(values, starts)  # [D]
    top = np.flatnonzero(values >= best[node])
    _, first = np.unique(node[top], return_index=True)
    return top[first]


def start_player(state: State) -> int:
    """The side to move at `state`, or to roll at a chance node (the one who moves after every outcome); else 0."""
    if state.current_player in (0, 1):
        return state.current_player
    if state.is_chance():
        movers = {state.apply(o).current_player for o, _ in state.chance_outcomes()}
        if len(movers) == 1 and (p := movers.pop()) in (0, 1):
            return p
    return 0


class Trials:
    """The live trials' states, luck sums, plies and random streams (one row per trial)."""

    def __init__(self, states: Sequence[State], views: Sequence[int], trials: int, width: int, seed: int):
        n = len(states) * trials
        self.state = [s for s in states for _ in range(trials)]
        self.view = [v for v in views for _ in range(trials)]  # each trial's side
        self.index = [i for _ in states for i in range(trials)]  # each trial's number within its position's
        self.luck = np.zeros((n, width))  # [N, 1 + 2m] Σ luck, from the trial's side's view
        self.final = np.full((n, width), np.nan)  # [N, 1 + 2m]
        self.plies = np.zeros(n, dtype=np.int64)
        self.chances = np.zeros(n, dtype=np.int64)  # chance nodes passed
        self.first_k = np.ones(n, dtype=np.int64)  # K of each trial's first chance node
        # The same dice streams for every position (common random numbers: candidate plays compared on equal dice).
        self.rng = [random.Random(derive_seed(seed, "rollout", i)) for i in self.index]


def rollout(
    agent: Agent,
    state: State,
    trials: int = 1296,
    truncate: int = 0,
    seed: int = 0,
    variance_reduction: bool = True,
    player: int | None = None,
    stratify: int = 2,
    progress: Callable[[int], None] | None = None,
) -> RolloutResult:
    """Roll `state` out `trials` times with `agent` playing both sides (see the module docstring)."""
    return rollout_many(agent, [state], trials, truncate, seed, variance_reduction, player, stratify, progress)[0]


def rollout_many(
    agent: Agent,
    states: Sequence[State],
    trials: int = 1296,
    truncate: int = 0,
    seed: int = 0,
    variance_reduction: bool = True,
    player: int | None = None,
    stratify: int = 2,
    progress: Callable[[int], None] | None = None,
) -> list[RolloutResult]:
    """Roll out each of `states` (one game's positions) `trials` times, all trials in one lockstep batch, with the
    same dice for every position; `player` None: each from its own side to move (`start_player`)."""
    if not states:
        return []
    game = states[0].game
    if game.cube is not None or any(s.cube is not None for s in states):
        raise RolloutError(
            f"rollouts are cubeless: {game!r} has the doubling cube; roll out the game without it (or cubeful_rollout)"
        )
    if trials < 1:
        raise RolloutError(f"trials must be >= 1, got {trials}")
    if truncate < 0:
        raise RolloutError(f"truncate must be >= 0 (0: play to the end), got {truncate}")
    if stratify not in (0, 1, 2):
        raise RolloutError(f"stratify must be 0, 1 or 2 (chance nodes with quasi-random outcomes), got {stratify}")
    views = [start_player(s) if player is None else player for s in states]
    width = value_width(game)
    batched = _has_values(agent, states[0])
    greedy = batched and agent.plays_afterstate_values()
    if not batched and (variance_reduction or truncate) and type(agent).evaluate is Agent.evaluate:
        raise RolloutError(f"agent {agent.name!r} gives no values: roll out without variance reduction or truncation")
    agent.reseed(derive_seed(seed, "agent"))
    began = time.perf_counter()
    t = Trials(states, views, trials, width, seed)
    live = list(range(len(t.state)))
    while live:
        chance, decide = [], []
        for i in live:
            s = t.state[i]
            if s.is_terminal():
                t.final[i] = terminal_vector(s, t.view[i], width) - t.luck[i]
            elif s.is_chance():
                chance.append(i)
            else:
                decide.append(i)
        if decide:
            _decide(agent, t, decide, width, truncate, batched, greedy)
        if chance:
            _roll(agent, t, chance, width, truncate, variance_reduction, batched, greedy, stratify, seed)
        before = len(live)
        live = [i for i in live if np.isnan(t.final[i, 0])]
        if progress is not None and before > len(live):
            progress(before - len(live))
    seconds = time.perf_counter() - began
    out = []
    for k, view in enumerate(views):
        rows = slice(k * trials, (k + 1) * trials)
        out.append(RolloutResult(t.final[rows], view, variance_reduction, truncate, seed, stratify, t.plies[rows],
                                 seconds, t.luck[rows]))  # fmt: skip
    return out


def _has_values(agent: Agent, state: State) -> bool:
    """Whether the agent gives batched static values (`afterstate_values` not None) for the game of `state`."""
    if type(agent).afterstate_values is Agent.afterstate_values:
        return False
    probe = state
    while not probe.is_terminal() and probe.is_chance():  # a decision node to make a batch from
        probe = probe.apply(probe.chance_outcomes()[0][0])
    if probe.is_terminal():
        return True
    batch = state.game.afterstate_batch([probe])
    return agent.afterstate_values(batch, np.full(len(batch), probe.current_player)) is not None


def _static_values(agent: Agent, batch: Afterstates, players: np.ndarray, width: int) -> np.ndarray:
    """The agent's values [M, width] of each row for its maker; NaN probabilities where it gives none."""
    v = np.asarray(agent.afterstate_values(batch, players), dtype=np.float64)  # [M, 1 + 2m] or [M, 1]
    if v.shape[1] == width:
        return v
    out = np.full((len(v), width), np.nan)
    out[:, 0] = v[:, 0]
    return out


def _decide(agent: Agent, t: Trials, rows: list[int], width: int, truncate: int, batched: bool, greedy: bool) -> None:
    """Trials at a decision node (the start, a game without chance, after a roll the agent plays itself): play
    the agent's turn, or score a truncated trial by the evaluator's value of the node."""
    stop = [i for i in rows if truncate and t.plies[i] >= truncate]
    play = [i for i in rows if not (truncate and t.plies[i] >= truncate)]
    if stop:
        values = _node_values(agent, [t.state[i] for i in stop], [t.view[i] for i in stop], width, batched)
        for i, v in zip(stop, values, strict=True):
            t.final[i] = v[0] - t.luck[i]
    if play and greedy:
        nodes = [t.state[i] for i in play]
        batch = nodes[0].game.afterstate_batch(nodes)
        players = np.array([nodes[k].current_player for k in batch.node.tolist()], dtype=np.int64)
        best = first_best(_static_values(agent, batch, players, width)[:, 0], batch.node, len(nodes))
        for i, j in zip(play, best.tolist(), strict=True):
            t.state[i] = batch.state(j)
            t.plies[i] += 1
    elif play:
        for i in play:
            t.state[i] = play_turn(agent, t.state[i])
            t.plies[i] += 1


def play_turn(agent: Agent, state: State) -> State:
    """The state after the agent's whole turn from decision node `state` (a turn may take several decisions)."""
    mover = state.current_player
    while state.current_player == mover:
        state = state.apply(agent.act(state))
    return state


def _node_values(
    agent: Agent, nodes: Sequence[State], views: Sequence[int], width: int, batched: bool
) -> list[tuple[np.ndarray, State | None]]:
    """Each decision node's value vector for its side in `views` (its mover's best play) and, batched, that play's
    afterstate."""
    if batched:
        batch = nodes[0].game.afterstate_batch(nodes)
        players = np.array([nodes[k].current_player for k in batch.node.tolist()], dtype=np.int64)
        values = _static_values(agent, batch, players, width)
        best = first_best(values[:, 0], batch.node, len(nodes))
        out = []
        for node, view, j in zip(nodes, views, best.tolist(), strict=True):
            v = values[j] if node.current_player == view else flip(values[j])
            out.append((v, batch.state(j)))
        return out
    out = []
    for node, view, ev in zip(nodes, views, agent.evaluate_many(list(nodes)), strict=True):
        if ev is None or ev.value is None:
            raise RolloutError(f"agent {agent.name!r} gave no value for {node!r}")
        v = np.full(width, np.nan)
        v[0] = ev.value if node.current_player == view else -ev.value
        out.append((v, None))
    return out


def _roll(
    agent: Agent,
    t: Trials,
    rows: list[int],
    width: int,
    truncate: int,
    variance_reduction: bool,
    batched: bool,
    greedy: bool,
    stratify: int,
    seed: int,
) -> None:
    """Trials at a chance node: the outcome drawn (quasi-random at first), its luck taken off, the play made (batched:
    from the same batch); a truncated trial is scored by the mean over the outcomes instead."""
    need_all = [i for i in rows if variance_reduction or (truncate and t.plies[i] >= truncate)]
    nodes, views = [t.state[i] for i in need_all], [t.view[i] for i in need_all]
    valued = _roll_values(agent, nodes, views, width, batched) if need_all else []
    per = dict(zip(need_all, valued, strict=True))
    for i in rows:
        node = t.state[i]
        outcomes = node.chance_outcomes()
        entry = per.get(i)
        if entry is not None and truncate and t.plies[i] >= truncate:
            values, _ = entry
            if values is not None:
                t.final[i] = weighted_mean(values, outcomes) - t.luck[i]
                continue
        k = draw_outcome(t, i, outcomes, stratify, seed)
        if entry is not None and entry[0] is not None:
            values, afters = entry
            if variance_reduction:
                t.luck[i] += values[k] - weighted_mean(values, outcomes)
            if greedy and afters is not None:
                t.state[i] = afters[k]
                t.plies[i] += 1
                continue
        t.state[i] = node.apply(outcomes[k][0])  # a decision node the agent plays next (or a game's end)
    if not variance_reduction and greedy:  # the plays alone, from one batch over the rolled decision nodes
        move = [i for i in rows if np.isnan(t.final[i, 0]) and t.state[i].current_player in (0, 1)]
        if move:
            _decide(agent, t, move, width, 0, batched, greedy)


def weighted_mean(values: np.ndarray, outcomes: Sequence[tuple[int, float]]) -> np.ndarray:
    """The probability-weighted mean [width] of the outcomes' value vectors [K, width]."""
    return np.asarray([p for _, p in outcomes]) @ values


def draw_outcome(t: Trials, i: int, outcomes: Sequence[tuple[int, float]], stratify: int, seed: int) -> int:
    """The index of trial i's outcome: from its stratum at the first `stratify` chance nodes, else pseudo-random."""
    level = int(t.chances[i])
    t.chances[i] += 1
    u = t.rng[i].random()
    if level >= stratify:
        return pick(outcomes, u)
    if level == 0:
        t.first_k[i] = strata(outcomes)
    return quasi_random_outcome(outcomes, t.index[i], level, int(t.first_k[i]), u, seed)


def quasi_random_outcome(
    outcomes: Sequence[tuple[int, float]], trial: int, level: int, first_k: int, jitter: float, seed: int
) -> int:
    """The outcome index of `trial` at its `level`-th chance node (0 or 1), stratified across trials.

    Level 0: stratum trial mod K of [0, 1); level 1: stratum (trial // K0 + trial mod K0) mod K, K0 = `first_k`
    (the first node's K): each block of K0 trials sees distinct second strata, every K0·K trials each pair once.
    The strata are shuffled by the seed (so a block cut short leaves out random ones); `jitter` in [0, 1) places
    the point within the stratum (uniform: unbiased for any probabilities; backgammon's 1/36 ones fill whole strata).
    """
    k = strata(outcomes)
    cell = trial % k if level == 0 else (trial // first_k + trial % first_k) % k
    return pick(outcomes, (int(_shuffle(seed, level, k)[cell]) + jitter) / k)


@functools.lru_cache(maxsize=64)
def _shuffle(seed: int, level: int, k: int) -> np.ndarray:
    """The seed's permutation [k] of the strata at `level`."""
    return np.random.default_rng(derive_seed(seed, "strata", level, k)).permutation(k)


class BestPlays:
    """The afterstate of the mover's best play at each outcome of one chance node, made only when asked."""

    def __init__(self, batch: Afterstates, rows: np.ndarray):
        self.batch, self.rows = batch, rows  # rows [K]: the batch row of each outcome's best play

    def __getitem__(self, k: int) -> State:
        return self.batch.state(int(self.rows[k]))


def _roll_values(
    agent: Agent, nodes: list[State], views: list[int], width: int, batched: bool
) -> list[tuple[np.ndarray | None, BestPlays | None]]:
    """Per chance node: every outcome's value vector [K, width] for its side in `views` (None where an outcome leads
    to no decision, so that node gets no luck term) and, batched, the afterstate of the mover's best play at each."""
    if batched and len(nodes) > CHUNK:  # bounded batches: ~21 * 20 rows a node, encoded at once
        chunks = (slice(lo, lo + CHUNK) for lo in range(0, len(nodes), CHUNK))
        return [e for c in chunks for e in _roll_values(agent, nodes[c], views[c], width, batched)]
    if batched:
        game = nodes[0].game
        try:
            rolled = game.roll_batch(nodes)
        except NoDecisionError:
            if len(nodes) == 1:
                return [(None, None)]
            return [e for n, w in zip(nodes, views, strict=True) for e in _roll_values(agent, [n], [w], width, batched)]
        batch = rolled.afterstates
        d = len(rolled.owner)
        values = _static_values(agent, batch, rolled.player[batch.node], width)  # [M, width]
        best = first_best(values[:, 0], batch.node, d)  # [D]
        v = values[best]  # [D, width] for each decision node's mover
        v = np.where((rolled.player == np.asarray(views)[rolled.owner])[:, None], v, flip(v))
        starts = np.searchsorted(rolled.owner, np.arange(len(nodes)))
        out = []
        for n, lo in enumerate(starts.tolist()):
            hi = int(starts[n + 1]) if n + 1 < len(nodes) else d
            out.append((v[lo:hi], BestPlays(batch, best[lo:hi])))
        return out
    out: list[tuple[np.ndarray | None, BestPlays | None]] = []
    children = [[node.apply(o) for o, _ in node.chance_outcomes()] for node in nodes]
    flat = [c for cs in children for c in cs if c.current_player in (0, 1)]
    flat_views = [w for cs, w in zip(children, views, strict=True) for c in cs if c.current_player in (0, 1)]
    valued = iter(_node_values(agent, flat, flat_views, width, False) if flat else [])
    for cs, view in zip(children, views, strict=True):
        if any(c.is_chance() for c in cs):
            for c in cs:
                if c.current_player in (0, 1):
                    next(valued)
            out.append((None, None))
            continue
        rows = [terminal_vector(c, view, width) if c.is_terminal() else next(valued)[0] for c in cs]
        out.append((np.stack(rows), None))
    return out


def roll_values(agent: Agent, chance_nodes: Sequence[State], views: Sequence[int]) -> list[np.ndarray | None]:
    """Each chance node's value vectors [K, 1 + 2m] for its side in `views`, one per outcome in `chance_outcomes()`
    order: the mover's best play there by the agent's static values (batched, as the rollouts' variance reduction
    values them: `Agent.afterstate_values`), else by `evaluate_many` (equity only); None for a node where an
    outcome leads to no decision (no luck is taken there)."""
    if not chance_nodes:
        return []
    width = value_width(chance_nodes[0].game)
    batched = _has_values(agent, chance_nodes[0])
    if not batched and type(agent).evaluate is Agent.evaluate:
        raise RolloutError(f"agent {agent.name!r} gives no values: it cannot value the rolls")
    return [v for v, _ in _roll_values(agent, list(chance_nodes), list(views), width, batched)]


def roll_lucks(
    agent: Agent, chance_nodes: Sequence[State], outcomes: Sequence[int], views: Sequence[int] | None = None
) -> np.ndarray:
    """[N, 1 + 2m] each roll's luck by the agent (gnubg's): the value of the outcome that came, best play, minus the
    probability-weighted mean over every outcome of its chance node, for its side in `views` (default: the player
    who moves after the outcome, the roller); zeros where `roll_values` gives none. Mean zero over the outcome
    whatever the agent (it is centred on the outcome's own distribution), so it can be taken off any result."""
    nodes = list(chance_nodes)
    if views is None:
        views = [start_player(n.apply(o)) for n, o in zip(nodes, outcomes, strict=True)]
    out = np.zeros((len(nodes), value_width(nodes[0].game) if nodes else 1))
    for i, (node, outcome, values) in enumerate(zip(nodes, outcomes, roll_values(agent, nodes, views), strict=True)):
        if values is None:
            continue
        probs = node.chance_outcomes()
        k = [o for o, _ in probs].index(outcome)
        out[i] = values[k] - weighted_mean(values, probs)
    return out


__all__ = [
    "BestPlays",
    "RolloutError",
    "RolloutResult",
    "Trials",
    "draw_outcome",
    "first_best",
    "flip",
    "level_name",
    "pick",
    "play_turn",
    "quasi_random_outcome",
    "roll_lucks",
    "roll_values",
    "rollout",
    "rollout_many",
    "start_player",
    "strata",
    "terminal_vector",
    "value_width",
    "weighted_mean",
]
