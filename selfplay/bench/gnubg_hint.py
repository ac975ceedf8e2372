"""`selfplay bench gnubg-hint`: an agent's plays and cube decisions against gnubg's own `hint` at World Class.

    selfplay bench gnubg-hint                                     # gnubg:level=world-class, seed 1
    selfplay bench gnubg-hint --spec gnubg:ply=2,cubeful=false    # the same 2-ply with cubeless plays

Positions: turn starts with a choice and cube decisions from seeded games of pubeval against gnubg:ply=0, in
money play and in matches (`sample_decisions`); the reference is the printed `hint` of a separate, fresh
`gnubg -t` set to World Class (`selfplay.baselines.gnubg.world_class_hints`). Exit status 1 when any differ.
"""

from __future__ import annotations

import argparse
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from games import Game
from games import make as make_game
from games.agent import is_cube_decision
from games.backgammon import BackgammonState
from games.base import apply_all, sample_outcome
from selfplay.agents import make_agent
from selfplay.baselines.gnubg import gnubg_cube_words, turn_start, world_class_hints


def sample_decisions(
    game: Game,
    seed: int,
    plays: int,
    cubes: int,
    takes: int = 0,
    agents: tuple[str, str] = ("pubeval", "gnubg:ply=0"),
    keep: float = 0.3,
) -> tuple[list[BackgammonState], list[BackgammonState]]:
    """Turn starts with a choice (two or more plays) and cube decisions from seeded games between `agents`.

    Whole games (money) or matches, seats swapped each time. Each turn start and double-or-roll
    decision is kept with chance `keep` (so a match gives positions at many scores, not only its first
    game's), every take-or-drop decision (they are rare) until `takes` of them; until `plays` turn
    starts and `cubes` double-or-roll decisions are in too, or 500 games. Cube games only (money, match).
    """
    rng, pick = random.Random(seed), random.Random(seed + 1)
    made = [make_agent(spec, game, seed=seed) for spec in agents]
    turns: list[BackgammonState] = []
    doubles: list[BackgammonState] = []
    replies: list[BackgammonState] = []

    def wanted() -> bool:
        return len(turns) < plays or len(doubles) < cubes or len(replies) < takes

    try:
        for n in range(500):
            seats = made if n % 2 == 0 else made[::-1]
            state = game.initial_state()
            while not state.is_terminal() and wanted():
                if state.is_chance():
                    state = state.apply(sample_outcome(state, rng))
                    continue
                chosen = pick.random() < keep
                if is_cube_decision(state):
                    if state.cube.decision == "take" and len(replies) < takes:
                        replies.append(state)
                    elif state.cube.decision == "double" and chosen and len(doubles) < cubes:
                        doubles.append(state)
                elif chosen and turn_start(state) and len(state.plays()) > 1 and len(turns) < plays:
                    turns.append(state)
                state = state.apply(seats[state.current_player].act(state))
            if not wanted():
                break
    finally:
        for a in made:
            a.close()
    return turns, doubles + replies


@dataclass
class Agreement:
    """How often an agent's plays and cube decisions equal gnubg's World Class hint, and where they differ."""

    plays: int = 0
    plays_same: int = 0
    cubes: int = 0
    cubes_same: int = 0
    labels: dict[str, int] = field(default_factory=dict)  # the setting gnubg names beside each top play
    actions: dict[str, int] = field(default_factory=dict)  # gnubg's proper cube actions, counted
    differences: tuple[str, ...] = ()


def check_world_class(
    game: Game, states: Sequence[BackgammonState], spec: str = "gnubg:level=world-class"
) -> Agreement:
    """Compare `spec`'s choice at each state with gnubg's own hint at World Class (`world_class_hints`).

    A play agrees when it reaches the same position as the hint's top play; a cube decision when gnubg's
    proper cube action is the agent's own analysis, word for word, and the agent's action follows it.
    """
    hints = world_class_hints(states)
    agent = make_agent(spec, game, seed=0)
    out = Agreement()
    diffs: list[str] = []
    try:
        for state, hint in zip(states, hints, strict=True):
            where = f"{state.gnubg_id()} {state.cube.decision or state.dice}"
            if is_cube_decision(state):
                out.cubes += 1
                kind = f"{state.cube.decision}: {hint.cube.lower()}"
                out.actions[kind] = out.actions.get(kind, 0) + 1
                words = agent.cube_analysis(state)["action"]  # type: ignore[attr-defined]
                double, reply = gnubg_cube_words(hint.cube)
                want = ("double" if double else "roll") if state.cube.decision == "double" else reply
                legal = {state.action_to_string(a) for a in state.legal_actions()}
                did = state.action_to_string(agent.act(state))
                if words.lower() == hint.cube.lower() and did == (want if want in legal else "take"):
                    out.cubes_same += 1
                else:
                    diffs.append(f"{where}: hint {hint.cube!r}, agent {words!r} and {did!r}")
                continue
            out.plays += 1
            out.labels[hint.label] = out.labels.get(hint.label, 0) + 1
            ours = apply_all(state, agent.choose_turn(state)).key()  # type: ignore[attr-defined]
            theirs = apply_all(state, state.parse_move(hint.move)).key()
            if ours == theirs:
                out.plays_same += 1
            else:
                mine = state.format_play(agent.choose_turn(state))  # type: ignore[attr-defined]
                diffs.append(f"{where}: hint {hint.move!r} [{hint.label}], agent {mine!r}")
    finally:
        agent.close()
    out.differences = tuple(diffs)
    return out


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench gnubg-hint`."""
    p = sub.add_parser("gnubg-hint", help="an agent's plays and cube decisions against gnubg's World Class hint")
    p.add_argument("--plays", type=int, default=100, help="checker plays per game kind (money, match)")
    p.add_argument("--cubes", type=int, default=40, help="double-or-roll decisions per game kind")
    p.add_argument("--takes", type=int, default=10, help="take-or-drop decisions per game kind")
    p.add_argument("--seed", type=int, default=1, help="seed of the sampled games")
    p.add_argument("--match", type=int, default=7, help="match length of the match games")
    p.add_argument("--spec", default="gnubg:level=world-class", help="the agent checked")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Sample the positions, ask gnubg's hint, compare; print the agreement per game kind."""
    total = Agreement()
    for name, game in (
        ("money", make_game("backgammon", cube="money")),
        ("match", make_game("backgammon", match=args.match)),
    ):
        start = time.monotonic()
        turns, decisions = sample_decisions(game, args.seed, args.plays, args.cubes, args.takes)
        a = check_world_class(game, turns + decisions, args.spec)
        print(
            f"{name}: plays {a.plays_same}/{a.plays}, cube decisions {a.cubes_same}/{a.cubes}"
            f" (gnubg's setting of its top plays: {', '.join(f'{k} {v}' for k, v in sorted(a.labels.items()))};"
            f" {time.monotonic() - start:.0f} s)"
        )
        print(f"  gnubg's cube actions: {', '.join(f'{k} {v}' for k, v in sorted(a.actions.items()))}")
        for d in a.differences:
            print(f"  differs: {d}")
        total.plays += a.plays
        total.plays_same += a.plays_same
        total.cubes += a.cubes
        total.cubes_same += a.cubes_same
    print(f"all: plays {total.plays_same}/{total.plays}, cube decisions {total.cubes_same}/{total.cubes}")
    return 0 if (total.plays_same, total.cubes_same) == (total.plays, total.cubes) else 1
