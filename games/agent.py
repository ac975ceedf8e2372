"""The agent contract: what every player on the platform implements, low in the stack.

`Agent` picks one decision at a time (`act`) and may say more (`policy`, `evaluate`, and
`act_with_info`: the action with the evaluation that chose it, from one search);
`TurnAgent` is for players that choose whole turns (backgammon plays, checkers jump chains):
it implements `act` once from `choose_turn`, keeping the rest of the chosen turn as a plan
while the game stays on the expected path. Agents declare the games they play (`games`, or
`unsupported(game)` for finer rules), so a registry can refuse a spec up front.

Spec options (`kind:ARG,key=value`) are converted by `check_options`, whose one-line
`AgentSpecError`s every agent kind shares. The spec registry itself is `selfplay.agents`.

Cube decisions (backgammon with `cube="money"` or `match=N`, whose `game.cube` declares the rules):
where `state.cube.decision` is set ("double": the player on roll chooses `roll` or `double`; "take":
the opponent chooses `take`, `drop` or `beaver`), `TurnAgent.act` and `RandomAgent.act` ask
`agent.cube_action(state)`. Its default is the simple cube policy `simple_cube_action`: never double,
always take. Agents with a cube model (td, gnubg) override it; `evaluate` at a cube decision may fill
`Evaluation.cube`.
"""

from __future__ import annotations

import argparse
import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from games.base import Afterstates, Game, State


class AgentSpecError(ValueError):
    """An agent spec that names no known agent, has bad options, or asks for a game the agent does not play."""


@dataclass(frozen=True)
class Evaluation:
    """What an agent can say about a position, from the mover's view.

    `value` is in the game's payoff units (backgammon: equity in points); `top` ranks first
    actions of candidate turns, best first, each with a score in `unit` ("value", "equity",
    "visits", "prior", "win probability").
    """

    value: float | None
    top: tuple[tuple[int, float], ...] = ()
    unit: str = "value"
    pv: tuple[int, ...] = ()  # the principal variation, where the agent searched
    turns: tuple[tuple[tuple[int, ...], float], ...] = ()  # complete turns with their scores, best first
    # With a move-filtered search: the ply each of `turns` was valued at (the best's first; plays the filter
    # dropped come after the searched ones, at the shallower ply they reached). Empty: all at one depth.
    turn_plies: tuple[int, ...] = ()
    win_probability: float | None = None
    simulations: int | None = None  # MCTS: the simulations behind the scores
    depth: int | None = None  # alpha-beta: the depth searched
    nodes: int | None = None  # alpha-beta: the nodes visited
    q: dict[int, float] = field(default_factory=dict)  # searched actions' values, where known
    # At a cube decision: {"no double": e, "double, take": e, "double, drop": e} for the player on roll
    # (the doubler), in points (money, the cube's value included) or match-winning chance (`cube_units`),
    # and the proper action in gnubg's words ("double, take", "no double, take", "too good to double, drop").
    cube: dict[str, float] = field(default_factory=dict)
    cube_units: str = ""  # "points" or "mwc"
    cube_decision: str = ""


