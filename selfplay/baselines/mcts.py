"""The `mcts` agent: UCT with random rollouts, e.g. `mcts:sims=400,c=1.4`.

Options: sims (simulations per decision, default 400), c (UCT exploration, default 1.4),
rollouts (random playouts per leaf, default 1), reuse (1: keep the subtree of the position
reached between decisions, default 1; 0: a fresh tree each time), solver (1: MCTS-Solver, default 0).
"""

from __future__ import annotations

import random
from typing import Any

from games import Game, State
from games.agent import Agent, AgentSpecError, Evaluation, Number, check_options, is_cube_decision
from mcts import MCTSConfig, RolloutEvaluator, SearchResult, Tree, search

OPTIONS: dict[str, Any] = {
    "sims": Number(int, low=1), "c": Number(float, low=0), "rollouts": Number(int, low=1),
    "reuse": Number(int, 0, 1), "solver": Number(int, 0, 1),
}  # fmt: skip


class MCTSAgent(Agent):
    """Plays the most visited root action (ties by its seeded generator); reuses its tree between moves."""

    kind = "mcts"
    option_types = OPTIONS
    option_defaults: dict[str, Any] = {"sims": 400, "c": 1.4, "rollouts": 1, "reuse": 1, "solver": 0}

    def __init__(
        self,
        game: Game,
        config: MCTSConfig,
        rollouts: int = 1,
        reuse: bool = True,
        seed: int | None = None,
    ):
        self.game = game
        self.config = config
        self.reuse = reuse
        self.rng = random.Random(seed)
        self.evaluator = RolloutEvaluator(rollouts, seed=self.rng.randrange(2**63))
        self.tree: Tree | None = None
        self.last: SearchResult | None = None

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> MCTSAgent:
        """`mcts:sims=N,c=C,rollouts=R,reuse=0|1,solver=0|1`."""
        opts = {**cls.option_defaults, **check_options("mcts", arg, options, OPTIONS)}
        try:
            config = MCTSConfig(
                num_simulations=opts.get("sims", 400),
                selection="uct",
                c_uct=opts.get("c", 1.4),
                solver=bool(opts.get("solver", 0)),
            )
            return cls(game, config, rollouts=opts.get("rollouts", 1), reuse=bool(opts.get("reuse", 1)), seed=seed)
        except ValueError as e:
            raise AgentSpecError(f"agent 'mcts': {e}") from None

    def reseed(self, seed: int) -> None:
        """Start afresh from `seed`: the agent's and the rollouts' generators, and no kept tree."""
        self.rng = random.Random(seed)
        self.evaluator.rng = random.Random(self.rng.randrange(2**63))
        self.tree = None
        self.last = None

    def _search(self, state: State) -> SearchResult:
        """One search from `state`, on the subtree reached since the last one when reusing."""
        tree = self.tree.find(state, max_depth=8) if self.reuse and self.tree is not None else None
        result = search(state, self.evaluator, self.config, seed=self.rng.randrange(2**63), tree=tree)
        self.tree = result.tree if self.reuse else None
        self.last = result
        return result

    def act(self, state: State) -> int:
        """The most visited action after a search from `state`."""
        if is_cube_decision(state):  # cube decisions: the simple policy (the search has no cube model)
            return self.cube_action(state)
        return self._search(state).select_action(0.0)

    def policy(self, state: State) -> dict[int, float]:
        """The root visit distribution of a search from `state`."""
        result = self._search(state)
        total = sum(result.visits) or 1
        return {a: v / total for a, v in zip(result.actions, result.visits, strict=True)}

    def evaluate(self, state: State) -> Evaluation:
        """The root value (mover's view, payoff units) and the most visited actions, best first."""
        return self._evaluation(self._search(state))

    def act_with_info(self, state: State) -> tuple[int, Evaluation | None]:
        """One search: the most visited action, and the evaluation of that same search."""
        if is_cube_decision(state):
            return self.cube_action(state), None
        result = self._search(state)
        action = result.select_action(0.0)
        return action, self._evaluation(result, action)

    def _evaluation(self, result: SearchResult, chosen: int | None = None) -> Evaluation:
        """The search's evaluation; `chosen` (the action played, where given) leads the actions it ties with."""
        ranked = sorted(result.top(len(result.actions)), key=lambda t: (-t[1], t[0] != chosen))[:5]
        return Evaluation(
            value=result.value * self.game.max_payoff,
            top=tuple((a, float(n)) for a, n, _ in ranked),
            unit="visits",
            q={a: q * self.game.max_payoff for a, _, q in ranked},
            pv=tuple(result.pv()),
            simulations=result.simulations,
        )
