"""The `td:PATH[,ply=1,top=N,cube=janowski|none]` / `td:builtin` agent: the greedy afterstate player of a TD network.

With the doubling cube (money play, matches) it doubles, takes, drops and beavers from the network's
cubeless probabilities through games.backgammon_equity (training/td/cube.py); `cube=none` is the
simple policy instead: never double, always take. Checker play stays cubeless (the best afterstate).
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from games import Game, State, Turn
from games.agent import AgentSpecError, Evaluation, TurnAgent, check_options, cube_action_named, is_cube_decision
from games.backgammon_equity import decision_word, mover_value
from training.td.checkpoint import BUILTIN, BUILTIN_GAME, load_checkpoint
from training.td.cube import cube_analysis
from training.td.heads import Head
from training.td.lookahead import afterstates, best_index, evaluate_afterstates, lookahead_equity
from training.td.network import TDNetwork
from training.threads import single_threaded


class TDAgent(TurnAgent):
    """Plays the afterstate of highest equity (ply=1: after the opponent's best replies); deterministic."""

    kind = "td"

    def __init__(
        self, net: TDNetwork, head: Head, ply: int = 0, top: int = 0, seed: int | None = None, cube: str = "janowski"
    ):
        self.net, self.head, self.ply, self.top, self.cube = net, head, ply, top, cube
        self.rng = random.Random(seed)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> TDAgent:
        """`td:PATH[,ply=1,top=N,cube=janowski|none]` or `td:builtin` (the shipped backgammon network)."""
        opts = check_options("td", arg, options, {"ply": int, "top": int, "cube": str}, needs_arg=True)
        ply, top, cube = opts.get("ply", 0), opts.get("top", 0), opts.get("cube", "janowski")
        if ply not in (0, 1) or top < 0:
            raise AgentSpecError(f"agent 'td': ply must be 0 or 1 and top >= 0, got ply={ply}, top={top}")
        if cube not in CUBE_POLICIES:
            raise AgentSpecError(f"agent 'td': cube must be one of {', '.join(CUBE_POLICIES)}, got {cube!r}")
        if arg == "builtin" and game.name != BUILTIN_GAME:
            raise AgentSpecError(
                f"td:builtin is a {BUILTIN_GAME} network; train one for {game.name} (selfplay train td) and give td:PATH"
            )
        single_threaded()  # a turn's few afterstates: threaded BLAS only adds contention (15x slower 1-ply here)
        return load_agent(arg, game, ply=ply, top=top, seed=seed, cube=cube)  # type: ignore[arg-type]

    def equities(self, state: State) -> tuple[list[Turn], np.ndarray]:
        """Every distinct play and its equity for the mover (0-ply, or 1-ply for the ones looked at; -inf the rest)."""
        mover = state.current_player
        ts = afterstates(state)
        eq, _ = evaluate_afterstates(self.net, self.head, ts, mover)
        if self.ply and len(ts) > 1:
            order = np.argsort(-eq, kind="stable")
            keep = order[: self.top] if self.top else order
            deep = np.full(len(ts), -np.inf)
            for i in keep:
                deep[i] = lookahead_equity(self.net, self.head, ts[i].afterstate, mover)
            eq = deep
        return ts, eq

    def choose(self, state: State) -> tuple[Turn, np.ndarray]:
        """The chosen complete play and every play's equity."""
        ts, eq = self.equities(state)
        return ts[best_index(eq, self.rng)], eq

    def choose_turn(self, state: State) -> Sequence[int]:
        """The actions of the best complete play."""
        turn, _ = self.choose(state)
        return turn.actions

    def cube_action(self, state: State) -> int:
        """Double/roll or take/drop/beaver from the network's cube analysis (cube=none: never double, always take)."""
        if self.cube == "none":
            return super().cube_action(state)
        return cube_action_named(state, decision_word(state, cube_analysis(self.net, self.head, state)))

    def evaluate(self, state: State) -> Evaluation:
        """The best play's equity for the mover, and the plays it looked at ranked by equity (as it plays: ply, top).

        At a cube decision: the cube analysis (Evaluation.cube, for the player on roll) and the
        value of the right cube action for the player deciding.
        """
        if is_cube_decision(state):
            a = cube_analysis(self.net, self.head, state)
            word = decision_word(state, a)
            return Evaluation(
                mover_value(state, a), unit="equity", cube=a.as_dict(), cube_units=a.units, cube_decision=a.decision,
                top=((cube_action_named(state, word), mover_value(state, a)),),
            )  # fmt: skip
        ts, eq = self.equities(state)
        order = [i for i in np.argsort(-eq, kind="stable") if np.isfinite(eq[i])]
        top = tuple((ts[i].actions[0], float(eq[i])) for i in order[:10])
        turns = tuple((tuple(ts[i].actions), float(eq[i])) for i in order)
        return Evaluation(float(eq[order[0]]), top, unit="equity", turns=turns)


CUBE_POLICIES = ("janowski", "none")


def load_agent(
    path: str | Path, game: Game, ply: int = 0, top: int = 0, seed: int | None = None, cube: str = "janowski"
) -> TDAgent:
    """The agent of a td checkpoint ('builtin' = the shipped backgammon network)."""
    path = BUILTIN if str(path) == "builtin" else Path(path)
    net, head, _, _ = load_checkpoint(path, game)
    agent = TDAgent(net, head, ply=ply, top=top, seed=seed, cube=cube)
    agent.checkpoint_path = path  # the arena hashes it into the agent's identity
    return agent