class Agent:
    """Base of every agent: `act` is required; the rest has sensible defaults."""

    spec: str = ""  # the spec it was made from (set by the registry)
    identity: str = ""  # the spec plus a hash of any checkpoint (set by the registry)
    checkpoint_path: Path | None = None  # the file it loaded, if any (hashed into the identity)
    kind: ClassVar[str] = ""  # the spec kind it is registered under (`random`, `td`, ...)
    # The spec options the kind accepts (key -> type, as `check_options` takes them) and the defaults that never
    # depend on other options or a checkpoint: `selfplay.agents.canonical_spec` writes a spec from these (values
    # converted and written one way, keys sorted, an option equal to its default left out). None: not declared.
    option_types: ClassVar[dict[str, Any] | None] = None
    option_defaults: ClassVar[dict[str, Any]] = {}
    games: ClassVar[tuple[str, ...] | None] = None  # the games it plays; None: any game
    rng: random.Random | np.random.Generator | None = None

    @classmethod
    def unsupported(cls, game: Game) -> str | None:
        """Why this kind of agent cannot play `game` (None when it can)."""
        if cls.games is not None and game.name not in cls.games:
            return f"plays {' and '.join(cls.games)} only, not {game.name!r}"
        return None

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> Agent:
        """The agent of spec `kind[:ARG][,key=value...]` for `game` (AgentSpecError on bad options)."""
        raise NotImplementedError(f"{cls.__name__} cannot be made from a spec")

    def act(self, state: State) -> int:
        """One legal action for the player to move in `state`."""
        raise NotImplementedError

    def policy(self, state: State) -> dict[int, float] | None:
        """The action distribution the agent plays from, when it knows it."""
        return None

    def evaluate(self, state: State) -> Evaluation | None:
        """The agent's value of `state` and its ranked moves, when it can say."""
        return None

    def act_with_info(self, state: State) -> tuple[int, Evaluation | None]:
        """The action played from `state` and the evaluation it was chosen by, from one decision.

        Agents whose search is random (MCTS, AlphaZero) override it to search once, so the ranked
        moves shown with a move are the ones that chose it. The default asks `evaluate` and then `act`,
        which agree for agents that decide deterministically from what they evaluate.
        """
        info = self.evaluate(state)
        return self.act(state), info

    def cube_action(self, state: State) -> int:
        """The action at a cube decision (`state.cube.decision` set); default: never double, always take."""
        return simple_cube_action(state)

    def evaluate_many(self, states: Sequence[State]) -> list[Evaluation | None]:
        """`evaluate` of each state; agents that batch (one engine call for all) override it."""
        return [self.evaluate(s) for s in states]

    def afterstate_values(self, batch: Afterstates, players: np.ndarray) -> np.ndarray | None:
        """The agent's static (0-ply) value of each row of an afterstate batch for the player who made it.

        `players` [M] names each row's maker. Returns [M, 1 + 2m] (m = round(max_payoff)): the equity, then
        P(payoff >= k) and P(payoff <= -k), k = 1..m, for that player, or [M, 1] (the equity alone) where the
        agent has no such probabilities; None (the default) where it has no batched static values. Rollouts
        (mcts/rollout.py) value every roll's plays with it in one call per batch.
        """
        return None

    def plays_afterstate_values(self) -> bool:
        """Whether every play the agent makes is the first afterstate of highest `afterstate_values` (0-ply greedy)."""
        return False

    def reseed(self, seed: int) -> None:
        """Restart the agent's random stream from `seed` (the arena does this before every game)."""
        if isinstance(self.rng, random.Random):
            self.rng = random.Random(seed)
        elif isinstance(self.rng, np.random.Generator):
            self.rng = np.random.default_rng(seed)

    def close(self) -> None:
        """Release processes and files (nothing by default)."""

    @property
    def name(self) -> str:
        """The agent's identity, its spec, or its class name."""
        return self.identity or self.spec or type(self).__name__


class TurnAgent(Agent):
    """An agent that chooses complete turns; `act` plays them one decision at a time."""

    _plan: tuple[int, ...] = ()
    _expect: Any = None

    def choose_turn(self, state: State) -> Sequence[int]:
        """The actions of the complete turn to play from `state` (which may be mid-turn)."""
        raise NotImplementedError

    def act(self, state: State) -> int:
        """The next decision of the chosen turn; a new choice when the game left the planned path."""
        if is_cube_decision(state):
            self._plan, self._expect = (), None
            return self.cube_action(state)
        if self._plan and state.key() == self._expect:
            a, self._plan = self._plan[0], self._plan[1:]
        else:
            actions = tuple(self.choose_turn(state))
            a, self._plan = actions[0], actions[1:]
        self._expect = state.apply(a).key() if self._plan else None
        return a

    def reseed(self, seed: int) -> None:
        """Restart the random stream and forget any planned turn."""
        super().reseed(seed)
        self._plan, self._expect = (), None


class RandomAgent(Agent):
    """Uniformly random legal actions from a seeded generator; at a cube decision the simple policy (no double, take)."""

    kind = "random"
    option_types: ClassVar[dict[str, Any] | None] = {}

    def __init__(self, seed: int | None = None):
        self.rng = random.Random(seed)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> RandomAgent:
        """`random` (no options)."""
        check_options("random", arg, options, {})
        return cls(seed)

    def act(self, state: State) -> int:
        """A legal action chosen uniformly (a cube decision: never double, always take)."""
        if is_cube_decision(state):
            return self.cube_action(state)
        return self.rng.choice(state.legal_actions())

    def policy(self, state: State) -> dict[int, float]:
        """Uniform over the legal actions (a cube decision: all on the simple policy's action)."""
        if is_cube_decision(state):
            return {self.cube_action(state): 1.0}
        legal = state.legal_actions()
        return {a: 1.0 / len(legal) for a in legal}


def is_cube_decision(state: State) -> bool:
    """Whether `state` is a cube decision (a game with the doubling cube sets `state.cube.decision`)."""
    cube = state.cube
    return cube is not None and cube.decision is not None


def cube_action_named(state: State, word: str) -> int:
    """The legal action whose notation is `word` ('roll', 'double', 'take', 'drop', 'beaver'); ValueError if none."""
    for a in state.legal_actions():
        if state.action_to_string(a) == word:
            return a
    raise ValueError(f"no legal {word!r} here (legal: {[state.action_to_string(a) for a in state.legal_actions()]})")


def simple_cube_action(state: State) -> int:
    """The simple cube policy: never double ('roll'), always take ('take')."""
    cube = state.cube
    return cube_action_named(state, "roll" if cube is not None and cube.decision == "double" else "take")


