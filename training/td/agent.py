"""The `td:PATH[,ply=0|1|2,top=N,within=E,top1=N,within1=E,exact=BOOL,cube=janowski|none]` / `td:builtin` agent.

The greedy afterstate player of a TD network, searching 0, 1 or 2 plies with gnubg-style move
filters (training/td/search.py): `top`/`within` prune after 0-ply (ply 1 defaults: every play;
ply 2: 8 within 0.16), `top1`/`within1` after 1-ply (ply 2: 2 within 0.04); `exact=true` uses the
game's exact values where it has them (backgammon: the one-sided bear-off database). A checkpoint may carry
`play_defaults` (the shipped network's search setting), which apply unless the spec names them.

With the doubling cube (money play, matches) it doubles, takes, drops and beavers from the network's
cubeless probabilities through games.backgammon.equity (training/td/cube.py); `cube=none` is the
simple policy instead: never double, always take. Checker play stays cubeless (the best afterstate).
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from games import Game, State, Turn
from games.agent import (
    AgentSpecError,
    Evaluation,
    TurnAgent,
    boolean,
    check_options,
    cube_action_named,
    is_cube_decision,
    play_default_options,
)
from games.backgammon.equity import decision_word, mover_value
from training.td.checkpoint import BUILTIN, BUILTIN_GAME, load_checkpoint
from training.td.cube import cube_analysis
from training.td.heads import Head
from training.td.lookahead import best_index
from training.td.network import TDNetwork
from training.td.search import MoveFilter, afterstate_equity, search_equities, search_plies
from training.threads import single_threaded


class TDAgent(TurnAgent):
    """Plays the afterstate of highest equity at its search depth (ply 0, 1 or 2, with a move filter); deterministic."""

    kind = "td"

    def __init__(
        self, net: TDNetwork, head: Head, ply: int = 0, top: int = 0, seed: int | None = None, cube: str = "janowski",
        move_filter: MoveFilter | None = None, exact: bool = False,
    ):  # fmt: skip
        self.net, self.head, self.ply, self.cube = net, head, ply, cube
        net.exact = exact  # the game's exact values (backgammon: the bear-off database) in every ply
        self.move_filter = move_filter or MoveFilter(top=top)
        self.rng = random.Random(seed)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> TDAgent:
        """`td:PATH[,ply=0|1|2,top=N,within=E,top1=N,within1=E,cube=janowski|none]` or `td:builtin`.

        Options a checkpoint carries (`play_defaults`: the shipped network's search) apply unless given.
        """
        opts = check_options("td", arg, options, SPEC_OPTIONS, needs_arg=True)
        if arg == "builtin" and game.name != BUILTIN_GAME:
            raise AgentSpecError(
                f"td:builtin is a {BUILTIN_GAME} network; train one for {game.name} (selfplay train td) and give td:PATH"
            )
        single_threaded()  # a turn's few afterstates: threaded BLAS only adds contention (15x slower 1-ply here)
        return load_agent(arg, game, seed=seed, **opts)  # type: ignore[arg-type]

    def equities(self, state: State) -> tuple[list[Turn], np.ndarray]:
        """Every distinct play and its equity for the mover at the deepest ply it reached (-inf: filtered out)."""
        return search_equities(self.net, self.head, state, self.ply, self.move_filter)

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
        value of the right cube action for the player deciding. Before the dice (an afterstate, as the
        analysis asks for a play the search pruned): the value at the agent's ply for the player about
        to roll, the same number the search gives the play when it keeps it.
        """
        if state.is_chance():
            roller = getattr(state, "turn", None)
            if roller not in (0, 1):
                return None
            return Evaluation(-afterstate_equity(self.net, self.head, state, 1 - roller, self.ply), unit="equity")
        if is_cube_decision(state):
            a = cube_analysis(self.net, self.head, state)
            word = decision_word(state, a)
            return Evaluation(
                mover_value(state, a), unit="equity", cube=a.as_dict(), cube_units=a.units, cube_decision=a.decision,
                top=((cube_action_named(state, word), mover_value(state, a)),),
            )  # fmt: skip
        ts, eq, plies, final = search_plies(self.net, self.head, state, self.ply, self.move_filter)
        # The searched plays first (best first), then those the filter dropped, deepest ply first.
        order = sorted(range(len(ts)), key=lambda i: (not final[i], -plies[i], -eq[i], i))
        best = order[0]
        if plies[best] < self.ply:  # the 1-ply filter decided: value the choice at the agent's ply, as any play
            eq[best] = afterstate_equity(self.net, self.head, ts[best].afterstate, state.current_player, self.ply)
            plies[best] = self.ply
        top = tuple((ts[i].actions[0], float(eq[i])) for i in order[:10])
        turns = tuple((tuple(ts[i].actions), float(eq[i])) for i in order)
        turn_plies = tuple(int(plies[i]) for i in order) if self.ply else ()
        return Evaluation(float(eq[best]), top, unit="equity", turns=turns, turn_plies=turn_plies)


CUBE_POLICIES = ("janowski", "none")
SPEC_OPTIONS = {
    "ply": int, "top": int, "within": float, "top1": int, "within1": float, "cube": str, "exact": boolean,
}  # fmt: skip
TWO_PLY_FILTER = MoveFilter(top=8, within=0.16, top1=2, within1=0.04)  # gnubg's "Normal" filter for its 2-ply


def agent_options(ply: int = 0, cube: str = "janowski", exact: bool = False, **filter_options: float) -> dict:
    """Checked (ply, cube, exact, MoveFilter) keyword arguments of TDAgent; AgentSpecError names a bad one."""
    if ply not in (0, 1, 2):
        raise AgentSpecError(f"agent 'td': ply must be 0, 1 or 2, got ply={ply}")
    if cube not in CUBE_POLICIES:
        raise AgentSpecError(f"agent 'td': cube must be one of {', '.join(CUBE_POLICIES)}, got {cube!r}")
    base = TWO_PLY_FILTER if ply == 2 else MoveFilter()
    values = {**base.__dict__, **filter_options}
    if values["top"] < 0 or values["top1"] < 1 or values["within"] < 0 or values["within1"] < 0:
        raise AgentSpecError(f"agent 'td': top must be >= 0, top1 >= 1, within and within1 >= 0, got {filter_options}")
    return {"ply": ply, "cube": cube, "exact": bool(exact), "move_filter": MoveFilter(**values)}


def parse_play_defaults(text: str, game: Game) -> dict[str, object]:
    """`"ply=2,exact=true"` -> {"ply": 2, "exact": True}, checked as td agent options; AgentSpecError if not."""
    opts = play_default_options("td", text, SPEC_OPTIONS)
    agent_options(**opts)
    return opts


def load_agent(path: str | Path, game: Game, seed: int | None = None, **options: object) -> TDAgent:
    """The agent of a td checkpoint ('builtin' = the shipped backgammon network), its play defaults under `options`."""
    path = BUILTIN if str(path) == "builtin" else Path(path)
    net, head, _, payload = load_checkpoint(path, game)
    defaults = dict(payload.get("extra", {}).get("play_defaults") or {})
    agent = TDAgent(net, head, seed=seed, **agent_options(**{**defaults, **options}))  # type: ignore[arg-type]
    agent.checkpoint_path = path  # the arena hashes it into the agent's identity
    return agent
