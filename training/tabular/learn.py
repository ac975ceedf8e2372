"""Model-free tabular learning from games played: MC, TD(0), n-step TD, TD(λ), SARSA, Q-learning.

The learner never looks at the rules' transition probabilities: it plays games (against a
fixed opponent policy, or both sides in self-play) and updates a table from what it saw.
State-value methods (mc, td0, tdn, tdlambda) learn W(b), the value of the *afterstate* b
reached by the learner's own move (Sutton & Barto's tic-tac-toe player), and act greedily on
W(s.apply(a)); terminal afterstates are worth their payoff. Action-value methods (sarsa,
qlearning) learn Q(s, a). Per learner episode (its own moves only; reward R at the end):

    mc        W(b_t) ← W(b_t) + α [G_t − W(b_t)],  G_t = γ^(L-1-t) R             (every visit)
    td0       W(b_t) ← W(b_t) + α [γ W(b_t+1) − W(b_t)]                          (R at the end)
    tdn       W(b_t) ← W(b_t) + α [γ^n W(b_t+n) − W(b_t)]                        (G_t near the end)
    tdlambda  δ = γ W(b_t+1) − W(b_t);  e ← γλe;  e(b_t) += 1;  W ← W + α δ e     (backward view)
    sarsa     Q(s_t,a_t) ← Q(s_t,a_t) + α [γ Q(s_t+1, a_t+1) − Q(s_t,a_t)]
    qlearning Q(s_t,a_t) ← Q(s_t,a_t) + α [γ max_a Q(s_t+1, a) − Q(s_t,a_t)]

Behaviour is ε-greedy (ties broken at random), ε decaying linearly. α = 0 means 1/n, the
sample average of the targets seen by each entry. Every `eval_every` games the greedy policy
is measured exactly (win/draw/loss probabilities as both players against `random` and
`minimax`, and the fraction of positions where its action is optimal by DP).
"""

from __future__ import annotations

import bisect
import contextlib
import json
import random
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from games import CHANCE, TERMINAL, Game
from training import config
from training.run import CpuClock
from training.tabular.dp import named_opponent, solve
from training.tabular.mdp import Policy, build_mdp, outcome_probabilities
from training.tabular.space import MAX_STATES, StateSpace, enumerate_states, lift_index, lift_q

VALUE_METHODS = ("mc", "td0", "tdn", "tdlambda")  # learn afterstate values W(b)
ACTION_METHODS = ("sarsa", "qlearning")  # learn action values Q(s, a)
METHODS = VALUE_METHODS + ACTION_METHODS


