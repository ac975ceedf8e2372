"""The shared game interface: Game, State, Turn, errors, turns() and perft().

Every engine in `games/` implements `Game` and `State`; every algorithm on the platform
consumes only what is defined here. Conventions (see docs/DESIGN.md):

- Actions are single decisions; a turn may take several (checkers multi-jumps, backgammon
  checker-by-checker plays). The same player acts again until the turn is complete. Only
  actions that begin a legal complete turn are legal.
- Action ids are in the mover's frame (the frame of `observation(mover)`); notation is the
  game's absolute, standard one.
- `current_player` is 0 or 1 at decision nodes, `CHANCE` at chance nodes, `TERMINAL` at the end.
- States are immutable: `apply` returns a new state.
- A game with the doubling cube declares its rules as `game.cube` (`CubeRules`) and each state its cube
  and match facts as `state.cube` (`CubeView`); both are None in a game without the cube.
"""

from __future__ import annotations

import hashlib
import json
import operator
import random
from abc import ABC, abstractmethod
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

CHANCE = -1
TERMINAL = -2


class IllegalActionError(ValueError):
    """An action (or chance outcome) that is not legal in the state it was applied to."""


class NotationError(ValueError):
    """Move text that cannot be parsed in the game's notation."""


class NoDecisionError(ValueError):
    """A chance outcome that leads to no decision node where one was required (`Game.roll_batch`)."""


class Afterstates:
    """Every distinct afterstate of a batch of decision nodes: row j was made at node `node[j]`.

    Rows are grouped by node, each node's in its `distinct_turns()` order. This default holds the
    States; a game may hold its rows as arrays and make a State only when asked (`state(j)`).
    `maybe_over` / `maybe_exact` flag the rows where the game may be over or know an exact value,
    so a caller asks `state(j)` only for those.
    """

    def __init__(self, states: Sequence[State], node: np.ndarray):
        self._states = list(states)
        self.node = node  # [M] int
        self.maybe_over = np.ones(len(self._states), dtype=bool)
        self.maybe_exact = np.ones(len(self._states), dtype=bool)

    def __len__(self) -> int:
        return len(self.node)

    def state(self, j: int) -> State:
        """Row j as a State."""
        return self._states[j]

    def observations(self, encoder: Game, player: int) -> np.ndarray:
        """`encoder`'s observations of every row seen by `player`: [M, *observation_shape]."""
        return encoder.observations([self.state(j) for j in range(len(self))], player)

    def position_class(self) -> np.ndarray:
        """Each row's `Game.position_class`: [M] int."""
        rows = [self.state(j) for j in range(len(self))]
        return np.array([s.game.position_class(s) for s in rows], dtype=np.int64)


class Rolled(NamedTuple):
    """Chance nodes' outcomes as decision nodes d (`Game.roll_batch`) and every afterstate of those nodes."""

    owner: np.ndarray  # [D] the chance node decision node d came from
    prob: np.ndarray  # [D] its outcome's probability
    player: np.ndarray  # [D] the player deciding at d
    afterstates: Afterstates  # its `node` indexes the decision nodes d


class GameResult(NamedTuple):
    """How one game of a cube game ended: the winner, the points scored, 'single'/'gammon'/'backgammon'/'drop', the cube."""

    winner: int
    points: int
    kind: str
    cube_value: int


@dataclass(frozen=True, slots=True)
class CubeRules:
    """A game's doubling-cube rules, declared as `Game.cube` (None for a game without the cube)."""

    kind: str  # "money" (one game, worth points) or "match" (games played until one player has `match_length` points)
    match_length: int = 0  # the points a match is played to; 0 in money play
    jacoby: bool = False  # money: gammons and backgammons count only once the cube has been turned
    beavers: bool = False  # money: the taker may redouble at once (a beaver), keeping the cube
    crawford: bool = False  # a match: nobody doubles in the game after a player first reaches match point
    limit: int = 0  # the highest value the cube may reach


@dataclass(frozen=True, slots=True)
class CubeView:
    """A state's cube and match facts, declared as `State.cube` (None in a game without the cube)."""

    value: int  # the cube's value: 1, 2, 4, ...
    owner: int | None  # the player who owns the cube; None while it is centred
    decision: str | None  # the cube decision to make now: "double" (on roll: roll or double), "take" (take/drop/...)
    score: tuple[int, int]  # each player's points: the match score, or money play's running session score
    match_length: int  # the points the match is played to; 0 in money play
    crawford: bool  # this game is the Crawford game (nobody doubles)
    game_number: int  # which game of the match this is, from 0
    game_result: GameResult | None  # the game just ended (a terminal state, or the next game's opening); else None

    @property
    def double_offered(self) -> bool:
        """Whether a double awaits the opponent's answer (the decision is "take")."""
        return self.decision == "take"


