"""Negamax alpha-beta with iterative deepening and a transposition table: `alphabeta:depth=N`.

Game-agnostic: it uses only the State interface, `game.heuristic(state)` at the leaves (from
the view of the player to move; 0 if the game has none) and, when the game offers it,
`game.move_priority(state, action) -> number` to try promising actions first (checkers ranks
jumps, then crowning steps, above quiet moves: "captures first").

- Values are from the view of the player to move at each node. A turn may hold several
  decisions by one player (a multi-jump), so the sign flips only when the mover changes, and a
  continuation by the same player costs no depth: depth counts turns, not decisions.
- Terminal states score their payoff (scaled to [-1, 1] by `game.max_payoff`), a little less the
  further they are from the root, so the search prefers the quickest win and the slowest loss.
- Chance nodes (backgammon) are averaged over their outcomes, without pruning.
- The transposition table is keyed on `state.key()` and holds (depth, value, bound, best action);
  the best action of the previous iteration is searched first.
- Root actions are shuffled by the agent's seeded generator before ordering, so among equally
  good moves the choice is random but reproducible. With `time=S` the search deepens until S
  seconds have passed and plays the deepest completed iteration's move (not reproducible).
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

from games import Game, State
from games.agent import Agent, AgentSpecError, Evaluation, Number, check_options, is_cube_decision

EXACT, LOWER, UPPER = 0, 1, 2
INF = math.inf
PLY_PENALTY = 1e-4  # a terminal payoff shrinks by this much per decision from the root
DECIDED = 0.95  # |value| above this is a forced result (heuristics should stay within 0.9)


@dataclass
class AlphaBetaConfig:
    """Search settings for `AlphaBetaAgent`."""

    depth: int | None = 4
    """Deepest iteration, in turns; None: no limit (then `time` must be set)."""
    time: float | None = None
    """Seconds per move for iterative deepening; None: search to `depth` every move."""
    max_table: int = 2_000_000
    """Transposition-table entries kept before it is cleared."""


class _Timeout(Exception):
    pass


class AlphaBetaAgent(Agent):
    """Negamax alpha-beta over any deterministic (or chance-averaged) game."""

    kind = "alphabeta"
    option_types: dict[str, Any] = {"depth": Number(int, low=1), "time": Number(float, above=0)}

    def __init__(self, game: Game, config: AlphaBetaConfig | None = None, seed: int | None = None):
        self.game = game
        self.config = config or AlphaBetaConfig()
        if self.config.depth is None and self.config.time is None:
            raise ValueError("alpha-beta needs a depth or a time limit")
        if self.config.depth is not None and self.config.depth < 1:
            raise ValueError(f"alpha-beta depth must be >= 1, got {self.config.depth}")
        if self.config.time is not None and self.config.time <= 0:
            raise ValueError(f"alpha-beta time must be > 0 seconds, got {self.config.time}")
        self.rng = random.Random(seed)
        self.table: dict[Hashable, tuple[int, float, int, int | None]] = {}
        self.nodes = 0
        self.depth_reached = 0
        self._priority: Callable[[State, int], float] | None = game.move_priority if game.has_move_priority else None
        self._heuristic: Callable[[State], float] | None = game.heuristic
        self._scale = 1.0 / game.max_payoff
        self._deadline = INF

    # --- leaves ---

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> AlphaBetaAgent:
        """`alphabeta:depth=N` and `alphabeta:time=S` (both: deepen to N within S seconds)."""
        opts = check_options("alphabeta", arg, options, cls.option_types)
        depth = opts.get("depth", None if "time" in opts else 4)
        try:
            return cls(game, AlphaBetaConfig(depth=depth, time=opts.get("time")), seed)
        except ValueError as e:
            raise AgentSpecError(f"agent 'alphabeta': {e}") from None

    def _leaf(self, state: State) -> float:
        if self._heuristic is None:
            return 0.0
        try:
            return self._heuristic(state) * self._scale
        except NotImplementedError:
            self._heuristic = None
            return 0.0

    def _ordered(self, state: State, first: int | None) -> list[int]:
        actions = state.legal_actions()
        prio = self._priority
        if prio is not None and len(actions) > 1:
            actions.sort(key=lambda a: -prio(state, a))
        if first is not None and first in actions:
            actions.remove(first)
            actions.insert(0, first)
        return actions

    # --- search ---

    def _child_value(self, child: State, player: int, depth: int, alpha: float, beta: float, ply: int) -> float:
        """Value of `child` for `player`, who just acted; `depth` is the parent's remaining depth."""
        if child.is_terminal():
            r = child.returns()[player] * self._scale
            return r * (1.0 - PLY_PENALTY * ply)
        if child.is_chance():
            return sum(
                p * self._child_value(child.apply(o), player, depth, -INF, INF, ply) for o, p in child.chance_outcomes()
            )
        if child.current_player == player:
            return self._negamax(child, depth, alpha, beta, ply)
        return -self._negamax(child, depth - 1, -beta, -alpha, ply)

    def _negamax(self, state: State, depth: int, alpha: float, beta: float, ply: int) -> float:
        """Value of decision node `state` from its mover's view, searching `depth` more turns."""
        self.nodes += 1
        if self.nodes & 1023 == 0 and time.perf_counter() > self._deadline:
            raise _Timeout
        if depth <= 0:
            return self._leaf(state)
        key = state.key()
        entry = self.table.get(key)
        first = None
        if entry is not None:
            e_depth, e_value, e_flag, first = entry
            if e_depth >= depth:
                if e_flag == EXACT:
                    return e_value
                if e_flag == LOWER and e_value >= beta:
                    return e_value
                if e_flag == UPPER and e_value <= alpha:
                    return e_value
        player = state.current_player
        alpha0 = alpha
        best, best_action = -INF, None
        for a in self._ordered(state, first):
            v = self._child_value(state.apply(a), player, depth, alpha, beta, ply + 1)
            if v > best:
                best, best_action = v, a
                if v > alpha:
                    alpha = v
                    if alpha >= beta:
                        break
        flag = UPPER if best <= alpha0 else LOWER if best >= beta else EXACT
        if len(self.table) >= self.config.max_table:
            self.table.clear()
        self.table[key] = (depth, best, flag, best_action)
        return best

    def _root(self, state: State, depth: int, order: list[int]) -> tuple[int, float, list[tuple[int, float]]]:
        """(best action, its value, [(action, value or bound)]) of a full-window root search."""
        player = state.current_player
        alpha = -INF
        best, best_action = -INF, order[0]
        scores = []
        for a in order:
            v = self._child_value(state.apply(a), player, depth, alpha, INF, 1)
            scores.append((a, v))
            if v > best:
                best, best_action = v, a
                alpha = max(alpha, v)
        self.table[state.key()] = (depth, best, EXACT, best_action)
        return best_action, best, scores

    def search(self, state: State) -> dict[str, Any]:
        """Iterative deepening from `state`: {"action", "value", "depth", "nodes", "top"}."""
        if state.is_terminal() or state.is_chance():
            raise ValueError("alpha-beta searches decision nodes only")
        self.table.clear()
        self.nodes = 0
        cfg = self.config
        start = time.perf_counter()
        self._deadline = INF
        order = state.legal_actions()
        self.rng.shuffle(order)
        prio = self._priority
        if prio is not None:
            order.sort(key=lambda a: -prio(state, a))
        result: dict[str, Any] = {}
        max_depth = cfg.depth if cfg.depth is not None else 10_000
        depth = 1
        while depth <= max_depth:
            if cfg.time is not None and depth > 1:
                self._deadline = start + cfg.time
            try:
                action, value, scores = self._root(state, depth, order)
            except _Timeout:
                break
            top = sorted(scores, key=lambda av: -av[1])
            result = {"action": action, "value": value, "depth": depth, "top": top}
            order = [action] + [a for a in order if a != action]
            self.depth_reached = depth
            if abs(value) > DECIDED:
                break  # a forced win or loss: a deeper search cannot change it
            if cfg.time is not None and time.perf_counter() - start > cfg.time:
                break
            depth += 1
        self._deadline = INF
        result["nodes"] = self.nodes
        result["seconds"] = time.perf_counter() - start
        return result

    def act(self, state: State) -> int:
        """The best action found."""
        if is_cube_decision(state):  # cube decisions: the simple policy (the search has no cube model)
            return self.cube_action(state)
        legal = state.legal_actions()
        if len(legal) == 1:
            return legal[0]
        return self.search(state)["action"]

    def evaluate(self, state: State) -> Evaluation:
        """The searched value (mover's view, payoff units), each root action's value or bound, depth and nodes."""
        r = self.search(state)
        scale = self.game.max_payoff
        top = tuple((a, v * scale) for a, v in r["top"])
        return Evaluation(value=r["value"] * scale, top=top, unit="value", depth=r["depth"], nodes=r["nodes"])
