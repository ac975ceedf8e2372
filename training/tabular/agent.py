"""The `tabular:PATH` agent: the greedy player of a saved table (from `selfplay solve --save` or `train tabular`)."""

from __future__ import annotations

import random

from games import Game, State
from games.agent import Agent, Evaluation, check_options, cubeless_only
from training.tabular.table import Table, load_table

TIE = 1e-9  # values this close to the best count as tied


class TabularAgent(Agent):
    """Plays the greedy action of a table; ties broken by a seeded generator."""

    kind = "tabular"

    def __init__(self, table: Table, seed: int | None = None):
        self.table = table
        self.rng = random.Random(seed)
        self.spec = f"tabular:{table.path}"
        self.checkpoint_path = table.path

    @classmethod
    def unsupported(cls, game: Game) -> str | None:
        """Refuses games with the doubling cube: the table has no cube model (see games.agent.cubeless_only)."""
        return super().unsupported(game) or cubeless_only(game)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> TabularAgent:
        """`tabular:PATH` (no options)."""
        check_options("tabular", arg, options, {}, needs_arg=True)
        return cls(load_table(arg, game), seed)  # type: ignore[arg-type]

    def _best(self, state: State) -> list[int]:
        values = self.table.action_values(state)
        top = max(values.values())
        return [a for a, v in values.items() if v >= top - TIE]

    def act(self, state: State) -> int:
        """A greedy action."""
        return self.rng.choice(self._best(state))

    def policy(self, state: State) -> dict[int, float]:
        """Uniform over the greedy actions."""
        best = self._best(state)
        return {a: 1.0 / len(best) for a in best}

    def evaluate(self, state: State) -> Evaluation:
        """The table's value of `state` and every action's value, best first."""
        top = sorted(self.table.action_values(state).items(), key=lambda kv: (-kv[1], kv[0]))
        return Evaluation(top[0][1], tuple(top), unit="value")
