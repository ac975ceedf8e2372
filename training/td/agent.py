"""The `td:PATH[,ply=0|1|2,top=N,within=E,top1=N,within1=E,exact=BOOL,cube=janowski|none,plays=cubeless|cubeful]` agent.

The greedy afterstate player of a TD network, searching 0, 1 or 2 plies with gnubg-style move
filters (training/td/search.py): `top`/`within` prune after 0-ply (ply 1 defaults: every play;
ply 2: 8 within 0.16), `top1`/`within1` after 1-ply (ply 2: 2 within 0.04); `exact=true` uses the
game's exact values where it has them (backgammon: the one-sided bear-off database). A checkpoint may carry
`play_defaults` (the shipped network's search setting), which apply unless the spec names them. The options'
schema and checks are training/td/options.py's; `builtin` becomes the shipped file in `checkpoint_file`.

With the doubling cube (money play, matches) it doubles, takes, drops and beavers from the network's
cubeless probabilities through games.backgammon.equity (training/td/cube.py); `cube=none` is the
simple policy instead: never double, always take. Checker play is cubeless (the best afterstate) unless
`plays=cubeful`: then every candidate and every leaf of the search is valued with the cube and the score
(training/td/cubeful.py: Janowski's cubeful equity in money play, the match-winning chance in a match).
`plays` is no checkpoint default yet, so `td:builtin` (cubeless) keeps its identity.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from games import Game, State, Turn
from games.agent import Evaluation, TurnAgent, cube_action_named, is_cube_decision
from games.backgammon.equity import decision_word, mover_value
from games.base import Afterstates
from training.td.checkpoint import checkpoint_file, load_checkpoint
from training.td.cube import cube_analysis
from training.td.cubeful import CubefulValues
from training.td.heads import Head
from training.td.lookahead import batch_values, best_index, game_over_payoff
from training.td.network import TDNetwork
from training.td.options import (  # noqa: F401 - the options' schema, also read from here
    CUBE_POLICIES,
    PLAY_VALUES,
    SPEC_OPTIONS,
    TWO_PLY_FILTER,
    agent_options,
    parse_play_defaults,
    spec_options,
)
from training.td.search import MoveFilter, afterstate_equity, search_equities, search_plies
from training.threads import single_threaded


class TDAgent(TurnAgent):
    """Plays the afterstate of highest equity at its search depth (ply 0, 1 or 2, with a move filter); deterministic."""

    kind = "td"
    option_types = SPEC_OPTIONS  # defaults: the checkpoint's play_defaults, so none are declared

    def __init__(
        self, net: TDNetwork, head: Head, ply: int = 0, top: int = 0, seed: int | None = None, cube: str = "janowski",
        move_filter: MoveFilter | None = None, exact: bool = False, plays: str = "cubeless",
    ):  # fmt: skip
        self.net, self.head, self.ply, self.cube, self.plays = net, head, ply, cube, plays
        net.exact = exact  # the game's exact values (backgammon: the bear-off database) in every ply
        self.move_filter = move_filter or MoveFilter(top=top)
        self.rng = random.Random(seed)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> TDAgent:
        """`td:PATH[,ply=0|1|2,top=N,within=E,top1=N,within1=E,cube=janowski|none,plays=cubeless|cubeful]` or `td:builtin`.

        Options a checkpoint carries (`play_defaults`: the shipped network's search) apply unless given.
        """
        opts = spec_options(arg, options)
        path = checkpoint_file(arg, game)  # type: ignore[arg-type]
        single_threaded()  # a turn's few afterstates: threaded BLAS only adds contention (15x slower 1-ply here)
        return load_agent(path, game, seed=seed, **opts)

    def cubeful(self, state: State, mover: int) -> CubefulValues | None:
        """The cube at `state` for a search by `mover` with plays=cubeful (None: cubeless values, or no cube)."""
        return CubefulValues.at(state, mover, exact=self.net.exact) if self.plays == "cubeful" else None

    def equities(self, state: State) -> tuple[list[Turn], np.ndarray]:
        """Every distinct play and its equity for the mover at the deepest ply it reached (-inf: filtered out)."""
        cubeful = self.cubeful(state, state.current_player)
        return search_equities(self.net, self.head, state, self.ply, self.move_filter, cubeful)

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

    def afterstate_values(self, batch: Afterstates, players: np.ndarray) -> np.ndarray:
        """The network's 0-ply values of each row for its maker (`players` [M]): [M, 1 + 2m] with a levels head
        (the equity, then P(payoff >= k), P(payoff <= -k)), else [M, 1]; exact where the game is over (and with
        exact=true where the game knows the value: a bear-off, which has no gammons left)."""
        levels = self.head.kind == "levels"
        out = np.zeros((len(batch), 1 + (self.head.n if levels else 0)))  # [M, 1 + n]
        for player in np.unique(players).tolist():
            rows = np.flatnonzero(players == player)
            eq, probs = batch_values(self.net, self.head, batch, player)  # [M], [M, n]: every row seen by `player`
            out[rows, 0] = eq[rows]
            if levels:
                out[rows, 1:] = probs[rows]
                # Rows whose equity is exact (a finished game, a bear-off) get the probabilities that match it.
                for j in rows[np.abs(eq[rows] - self.head.equity(probs[rows])) > 1e-6].tolist():
                    payoff = game_over_payoff(batch.state(j), player)
                    exact = self.head.target(payoff) if payoff is not None else self.head.gammonless_target(eq[j])
                    out[j, 1:] = exact
        return out

    def plays_afterstate_values(self) -> bool:
        """True at cubeless 0-ply: every play is the afterstate of highest network equity (ties aside, which `rng`
        breaks); a cubeful player's choice depends on the cube and the score, which those values leave out."""
        return self.ply == 0 and self.plays == "cubeless"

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
            cubeful = self.cubeful(state, 1 - roller)
            value = -afterstate_equity(self.net, self.head, state, 1 - roller, self.ply, cubeful)
            return Evaluation(value, unit="equity")
        if is_cube_decision(state):
            a = cube_analysis(self.net, self.head, state)
            word = decision_word(state, a)
            return Evaluation(
                mover_value(state, a), unit="equity", cube=a.as_dict(), cube_units=a.units, cube_decision=a.decision,
                top=((cube_action_named(state, word), mover_value(state, a)),),
            )  # fmt: skip
        cubeful = self.cubeful(state, state.current_player)
        ts, eq, plies, final = search_plies(self.net, self.head, state, self.ply, self.move_filter, cubeful)
        # The searched plays first (best first), then those the filter dropped, deepest ply first.
        order = sorted(range(len(ts)), key=lambda i: (not final[i], -plies[i], -eq[i], i))
        best = order[0]
        if plies[best] < self.ply:  # the 1-ply filter decided: value the choice at the agent's ply, as any play
            after = ts[best].afterstate
            eq[best] = afterstate_equity(self.net, self.head, after, state.current_player, self.ply, cubeful)
            plies[best] = self.ply
        top = tuple((ts[i].actions[0], float(eq[i])) for i in order[:10])
        turns = tuple((tuple(ts[i].actions), float(eq[i])) for i in order)
        turn_plies = tuple(int(plies[i]) for i in order) if self.ply else ()
        return Evaluation(float(eq[best]), top, unit="equity", turns=turns, turn_plies=turn_plies)


def load_agent(path: str | Path, game: Game, seed: int | None = None, **options: object) -> TDAgent:
    """The agent of a td checkpoint (`checkpoint_file`: 'builtin' = the shipped network), its play defaults under
    `options` (converted ones, as `spec_options` gives; their ranges are checked here, on the merged setting)."""
    path = checkpoint_file(path, game)
    net, head, _, payload = load_checkpoint(path, game)
    defaults = dict(payload.get("extra", {}).get("play_defaults") or {})
    agent = TDAgent(net, head, seed=seed, **agent_options(**{**defaults, **options}))  # type: ignore[arg-type]
    agent.checkpoint_path = path  # the arena hashes it into the agent's identity
    return agent