class Game(ABC):
    """A two-player zero-sum game: its facts and its initial state."""

    name: str = ""
    num_players: int = 2
    num_actions: int = 0
    observation_shape: tuple[int, ...] = ()
    max_payoff: float = 1.0
    has_chance: bool = False
    max_game_length: int = 0  # decisions; an upper bound, 0 when unbounded or unknown
    observation_bounds: tuple[float, float] = (0.0, 1.0)  # every observation value lies in [low, high]
    player_names: tuple[str, str] = ("player 0", "player 1")
    record_format: str = "text"  # what `record_text` writes: "text" (a plain listing) or a file format, e.g. "pdn"
    has_move_priority: bool = False  # whether `move_priority` ranks actions (search orders by it only then)
    solvable: bool = False  # small enough for exhaustive minimax: every line searched to the end, no heuristic
    cube: CubeRules | None = None  # the doubling cube's rules; None for a game without the cube
    # What a resignation may concede where it is worth points (backgammon: single, gammon, backgammon; see
    # `resign_points`); () where resigning just loses the game.
    resign_kinds: tuple[str, ...] = ()

    @property
    def options(self) -> dict[str, Any]:
        """The game's options, resolved (defaults included): `games.make(self.name, **self.options)` rebuilds it."""
        return {}

    @abstractmethod
    def initial_state(self) -> State:
        """The state a game starts from (a chance node for games that open with dice)."""

    def symmetries(self, observation: np.ndarray, policy: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Equivalent (observation, policy) pairs under the game's symmetries; identity first."""
        return [(observation, policy)]

    def state_symmetries(self, state: State) -> list[State]:
        """The states equivalent to `state`, in the same order as `symmetries`; identity first."""
        return [state]

    def heuristic(self, state: State) -> float:
        """A static evaluation from the view of the player to move, in [-max_payoff, max_payoff].

        Optional: games that offer one (for alpha-beta baselines) override it.
        """
        raise NotImplementedError(f"{self.name} has no heuristic evaluation")

    def move_priority(self, state: State, action: int) -> float:
        """A search-ordering hint for a legal `action`: higher is tried first (default 0 for every action).

        Optional: games that offer one override it and set `has_move_priority = True`.
        """
        return 0.0

    def parse_position(self, text: str) -> State:
        """A position from the game's position notation (FEN, Position ID, ...); NotationError if none."""
        raise NotationError(f"{self.name} has no position notation to start from")

    def record_text(
        self, actions: Sequence[int], start: State | None = None, tags: dict[str, str] | None = None
    ) -> str:
        """A game record in the game's file format (default: tags, then one turn per line)."""
        state = start if start is not None else self.initial_state()
        lines = [f"# {k}: {v}" for k, v in (tags or {}).items()]
        for turn_start, turn in split_turns(state, actions):
            lines.append(turn_start.turn_to_string(turn))
        return "\n".join(lines) + "\n"

    def record_pieces_text(
        self, pieces: Sequence[tuple[State, Sequence[int], dict[str, str]]], tags: dict[str, str] | None = None
    ) -> str:
        """A record of play in pieces, each (start, steps, its result tags): a match's games on either side of a
        resignation (`resign_game`), which no step joins. One piece (the default's only form) is `record_text`."""
        if len(pieces) != 1:
            raise ValueError(f"a {self.name} record holds one piece of play, not {len(pieces)}")
        start, actions, result = pieces[0]
        return self.record_text(actions, start=start, tags={**(tags or {}), **result})

    def resignation_tags(self, state: State, resigner: int, note: str) -> dict[str, str]:
        """The record tags of a game that `resigner` resigned at `state` (`record_text` writes them as its result):
        by default `Result` is `note`, e.g. 'X (you) resigns; O (minimax) wins'. Games override the form."""
        return {"Result": note}

    def resign_points(self, state: State, kind: str) -> int:
        """The points a resignation of `kind` (one of `resign_kinds`) gives the opponent at `state`; ValueError in
        a game whose resignations are worth no points (the default)."""
        raise ValueError(f"{self.name} has no resignations worth points")

    def resign_game(self, state: State, resigner: int, points: int) -> State | None:
        """Where play goes on after `resigner` resigns the game being played at `state`, conceding `points`
        (`resign_points`): in a match, the next game's opening with the score updated, or the match's end.

        No action is played (a resignation is not in the action space, so action ids and stored records are
        unchanged): a record of the match holds the games on either side as separate pieces. None (the
        default) where the resignation ends the play: a single game, money play.
        """
        return None

    def parse_record(self, text: str) -> tuple[State, list[int], dict[str, str]]:
        """(start state, actions, tags) of a record as `record_text` writes it; one game only.

        The default reads the default `record_text` format: `# key: value` tag lines, then one
        turn per line in the game's notation from the initial state (blank lines and other `#`
        lines are skipped). Games whose format differs override it. A bad record raises
        NotationError (unreadable text) or IllegalActionError (a readable but illegal move),
        one line naming the record's line.
        """
        records = self.parse_records(text)
        if len(records) != 1:
            raise NotationError(f"the record holds {len(records)} games; expected one")
        return records[0]

    def parse_records(self, text: str) -> list[tuple[State, list[int], dict[str, str]]]:
        """Every game in a record file as (start state, actions, tags); the default format holds one."""
        state = self.initial_state()
        start = state
        actions: list[int] = []
        tags: dict[str, str] = {}
        unfinished = 0
        for lineno, raw in enumerate(text.splitlines(), 1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                key, sep, value = line[1:].strip().partition(":")
                if sep and key.strip() and not actions:
                    tags[key.strip()] = value.strip()
                continue
            if state.is_terminal():
                raise NotationError(f"line {lineno}: {line!r} comes after the end of the game ({state.result_text()})")
            if state.is_chance():
                raise NotationError(
                    f"line {lineno}: {self.name} records with chance outcomes need the game's own reader"
                )
            try:
                turn = state.parse_move(line)
            except ValueError as e:
                kind = IllegalActionError if isinstance(e, IllegalActionError) else NotationError
                raise kind(f"line {lineno}: cannot read {line!r}: {str(e).splitlines()[0]}") from None
            if unfinished:
                raise NotationError(f"line {unfinished}: the turn is not complete, yet more moves follow")
            mover = state.current_player
            for a in turn:
                state = state.apply(a)
            unfinished = lineno if state.current_player == mover else 0  # a record may end mid-turn
            actions.extend(turn)
        return [(start, actions, tags)]

    def position_class(self, state: State) -> int:
        """Which family of positions `state` belongs to, for learners that keep one evaluator per family
        (gnubg's contact and race networks); 0 for every position (the default)."""
        return 0

    def exact_value(self, state: State, player: int) -> float | None:
        """`player`'s exact expected payoff at `state` where the game knows it without search
        (an endgame database), for the player on roll playing next; None where it does not (the default)."""
        return None

    def opening_book(self) -> list[tuple[int, ...]]:
        """Action sequences the arena may start colour-swapped pairs from; [] when the game has none."""
        return []

    def board_view(self, state: State) -> dict[str, Any]:
        """The JSON-able picture of `state` for a web board (docs/web.md, "The board view"); `kind` picks the renderer."""
        raise NotImplementedError(f"{self.name} declares no board view")

    def action_squares(self, state: State, action: int) -> list[str | None] | None:
        """[from, to] of `action` in `board_view`'s square ids (from None for a placement); None for a roll or cube action."""
        raise NotImplementedError(f"{self.name} declares no board view")

    def observations(self, states: Sequence[State], player: int) -> np.ndarray:
        """Every state's observation seen by `player`, stacked: [N, *observation_shape] float32.

        Equal to stacking `state.observation(player)`; games may override it with a batched
        encoder (learners encode a turn's afterstates in one call).
        """
        if not states:
            return np.zeros((0, *self.observation_shape), dtype=np.float32)
        return np.stack([s.observation(player) for s in states])

    def afterstate_batch(self, nodes: Sequence[State]) -> Afterstates:
        """Every distinct afterstate of each decision node in one batch (games may hold it as arrays)."""
        states: list[State] = []
        node: list[int] = []
        for i, n in enumerate(nodes):
            turns = n.distinct_turns()
            states.extend(t.afterstate for t in turns)
            node.extend([i] * len(turns))
        return Afterstates(states, np.array(node, dtype=np.int64))

    def roll_batch(self, chance_nodes: Sequence[State]) -> Rolled:
        """Every chance outcome of each chance node as a decision node (in `chance_outcomes()` order), and all
        their afterstates in one batch; each outcome must lead to a decision node, else NoDecisionError (games may do it as arrays)."""
        owner, prob, decisions = [], [], []
        for i, c in enumerate(chance_nodes):
            for o, p in c.chance_outcomes():
                d = c.apply(o)
                if d.current_player not in (0, 1):
                    raise NoDecisionError(f"roll_batch: an outcome of {c!r} leads to no decision ({d!r})")
                owner.append(i)
                prob.append(p)
                decisions.append(d)
        player = np.array([d.current_player for d in decisions], dtype=np.int64)
        return Rolled(np.array(owner, dtype=np.int64), np.array(prob), player, self.afterstate_batch(decisions))

    def perft(self, state: State, depth: int) -> int:
        """Number of turn sequences of `depth` complete turns from `state` (games may speed this up)."""
        return generic_perft(state, depth)

    def facts(self) -> dict[str, Any]:
        """The game's facts as a dict, for listings."""
        return {
            "name": self.name,
            "players": self.num_players,
            "actions": self.num_actions,
            "observation": self.observation_shape,
            "max_payoff": self.max_payoff,
            "chance": self.has_chance,
            "max_length": self.max_game_length,
        }

    def __repr__(self) -> str:
        return f"games.make({self.name!r})"


class State(ABC):
    """One position of a game, immutable."""

    game: Game

    @property
    def cube(self) -> CubeView | None:
        """The cube and match facts of this state (games with the doubling cube); None in a game without the cube."""
        return None

    @property
    @abstractmethod
    def current_player(self) -> int:
        """0 or 1 to decide, `CHANCE` at a chance node, `TERMINAL` when the game is over."""

    def is_terminal(self) -> bool:
        """Whether the game is over."""
        return self.current_player == TERMINAL

    def is_chance(self) -> bool:
        """Whether the next step is a chance outcome."""
        return self.current_player == CHANCE

    @abstractmethod
    def legal_actions(self) -> list[int]:
        """Sorted legal action ids; [] at terminal and chance nodes."""

    def chance_outcomes(self) -> list[tuple[int, float]]:
        """[(outcome, probability)] at a chance node, probabilities summing to 1; [] elsewhere."""
        return []

    @abstractmethod
    def apply(self, action: int) -> State:
        """The state after `action` (or chance outcome); raises IllegalActionError if not legal."""

    @abstractmethod
    def returns(self) -> tuple[float, float]:
        """Per-player payoff at a terminal state (zero-sum); (0, 0) before the end."""

    @abstractmethod
    def observation(self, player: int) -> np.ndarray:
        """float32 array of `game.observation_shape`, from `player`'s view."""

    @abstractmethod
    def key(self) -> Hashable:
        """Hashable, equal for positions that are the same in every respect that matters."""

    @abstractmethod
    def action_to_string(self, action: int) -> str:
        """One decision (or chance outcome at a chance node) in the game's notation."""

    @abstractmethod
    def parse_move(self, text: str) -> list[int]:
        """Actions for move text (a whole turn or its beginning); NotationError if unparsable."""

    def distinct_turns(self) -> list[Turn]:
        """One Turn per distinct afterstate of the rest of this turn; a game may supply a faster enumeration."""
        return turns(self, distinct=True)

    def turn_to_string(self, actions: Sequence[int]) -> str:
        """A whole turn (or its beginning) from this state in the game's notation."""
        state: State = self
        parts = []
        for a in actions:
            parts.append(state.action_to_string(a))
            state = state.apply(a)
        return " ".join(parts)

    def render(
        self, viewer: int | None = None, color: bool = False, last: Sequence[int] = (), before: State | None = None
    ) -> str:
        """The board for a screen: `viewer`'s side at the bottom, ANSI colour, the last move marked.

        `before` is the position `last` was played from, where known: a game may name the move from it
        (backgammon writes its hits, `13/7*`), as `before.turn_to_string(last)` does.

        The default is `str(self)`; games override it for a richer picture.
        """
        return str(self)

    def result_text(self) -> str:
        """The result in words, e.g. 'X wins' or 'draw' (empty before the end)."""
        if not self.is_terminal():
            return ""
        r = self.returns()
        names = self.game.player_names
        if r[0] == r[1]:
            return "draw"
        winner = 0 if r[0] > r[1] else 1
        points = abs(r[winner])
        return f"{names[winner]} wins" + (f" ({points:g} points)" if self.game.max_payoff > 1 else "")

    def game_over(self) -> IllegalActionError:
        """The error for move text typed after the end, e.g. 'the game is over: X wins'."""
        return IllegalActionError(f"the game is over: {self.result_text()}")

    def illegal(self, action: object) -> IllegalActionError:
        """The error for applying `action` here, naming it and listing what is legal."""
        if self.is_terminal():
            return IllegalActionError(f"illegal action {action!r}: the game is over")
        if self.is_chance():
            outcomes = [o for o, _ in self.chance_outcomes()]
            return IllegalActionError(f"illegal chance outcome {action!r}; outcomes are {outcomes}")
        legal = self.legal_actions()
        named = ", ".join(f"{a} ({self.action_to_string(a)})" for a in legal)
        return IllegalActionError(f"illegal action {action!r}; legal actions are: {named}")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, State) and type(self) is type(other) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())


