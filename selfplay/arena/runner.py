"""Arena schedules: round robins and gauntlets, played in worker processes, stored as they finish.

A schedule is a list of `Task`s, each one game fully determined by the arena's seed: which
pairing, which game of it, the specs in seat order, the chance seed (shared by both games of
a colour-swapped pair: duplicate dice), the opening and the agents' seeds. Workers (local
processes or Ray tasks, through `training.parallel`) receive tasks (the game's `GameSpec` and agent
spec strings, never agent or game objects), keep one agent per spec, reseed it for every game, and send back the finished
`GameRecord`; the parent (the driver) stores it. So the same command gives the
same games whatever the number of workers, and `--resume` plays exactly the missing ones.
The agents of a schedule are canonical specs in sorted order (`pairings`), so the same agents typed in
another order or spelling are the same schedule, with the same key and the same games.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import random
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import games
from games.base import derive_seed, sample_outcome
from games.spec import GameSpec
from selfplay.agents import Agent, canonical_spec, make_agent
from selfplay.arena.match import GameRecord, pair_seed, play_game
from selfplay.arena.store import game_key
from training.parallel import make_backend


@dataclass(frozen=True)
class Task:
    """One scheduled game."""

    game: GameSpec  # the game: name and options
    pairing: int
    game_index: int
    specs: tuple[str, str]  # by player: specs[0] moves first
    a_player: int  # which player the pairing's first agent is
    seed: int  # chance seed, shared by the two games of a pair
    agent_seeds: tuple[int, int]
    opening: tuple[int, ...]
    move_time_limit: float | None

    @property
    def pair(self) -> int:
        """Index of the colour-swapped pair within the pairing."""
        return self.game_index // 2


def canonical_specs(specs: Iterable[str], what: str = "--agents") -> list[str]:
    """Each spec's canonical text (`selfplay.agents.canonical_spec`), sorted; ValueError naming an agent given twice."""
    seen: dict[str, str] = {}
    for text in specs:
        canonical = str(canonical_spec(text))
        if canonical in seen:
            same = f" ({seen[canonical]!r} and {text!r} are both {canonical})" if seen[canonical] != text else ""
            raise ValueError(f"{what} lists the same agent twice{same}; give each agent once")
        seen[canonical] = text
    return sorted(seen)


def pairings(specs: Sequence[str], gauntlet: str | None = None) -> list[tuple[str, str]]:
    """Round robin over `specs`, or the gauntlet challenger against each of them, in canonical sorted order.

    Specs are written canonically and sorted first, so the pairings (and with them every game's seeds, and
    the schedule's key) do not depend on the order or spelling the agents were given in.
    """
    specs = sorted({str(canonical_spec(s)) for s in specs})
    if gauntlet is not None:
        gauntlet = str(canonical_spec(gauntlet))
        others = [s for s in specs if s != gauntlet]
        if not others:
            raise ValueError("--gauntlet needs at least one other agent in --agents")
        return [(gauntlet, s) for s in others]
    if len(specs) < 2:
        raise ValueError("--agents needs at least two agent specs")
    return list(itertools.combinations(specs, 2))


def parse_openings(text: str) -> tuple[str, int]:
    """('auto'|'none'|'random', K) from 'auto', 'none' or 'random:K'."""
    if text in ("auto", "none"):
        return text, 0
    kind, _, k = text.partition(":")
    if kind == "random" and k.isdigit() and int(k) > 0:
        return "random", int(k)
    raise ValueError(f"--openings must be 'auto', 'none' or 'random:K' (K decisions), got {text!r}")


def random_opening(game: games.Game, k: int, seed: int) -> tuple[int, ...]:
    """k seeded random decisions (with any chance outcomes between them) from the start."""
    rng = random.Random(seed)
    state = game.initial_state()
    actions: list[int] = []
    decisions = 0
    while decisions < k and not state.is_terminal():
        if state.is_chance():
            a = sample_outcome(state, rng)
        else:
            a = rng.choice(state.legal_actions())
            decisions += 1
        nxt = state.apply(a)
        if nxt.is_terminal():
            break
        actions.append(a)
        state = nxt
    return tuple(actions)


def opening_for(game: games.Game, mode: str, k: int, seed: int, pairing: int, pair: int) -> tuple[int, ...]:
    """The opening of pair `pair` of `pairing`: the game's book (shuffled by seed), random, or none."""
    if mode == "random":
        return random_opening(game, k, derive_seed("opening", seed, pairing, pair))
    if mode == "auto":
        book = list(game.opening_book())
        if book:
            random.Random(derive_seed("book", seed, pairing)).shuffle(book)
            return tuple(book[pair % len(book)])
    return ()


def schedule(
    spec: GameSpec,
    pairs_of_specs: Sequence[tuple[str, str]],
    n_games: int,
    seed: int,
    openings: str = "auto",
    move_time_limit: float | None = None,
) -> list[Task]:
    """Every game of the schedule of game `spec`, pairing by pairing, in colour-swapped pairs."""
    if n_games < 1:
        raise ValueError(f"--games must be >= 1, got {n_games}")
    game = spec.make()
    mode, k = parse_openings(openings)
    tasks = []
    for p, (a, b) in enumerate(pairs_of_specs):
        for i in range(n_games):
            tasks.append(make_task(game, spec, p, i, a, b, seed, mode, k, move_time_limit))
    return tasks