def cubeless_only(game: Game) -> str | None:
    """Why an agent without a cube model refuses `game` (None for a game without the doubling cube)."""
    if game.cube is not None:
        kind = "a match" if game.cube.kind == "match" else "money play with the cube"
        return f"has no cube model and plays cubeless {game.name} only, not {kind} (use td, gnubg, pubeval or random)"
    return None


def boolean(text: str) -> bool:
    """An option's true/false (also yes/no, on/off, 1/0); ValueError for anything else."""
    word = str(text).strip().lower()
    if word in ("true", "yes", "on", "1"):
        return True
    if word in ("false", "no", "off", "0"):
        return False
    raise ValueError(f"not true or false: {text!r}")


def play_default_options(kind: str, text: str, accepted: dict[str, type]) -> dict[str, Any]:
    """A checkpoint's play defaults, "ply=2,exact=true" -> {"ply": 2, "exact": True}, checked as `kind` options."""
    pairs = (part.split("=", 1) if "=" in part else (part, "") for part in text.split(",") if part.strip())
    return check_options(kind, "PATH", {k.strip(): v.strip() for k, v in pairs}, accepted, needs_arg=True)


class Number:
    """A number type with its range: `Number(float, low=0)` reads "1.4", refuses "nan", "inf" and "-1".

    The one check of numeric input: agent options (`check_options` treats a plain `float` as
    `Number(float)` and a plain `int` as `Number(int)`) and float flags (`Number.flag`) alike. `low`/`high`
    are inclusive bounds, `above`/`below` exclusive ones. Called on text it returns the number or raises
    ValueError saying what is accepted ("must be >= 0", "is not a finite number").
    """

    def __init__(
        self,
        kind: type = float,
        low: float | None = None,
        high: float | None = None,
        *,
        above: float | None = None,
        below: float | None = None,
    ):
        self.kind, self.low, self.high, self.above, self.below = kind, low, high, above, below
        bounds = [f">= {low:g}" if low is not None else "", f"> {above:g}" if above is not None else "",
                  f"<= {high:g}" if high is not None else "", f"< {below:g}" if below is not None else ""]  # fmt: skip
        whole_pair = kind is int and low is not None and high == low + 1
        self.range = f"{low} or {high}" if whole_pair else " and ".join(b for b in bounds if b)
        self.__name__ = f"{low}|{high}" if whole_pair else kind.__name__ + (f" {self.range}" if self.range else "")

    def __call__(self, text: str | float) -> Any:
        word = str(text).strip()
        try:
            value = self.kind(word)
        except ValueError:
            if "|" in self.__name__:
                raise ValueError(f"must be {self.range}") from None
            raise ValueError(f"is not a{'n' if self.kind is int else ''} {self.__name__}") from None
        if self.kind is float and not math.isfinite(value):
            raise ValueError(f"is not a finite number (a {self.__name__})")
        if (
            (self.low is not None and value < self.low)
            or (self.above is not None and value <= self.above)
            or (self.high is not None and value > self.high)
            or (self.below is not None and value >= self.below)
        ):
            raise ValueError(f"must be {self.range}")
        return value

    def flag(self) -> Any:
        """The argparse type of a flag taking this number: its error reads `argument --flag: 'nan' is not ...`."""

        def parse(text: str) -> Any:
            try:
                return self(text)
            except ValueError as e:
                raise argparse.ArgumentTypeError(f"{text!r} {e}") from None

        parse.__name__ = self.__name__
        return parse


def option_type(t: type | Number) -> Any:
    """The converter of one option type: plain float and int become `Number`s (finite, whole)."""
    return Number(t) if t in (float, int) else t


def check_options(
    kind: str, arg: str | None, options: dict[str, str], accepted: dict[str, type], needs_arg: bool = False
) -> dict[str, Any]:
    """Options converted to their types; AgentSpecError naming what is wrong and what is accepted."""
    accepted_text = ", ".join(f"{k}=<{t.__name__}>" for k, t in accepted.items()) or "none"
    if needs_arg and arg is None:
        raise AgentSpecError(f"agent {kind!r} needs an argument, e.g. {kind}:PATH")
    if not needs_arg and arg is not None:
        raise AgentSpecError(f"agent {kind!r} takes no positional argument (got {arg!r}); options: {accepted_text}")
    converted: dict[str, Any] = {}
    for key, value in options.items():
        if key not in accepted:
            raise AgentSpecError(f"agent {kind!r} has no option {key!r}; options: {accepted_text}")
        convert = option_type(accepted[key])
        try:
            converted[key] = convert(value)
        except ValueError as e:
            why = e if isinstance(convert, Number) else f"is not a {accepted[key].__name__}"
            raise AgentSpecError(f"agent {kind!r}: option {key}={value!r} {why}; options: {accepted_text}") from None
    return converted