@dataclass
class TabularConfig:
    """Hyper-parameters of one model-free run (configs/tabular-tictactoe.toml; CLI flags override)."""

    method: str = "qlearning"
    """mc, td0, tdn, tdlambda, sarsa or qlearning"""
    games: int = 20_000
    """training games"""
    opponent: str = "random"
    """random, minimax, or self (both sides learn from one table); the CLI also takes agent specs"""
    alpha: float = 0.1
    """step size α; 0 means 1/n (sample average per table entry)"""
    gamma: float = 1.0
    """discount γ per own move"""
    epsilon: float = 0.3
    """exploration ε at the first game"""
    epsilon_end: float = 0.01
    """exploration ε after the decay"""
    epsilon_decay: float = 0.5
    """fraction of the games over which ε falls linearly from `epsilon` to `epsilon_end`"""
    n: int = 3
    """tdn: steps before bootstrapping"""
    lam: float = 0.8
    """tdlambda: trace decay λ"""
    init_value: float = 0.0
    """initial table value (0 = a draw; optimistic > 0 explores more)"""
    symmetry: bool = False
    """learn over symmetry classes (one entry for all symmetric positions)"""
    eval_every: int = 1000
    """games between exact evaluations of the greedy policy"""
    seed: int = 0
    """seed of the behaviour policy, the opponent's sampling and chance"""

    def check(self) -> None:
        """ValueError naming the first bad field."""
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; use one of {', '.join(METHODS)}")
        if self.games < 1 or self.eval_every < 1 or self.n < 1:
            raise ValueError("games, eval_every and n must be >= 1")
        for name in ("alpha", "gamma", "epsilon", "epsilon_end", "epsilon_decay", "lam"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TabularConfig:
        """A config from a dict (a TOML table); ValueError for unknown keys."""
        config.check_keys(cls, values, "tabular config")
        return cls(**values)


@dataclass
class TrainResult:
    """A finished run: the greedy table over every position and the learning curve."""

    config: TabularConfig
    space: StateSpace  # the full state space the table indexes
    q: np.ndarray  # [N, A] action values from the mover's view (NaN where illegal)
    curve: list[dict[str, Any]]
    wall_s: float
    reference: dict[str, float]  # the same measurements of the DP-optimal policy (the yardstick)


class Evaluator:
    """Exact measurements of a greedy policy: W/D/L against random and minimax, fraction optimal."""

    def __init__(self, full: StateSpace, reference: np.ndarray):
        self.full = full
        self.mdps = {name: build_mdp(full, named_opponent(full, name)) for name in ("random", "minimax")}
        best = np.nanmax(np.where(np.isnan(reference), -np.inf, reference), axis=1, keepdims=True)
        self.optimal = ~np.isnan(reference) & (reference >= best - 1e-9)  # [N, A]
        self.rows = full.decision_rows

    def __call__(self, q: np.ndarray) -> dict[str, float]:
        """Measurements of the policy greedy on the [N, A] table `q` (first of equal actions)."""
        out: dict[str, float] = {}
        for name, mdp in self.mdps.items():
            choice = mdp.choice_from_q(q)
            sides = [outcome_probabilities(mdp, choice, p) for p in (0, 1)]
            for k in ("win", "draw", "loss"):
                out[f"{name}_{k}"] = float(np.mean([s[k] for s in sides]))
        greedy = np.nanargmax(np.where(np.isnan(q[self.rows]), -np.inf, q[self.rows]), axis=1)  # [S]
        out["optimal_fraction"] = float(self.optimal[self.rows, greedy].mean())
        return out


def train(
    game: Game,
    cfg: TabularConfig,
    opponent: Policy | None = None,
    metrics_path: str | Path | None = None,
    progress: Callable[[int, dict[str, Any] | None], None] | None = None,
    max_states: int = MAX_STATES,
    snapshot: Callable[[int, StateSpace, np.ndarray], None] | None = None,
) -> TrainResult:
    """Learn a table by `cfg.method` from `cfg.games` games; `opponent` overrides `cfg.opponent`'s policy.

    `snapshot(games, full_space, q)` receives the greedy table ([N, A] over the full space) at every measurement.
    """
    cfg.check()
    t_start, clock = time.perf_counter(), CpuClock()
    rng = random.Random(cfg.seed)

    # --- The state space the learner indexes, and how it is measured -------------------------
    full = enumerate_states(game, max_states=max_states)
    space = enumerate_states(game, symmetry=True, max_states=max_states) if cfg.symmetry else full
    gather = lift_index(space, full) if cfg.symmetry else None
    self_play = opponent is None and cfg.opponent == "self"
    # The DP optimum against the same opponent is the yardstick for "fraction optimal".
    reference = solve(game, "value-iteration", opponent or cfg.opponent, gamma=cfg.gamma, full_space=full).q
    if opponent is None and not self_play:
        opponent = named_opponent(space, cfg.opponent)
    evaluate = Evaluator(full, reference)
    reference_metrics = evaluate(reference)

    # --- Tables, as Python lists for speed inside the game loop ------------------------------
    value_method = cfg.method in VALUE_METHODS
    n_rows, n_actions = space.n, game.num_actions
    mover = space.mover.tolist()
    child = space.child.tolist()  # [N][A] next row per action, -1 if illegal
    legal = [[a for a in range(n_actions) if child[r][a] >= 0] for r in range(n_rows)]
    payoff = space.returns.tolist()  # [N][2]
    chance = {r: ([c for c, _ in out], np.cumsum([p for _, p in out]).tolist()) for r, out in space.chance.items()}
    start = space.row(game.initial_state())
    W = [cfg.init_value] * n_rows  # afterstate values (value methods)
    Q = [[cfg.init_value] * n_actions for _ in range(n_rows)]  # action values (action methods)
    visits = [0] * (n_rows * n_actions if not value_method else n_rows)
    opponent_cache: dict[int, tuple[list[int], list[float]]] = {}
    gamma, lam, n_step = cfg.gamma, cfg.lam, cfg.n

    def value(b: int, p: int) -> float:
        """W of afterstate b for player p who moved into it; terminal afterstates are worth the payoff."""
        return payoff[b][p] if mover[b] == TERMINAL else W[b]

    def step_size(entry: int) -> float:
        visits[entry] += 1
        return cfg.alpha if cfg.alpha > 0 else 1.0 / visits[entry]

    def opponent_action(row: int) -> int:
        if row not in opponent_cache:
            dist = opponent(space.states[row])  # type: ignore[misc]
            opponent_cache[row] = (list(dist), np.cumsum(list(dist.values())).tolist())
        acts, cum = opponent_cache[row]
        return acts[min(bisect.bisect_right(cum, rng.random() * cum[-1]), len(acts) - 1)]

    def epsilon(g: int) -> float:
        decay_games = max(1.0, cfg.epsilon_decay * cfg.games)
        return cfg.epsilon + (cfg.epsilon_end - cfg.epsilon) * min(1.0, g / decay_games)

    def greedy_table() -> np.ndarray:
        """[N_full, A] the learner's action values for every position of the full space."""
        if value_method:
            kids = np.maximum(space.child, 0)  # [N, A]
            side = space.mover.clip(0)[:, None]  # [N, 1] the player who moves into each child
            vals = np.where(space.terminal[kids], space.returns[kids, side], np.array(W)[kids])
            q = np.where(space.child >= 0, vals, np.nan)
        else:
            q = np.where(space.child >= 0, np.array(Q), np.nan)
        return lift_q(q, gather) if gather is not None else q

    # --- One online update when the learner p has made a new move (steps[-1] is the newest) ---
    def on_move(steps: list, traces: dict[int, float], p: int) -> None:
        m = cfg.method
        if len(steps) < 2 or m == "mc":
            return
        if m == "td0":
            b = steps[-2]
            W[b] += step_size(b) * (gamma * value(steps[-1], p) - W[b])
        elif m == "tdn" and len(steps) > n_step:
            b = steps[-1 - n_step]
            W[b] += step_size(b) * (gamma**n_step * value(steps[-1], p) - W[b])
        elif m == "tdlambda":
            b = steps[-2]
            td_error = gamma * value(steps[-1], p) - W[b]
            trace_update(traces, b, td_error)
        elif m == "sarsa":
            (s, a), (s2, a2) = steps[-2], steps[-1]
            Q[s][a] += step_size(s * n_actions + a) * (gamma * Q[s2][a2] - Q[s][a])
        elif m == "qlearning":
            (s, a), s2 = steps[-2], steps[-1][0]
            Q[s][a] += step_size(s * n_actions + a) * (gamma * max(Q[s2][x] for x in legal[s2]) - Q[s][a])

    def trace_update(traces: dict[int, float], b: int, td_error: float) -> None:
        """TD(λ) backward view: decay every trace, bump b's, move every traced entry by α δ e."""
        for k in traces:
            traces[k] *= gamma * lam
        traces[b] = traces.get(b, 0.0) + 1.0
        visits[b] += 1
        for k, e in traces.items():
            W[k] += (cfg.alpha if cfg.alpha > 0 else 1.0 / visits[k]) * td_error * e

    # --- The updates that wait for the end of the learner's episode (payoff R) ---------------
    def on_end(steps: list, traces: dict[int, float], p: int, reward: float) -> None:
        m, last = cfg.method, len(steps) - 1
        known = value_method and mover[steps[-1]] == TERMINAL  # own last move ended it: value known
        if m == "mc":
            g = reward
            for b in reversed(steps):
                if mover[b] != TERMINAL:
                    W[b] += step_size(b) * (g - W[b])
                g *= gamma
        elif m == "td0" and not known:
            W[steps[-1]] += step_size(steps[-1]) * (reward - W[steps[-1]])
        elif m == "tdn":
            for t in range(max(0, len(steps) - n_step), len(steps)):
                b = steps[t]
                if mover[b] != TERMINAL:
                    W[b] += step_size(b) * (gamma ** (last - t) * reward - W[b])
        elif m == "tdlambda" and not known:
            trace_update(traces, steps[-1], reward - W[steps[-1]])
        elif m in ACTION_METHODS:
            s, a = steps[-1]
            Q[s][a] += step_size(s * n_actions + a) * (reward - Q[s][a])

    # --- The loop: play, learn, measure ----------------------------------------------------
    curve: list[dict[str, Any]] = []
    with open(metrics_path, "w") if metrics_path else contextlib.nullcontext() as out:

        def measure(g: int) -> dict[str, Any]:
            q = greedy_table()
            row = {"method": cfg.method, "games": g, "epsilon": round(epsilon(g), 6), **evaluate(q)}
            row["wall_s"] = round(time.perf_counter() - t_start, 3)
            row["cpu_s"] = clock.seconds()
            if snapshot:
                snapshot(g, full, q)
            curve.append(row)
            if out:
                out.write(json.dumps(row) + "\n")
                out.flush()
            return row

        measure(0)
        for g in range(cfg.games):
            eps = epsilon(g)
            learners = (0, 1) if self_play else (g % 2,)  # against a fixed opponent: alternate sides
            steps: dict[int, list] = {p: [] for p in learners}  # afterstate rows, or (row, action)
            traces: dict[int, dict[int, float]] = {p: {} for p in learners}
            row = start
            while mover[row] != TERMINAL:
                p = mover[row]
                if p == CHANCE:
                    kids, cum = chance[row]
                    row = kids[min(bisect.bisect_right(cum, rng.random()), len(kids) - 1)]
                    continue
                if p not in learners:
                    row = child[row][opponent_action(row)]
                    continue
                acts = legal[row]
                scores = [value(child[row][a], p) for a in acts] if value_method else [Q[row][a] for a in acts]
                if rng.random() < eps:
                    a = rng.choice(acts)
                else:
                    best = max(scores)
                    a = rng.choice([x for x, s in zip(acts, scores, strict=True) if s == best])
                steps[p].append(child[row][a] if value_method else (row, a))
                on_move(steps[p], traces[p], p)
                row = child[row][a]
            for p in learners:
                if steps[p]:
                    on_end(steps[p], traces[p], p, payoff[row][p])
            done = g + 1
            if done % cfg.eval_every == 0 or done == cfg.games:
                row_metrics = measure(done)
                if progress:
                    progress(1, row_metrics)
            elif progress:
                progress(1, None)
    return TrainResult(cfg, full, greedy_table(), curve, time.perf_counter() - t_start, reference_metrics)


def config_dict(cfg: TabularConfig) -> dict[str, Any]:
    """The config as a plain dict (for config.toml and table metadata)."""
    return asdict(cfg)


def field_docs() -> dict[str, str]:
    """{field: its docstring} for TabularConfig (the CLI's help texts)."""
    return config.field_docs(TabularConfig)
