"""The match runner: `play_game` and `play_match`, the one loop every evaluation uses.

The arena, evaluations during training and the benchmarks all extend these two calls
instead of writing their own game loop. Chance outcomes are drawn from the game's own
seeded generator, so two games with the same seed see the same dice whatever the agents
do; `play_match` plays colour-swapped pairs that share a seed (duplicate dice) and an opening.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from games import Game, IllegalActionError, State
from games.base import sample_outcome
from games.spec import GameSpec
from selfplay.agents import Agent, agent_name


@dataclass
class GameRecord:
    """One finished game: who played, every move in notation, the result and the timings."""

    game: str  # the game's canonical spec, as text (str(games.spec.GameSpec.of(game))): what the store keeps
    agents: tuple[str, str]  # agent names by player (0 moves first)
    seed: int
    opening: list[str]  # the forced opening moves, in notation (also the start of `moves`)
    moves: list[str]  # every decision and chance outcome in notation, in order
    actions: list[int]  # the same steps as ids, for exact replay
    players: list[int]  # who took each step: 0, 1, or games.CHANCE
    move_seconds: list[float]  # thinking time per agent decision, in order
    payoffs: tuple[float, float]
    result: str  # "1-0", "0-1" or "1/2-1/2" (player 0 first)
    started: str  # ISO 8601, UTC
    finished: str
    extra: dict[str, Any] = field(default_factory=dict)
    game_options: dict[str, Any] = field(default_factory=dict)  # the game's resolved options (game.options)
    cube_value: int | None = None  # the cube at the end (games with a doubling cube), else None
    score: tuple[int, int] | None = None  # the match score at the end (points of player 0, of player 1), else None

    @property
    def num_decisions(self) -> int:
        """Agent decisions taken (chance outcomes and opening moves not counted)."""
        return len(self.move_seconds)

    def winner(self) -> int | None:
        """0 or 1 for the winning player, None for a draw."""
        if self.payoffs[0] > self.payoffs[1]:
            return 0
        if self.payoffs[1] > self.payoffs[0]:
            return 1
        return None


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def _result_text(payoffs: tuple[float, float]) -> str:
    if payoffs[0] > payoffs[1]:
        return "1-0"
    if payoffs[1] > payoffs[0]:
        return "0-1"
    return "1/2-1/2"


def play_game(
    game: Game,
    agents: Sequence[Agent],
    seed: int,
    opening: Sequence[int] | None = None,
    max_steps: int = 1_000_000,
    move_time_limit: float | None = None,
    forfeits: bool = False,
) -> GameRecord:
    """Play one game: agents[p] moves for player p; chance from random.Random(seed).

    `opening` is a sequence of actions (decisions or chance outcomes) played first from the
    initial state, e.g. a checkers ballot or a seeded random first move. An agent that returns
    an illegal action raises IllegalActionError naming the agent — or, with `forfeits=True`
    (the arena), an agent that plays an illegal action, raises, or takes longer than
    `move_time_limit` seconds for a move (measured after it returns) loses the game: payoff
    -1 / +1 and the reason in `record.extra["forfeit"]`.
    """
    if len(agents) != game.num_players:
        raise ValueError(f"{game.name} needs {game.num_players} agents, got {len(agents)}")
    rng = random.Random(seed)
    names = (agent_name(agents[0]), agent_name(agents[1]))
    started = _now()
    state: State = game.initial_state()
    moves: list[str] = []
    actions: list[int] = []
    players: list[int] = []
    seconds: list[float] = []

    def step(action: int) -> None:
        nonlocal state
        moves.append(state.action_to_string(action))
        actions.append(action)
        players.append(state.current_player)
        state = state.apply(action)

    for action in opening or ():
        step(action)
    opening_text = list(moves)
    forfeit: str | None = None
    forfeiter, kind = -1, ""
    for _ in range(max_steps):
        if state.is_terminal():
            break
        if state.is_chance():
            step(sample_outcome(state, rng))
            continue
        player = state.current_player
        t0 = time.perf_counter()
        try:
            action = agents[player].act(state)
        except Exception as e:
            if not forfeits:
                raise
            forfeit, forfeiter, kind = f"crashed: {type(e).__name__}: {e}", player, "crash"
            break
        finally:
            seconds.append(time.perf_counter() - t0)
        if move_time_limit is not None and seconds[-1] > move_time_limit:
            forfeit, forfeiter, kind = (
                f"took {seconds[-1]:.3f} s for a move (limit {move_time_limit:g} s)",
                player,
                "time",
            )
            break
        try:
            step(action)
        except IllegalActionError as e:
            if not forfeits:
                raise IllegalActionError(f"agent {names[player]!r} (player {player}) played: {e}") from None
            forfeit, forfeiter, kind = f"illegal move: {e}", player, "illegal"
            break
    else:
        raise RuntimeError(f"{game.name}: game from seed {seed} did not end within {max_steps} steps")
    if forfeit is None:
        payoffs = state.returns()
    else:
        payoffs = (-1.0, 1.0) if forfeiter == 0 else (1.0, -1.0)
    extra = (
        {}
        if forfeit is None
        else {"forfeit": f"player {forfeiter} ({names[forfeiter]}) {forfeit}", "forfeit_kind": kind}
    )
    return GameRecord(
        game=str(GameSpec.of(game)),
        agents=names,
        seed=seed,
        opening=opening_text,
        moves=moves,
        actions=actions,
        players=players,
        move_seconds=seconds,
        payoffs=(float(payoffs[0]), float(payoffs[1])),
        result=_result_text(payoffs),
        started=started,
        finished=_now(),
        extra=extra,
        game_options=dict(game.options),
        **final_facts(state),
    )


def final_facts(state: State) -> dict[str, Any]:
    """{cube_value, score} of a final state, for games with the doubling cube (`state.cube`); else {}."""
    cube = state.cube
    if cube is None:
        return {}
    return {"cube_value": cube.value, "score": (int(cube.score[0]), int(cube.score[1]))}


@dataclass
class MatchResult:
    """A match between agent a and agent b, from a's point of view."""

    agent_a: str
    agent_b: str
    records: list[GameRecord]
    a_player: list[int]  # which player agent a was in each game

    @property
    def n_games(self) -> int:
        """Games played."""
        return len(self.records)

    @property
    def wins(self) -> int:
        """Games agent a won."""
        return sum(r.winner() == p for r, p in zip(self.records, self.a_player, strict=True))

    @property
    def losses(self) -> int:
        """Games agent a lost."""
        return sum(r.winner() == 1 - p for r, p in zip(self.records, self.a_player, strict=True))

    @property
    def draws(self) -> int:
        """Drawn games."""
        return sum(r.winner() is None for r in self.records)

    @property
    def points(self) -> float:
        """Agent a's total payoff (gammons count double in backgammon)."""
        return sum(r.payoffs[p] for r, p in zip(self.records, self.a_player, strict=True))

    @property
    def score(self) -> float:
        """Agent a's score fraction: (wins + draws / 2) / games."""
        return (self.wins + 0.5 * self.draws) / self.n_games if self.records else 0.0

    def by_colour(self) -> dict[int, tuple[int, int, int]]:
        """{player: (wins, draws, losses)} for agent a playing as that player."""
        out = {}
        for p in (0, 1):
            rs = [r for r, q in zip(self.records, self.a_player, strict=True) if q == p]
            out[p] = (
                sum(r.winner() == p for r in rs),
                sum(r.winner() is None for r in rs),
                sum(r.winner() == 1 - p for r in rs),
            )
        return out

    def summary(self) -> str:
        """One line: a vs b, W-D-L, score and points per game."""
        ppg = self.points / self.n_games if self.records else 0.0
        return (
            f"{self.agent_a} vs {self.agent_b}: +{self.wins} ={self.draws} -{self.losses} "
            f"score {self.score:.3f} points/game {ppg:+.3f} ({self.n_games} games)"
        )