class Turn(NamedTuple):
    """A complete continuation of the current turn and the state it leads to."""

    actions: tuple[int, ...]
    afterstate: State


def turns(state: State, distinct: bool = False) -> list[Turn]:
    """Every complete continuation of the current turn from `state`, in action order.

    A turn ends at the first state whose mover differs from `state`'s, or at a chance or
    terminal node. `distinct=True` keeps the first Turn for each afterstate key. At chance
    and terminal nodes there is nothing to play: [].
    """
    if state.is_terminal() or state.is_chance():
        return []
    mover = state.current_player
    found: list[Turn] = []
    stack: list[tuple[tuple[int, ...], State]] = [((), state)]
    while stack:
        prefix, node = stack.pop()
        children = []
        for action in node.legal_actions():
            child = node.apply(action)
            actions = prefix + (action,)
            if child.current_player == mover:
                children.append((actions, child))
            else:
                found.append(Turn(actions, child))
        stack.extend(reversed(children))
    found.sort(key=lambda t: t.actions)
    if not distinct:
        return found
    seen: set[Hashable] = set()
    unique = []
    for t in found:
        k = t.afterstate.key()
        if k not in seen:
            seen.add(k)
            unique.append(t)
    return unique


def generic_perft(state: State, depth: int) -> int:
    """Count turn sequences of `depth` complete turns by enumerating turns()."""
    if depth == 0:
        return 1
    if state.is_chance():
        raise ValueError("perft is defined for deterministic games; this state is a chance node")
    if depth == 1:
        return len(turns(state))
    return sum(generic_perft(t.afterstate, depth - 1) for t in turns(state))