def make_task(
    game: games.Game,
    spec: GameSpec,
    pairing: int,
    i: int,
    a: str,
    b: str,
    seed: int,
    mode: str,
    k: int,
    move_time_limit: float | None,
) -> Task:
    """Game `i` of `pairing` between specs a and b (`game` is the game `spec` makes: it gives the opening)."""
    pair, a_player = divmod(i, 2)
    specs = (a, b) if a_player == 0 else (b, a)
    return Task(
        game=spec,
        pairing=pairing,
        game_index=i,
        specs=specs,
        a_player=a_player,
        seed=pair_seed(derive_seed("chance", seed, pairing), pair),
        agent_seeds=(derive_seed("agent", seed, pairing, i, 0), derive_seed("agent", seed, pairing, i, 1)),
        opening=opening_for(game, mode, k, seed, pairing, pair),
        move_time_limit=move_time_limit,
    )


def run_key(*config: object) -> str:
    """A short name for a schedule's configuration, so `--resume` finds its games."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:12]


class AgentCache:
    """One game per GameSpec and one agent per (game, agent spec) in a process, reseeded before every game."""

    def __init__(self) -> None:
        self.agents: dict[tuple[GameSpec, str], Agent] = {}
        self.games: dict[GameSpec, games.Game] = {}

    def get(self, game_spec: GameSpec, spec: str, seed: int) -> Agent:
        """The agent for `spec` playing `game_spec`, its random stream restarted from `seed`."""
        if game_spec not in self.games:
            self.games[game_spec] = game_spec.make()
        game = self.games[game_spec]
        key = (game_spec, spec)
        if key not in self.agents:
            self.agents[key] = make_agent(spec, game, seed=seed)
        agent = self.agents[key]
        agent.reseed(seed)
        return agent

    def close(self) -> None:
        """Close every agent."""
        for agent in self.agents.values():
            agent.close()
        self.agents.clear()


def play_task(task: Task, cache: AgentCache) -> GameRecord:
    """Play one scheduled game."""
    if task.specs[0] == task.specs[1]:
        raise ValueError(f"a pairing needs two different agents, got {task.specs[0]!r} twice")
    agents = [cache.get(task.game, task.specs[p], task.agent_seeds[p]) for p in (0, 1)]
    record = play_game(
        cache.games[task.game],
        agents,
        task.seed,
        opening=task.opening,
        move_time_limit=task.move_time_limit,
        forfeits=True,
    )
    record.extra["pair"] = task.pair
    return record


RAY_CHUNK = 4  # games per Ray task by default (docs/RESULTS.md: the overhead measurement)

_worker_cache: AgentCache | None = None


def worker_play(task: Task) -> GameRecord:
    """A worker's entry (local process or Ray task): play one task with the process's agent cache."""
    global _worker_cache
    if _worker_cache is None:
        _worker_cache = AgentCache()
    return play_task(task, _worker_cache)


def play_tasks(
    tasks: Iterable[Task],
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    chunk: int = 1,
) -> Iterator[tuple[Task, GameRecord]]:
    """Play tasks in this process (local, workers=1) or through a backend, yielding results as they finish.

    `workers` 0 means every core (local) or every CPU of the cluster (ray); `chunk` tasks go to a
    worker at a time. Each task carries its seeds, so the records do not depend on any of these.
    """
    if workers < 0:
        raise ValueError(f"--workers must be >= 0 (0: every CPU), got {workers}")
    if backend == "local" and workers == 1:
        cache = AgentCache()
        try:
            for task in tasks:
                yield task, play_task(task, cache)
        finally:
            cache.close()
        return
    todo: list[Task] = []  # read lazily (SPRT stops early): the backend pulls tasks as workers free up

    def feed() -> Iterator[Task]:
        for task in tasks:
            todo.append(task)
            yield task

    with make_backend(backend, workers, ray_address) as pool:
        results = pool.map(worker_play, feed(), chunk=chunk)
        try:
            for index, record in results:
                yield todo[index], record
        finally:
            results.close()  # type: ignore[attr-defined]


def check_specs(game_spec: GameSpec, specs: Iterable[str]) -> dict[str, str]:
    """Make (and close) every agent once, so config mistakes stop the run before any game: {spec: its identity}."""
    game = game_spec.make()
    identities = {}
    for spec in specs:
        agent = make_agent(spec, game, seed=0)
        identities[spec] = agent.identity
        agent.close()
    return identities


class TaskKeys:
    """Each task's game key (`store.game_key`): the agents' identities (made once per spec, where not given)."""

    def __init__(self, identities: dict[str, str] | None = None):
        self.identities = dict(identities or {})
        self.games: dict[GameSpec, str] = {}

    def __call__(self, task: Task) -> str | None:
        if task.game not in self.games:
            self.games[task.game] = str(GameSpec.of(task.game.make()))
        for spec in task.specs:
            if spec not in self.identities:
                self.identities.update(check_specs(task.game, [spec]))
        agents = (self.identities[task.specs[0]], self.identities[task.specs[1]])
        return game_key(self.games[task.game], agents, task.seed, task.opening)