def pair_seed(seed: int, pair: int) -> int:
    """The chance seed shared by both games of colour-swapped pair `pair`."""
    return random.Random(seed * 1_000_003 + pair).getrandbits(63)


def play_match(
    game: Game,
    agent_a: Agent,
    agent_b: Agent,
    n_games: int,
    seed: int,
    openings: Sequence[Sequence[int]] | None = None,
    store: Any = None,
    progress: Callable[[GameRecord, MatchResult], None] | None = None,
) -> MatchResult:
    """Play `n_games` between a and b in colour-swapped pairs (a is player 0 in even games).

    Both games of a pair share their chance seed (duplicate dice) and their opening
    (`openings[pair % len(openings)]`). Each record goes to `store.record(record)` when a
    store is given; `progress(record, result_so_far)` is called after every game.
    """
    if n_games < 1:
        raise ValueError(f"n_games must be >= 1, got {n_games}")
    result = MatchResult(agent_name(agent_a), agent_name(agent_b), [], [])
    for i in range(n_games):
        pair, a_player = divmod(i, 2)
        opening = openings[pair % len(openings)] if openings else None
        seats = (agent_a, agent_b) if a_player == 0 else (agent_b, agent_a)
        record = play_game(game, seats, pair_seed(seed, pair), opening=opening)
        record.extra["pair"] = pair
        result.records.append(record)
        result.a_player.append(a_player)
        if store is not None:
            store.record(record)
        if progress is not None:
            progress(record, result)
    return result