def perft(state: State, depth: int) -> int:
    """Number of sequences of `depth` complete turns from `state` (different paths counted apart)."""
    if depth < 0:
        raise ValueError(f"perft depth must be >= 0, got {depth}")
    return state.game.perft(state, depth)


def as_action(action: object, state: State) -> int:
    """`action` as a plain int (numpy integers accepted); IllegalActionError for anything else."""
    try:
        return operator.index(action)  # type: ignore[arg-type]
    except TypeError:
        raise state.illegal(action) from None


def split_turns(state: State, actions: Sequence[int]) -> list[tuple[State, tuple[int, ...]]]:
    """Group a sequence of steps (decisions and chance outcomes) into (state at its start, turn) pairs."""
    out: list[tuple[State, tuple[int, ...]]] = []
    current: list[int] = []
    turn_start = state
    for a in actions:
        if not current:
            turn_start = state
        mover = state.current_player
        state = state.apply(a)
        current.append(a)
        if state.current_player != mover:
            out.append((turn_start, tuple(current)))
            current = []
    if current:
        out.append((turn_start, tuple(current)))
    return out


def apply_all(state: State, actions: Sequence[int]) -> State:
    """The state after applying `actions` one after another."""
    for a in actions:
        state = state.apply(a)
    return state


def sample_outcome(state: State, rng: random.Random) -> int:
    """A chance outcome drawn by its probability."""
    outcomes = state.chance_outcomes()
    r = rng.random()
    acc = 0.0
    for outcome, p in outcomes:
        acc += p
        if r < acc:
            return outcome
    return outcomes[-1][0]


def derive_seed(*parts: object) -> int:
    """A 63-bit seed from any JSON-able parts: the same in every process, run and layer."""
    digest = hashlib.sha256(json.dumps(parts).encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1
