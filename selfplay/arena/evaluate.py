"""The one evaluation loop: schedule, play only the missing games, store, count, rate, plot.

`play_scheduled` is what the arena CLI, SPRT and the learners' evaluations all run: tasks
whose (pairing, game index) the store already holds under the schedule's key, or whose game
(`store.game_key`: game, agents by seat, chance seed, opening) it holds under any key, are skipped,
the rest are played (in worker processes when asked) and stored as they finish. `Tally`
counts a pairing's results from its first agent's side. `ArenaEvaluator` is the `evaluate`
callback the learners receive (training/evaluation.py): it rates a checkpoint against
opponents through that loop, fits the run's Elo by step and draws the run's Elo plot; with `luck` (a reference
evaluator's spec, backgammon) each match also gets its luck-adjusted ppg ± s.e. (selfplay/arena/luck.py).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from games.agent import Agent
from games.base import derive_seed
from games.spec import GameSpec
from selfplay.arena import ratings
from selfplay.arena.luck import is_backgammon, make_evaluator, stored_lucks
from selfplay.arena.match import GameRecord
from selfplay.arena.plots import plot_curves
from selfplay.arena.runner import Task, TaskKeys, check_specs, play_tasks, schedule
from selfplay.arena.stats import points_per_game, ppg_text
from selfplay.arena.store import Store, StoredGame
from training.evaluation import EvalReport, EvalRequest, MatchSummary


def play_scheduled(
    store: Store,
    key: str,
    tasks: Iterable[Task],
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    chunk: int = 1,
    identities: dict[str, str] | None = None,
) -> Iterator[tuple[Task, GameRecord]]:
    """Play the tasks the store lacks under schedule `key`, storing each game as it finishes.

    This process (the driver) writes the store; workers (local or Ray, `training.parallel`) only
    return games. A task the store already holds is never handed out (neither under this key nor, by
    its game key, under any other), and a retried task's game arrives once, so no game is stored twice.
    `identities` ({spec: agent identity}, as `check_specs` returns them) saves making each agent once more.
    """
    done = store.done(key)
    stored = store.game_keys()
    task_key = TaskKeys(identities)
    todo = (t for t in tasks if (t.pairing, t.game_index) not in done and task_key(t) not in stored)
    results = play_tasks(todo, workers, backend, ray_address, chunk)
    try:
        for task, record in results:
            store.record(record, run=key, pairing=task.pairing, game_index=task.game_index)
            yield task, record
    finally:
        results.close()  # stops the worker pool when the caller stops early (SPRT)


@dataclass
class Tally:
    """One pairing's results from its first agent's side: W/D/L, points, losses by colour."""

    wins: int = 0
    draws: int = 0
    losses: int = 0
    points: float = 0.0
    losses_by_colour: list[int] = field(default_factory=lambda: [0, 0])
    payoffs: list[float] = field(default_factory=list)  # the first agent's payoff in each game
    pairs: list[int | None] = field(default_factory=list)  # each game's colour-swapped pair, where known

    def add(self, a_player: int, payoffs: tuple[float, float], pair: int | None = None) -> float:
        """Count one game where the first agent was `a_player`; its score (1, ½ or 0)."""
        mine, theirs = payoffs[a_player], payoffs[1 - a_player]
        self.points += mine
        self.payoffs.append(mine)
        self.pairs.append(pair)
        if mine > theirs:
            self.wins += 1
            return 1.0
        if mine < theirs:
            self.losses += 1
            self.losses_by_colour[a_player] += 1
            return 0.0
        self.draws += 1
        return 0.5

    def add_stored(self, game: StoredGame) -> float:
        """Count a stored game of a scheduled pairing (the first agent plays player game_index % 2)."""
        return self.add(int(game.game_index or 0) % 2, game.payoffs, game.pair)

    def summary(self, opponent: str) -> MatchSummary:
        """As the learners' MatchSummary."""
        return MatchSummary(opponent, self.wins, self.draws, self.losses, self.points, tuple(self.losses_by_colour))  # type: ignore[arg-type]

    def text(self) -> str:
        """'+W =D -L'."""
        return f"+{self.wins} ={self.draws} -{self.losses}"

    def ppg(self) -> str:
        """The first agent's points per game ± standard error (stats.ppg_text)."""
        return ppg_text(self.payoffs, self.pairs)


def head_to_head(stored: Iterable[StoredGame]) -> dict[tuple[str, str], Tally]:
    """Each pair of agents' games counted from the side of the first by name: {(a, b): Tally}.

    Colour-swapped pairs are told apart by (run, pairing, pair), so games of different arena runs
    never share a pair and the ppg error stays paired where every game has its partner.
    """
    tallies: dict[tuple[str, str], Tally] = {}
    pair_ids: dict[tuple[object, ...], int] = {}
    for g in stored:
        a, b = sorted(g.agents)
        if a == b:
            continue
        pair = None if g.pair is None else pair_ids.setdefault((g.run, g.pairing, g.pair), len(pair_ids))
        tallies.setdefault((a, b), Tally()).add(g.agents.index(a), g.payoffs, pair)
    return dict(sorted(tallies.items()))


def format_head_to_head(tallies: dict[tuple[str, str], Tally]) -> str:
    """One line per pair of agents: games, the first's W/D/L, win %, ppg ± one standard error."""
    lines = ["head to head (from the first agent's side; ppg ± one standard error, paired by shared dice)"]
    for (a, b), t in tallies.items():
        n = t.wins + t.draws + t.losses
        lines.append(f"{a} vs {b}: {n} games  {t.text()}  wins {100 * t.wins / n:.1f}%  {t.ppg()}")
    return "\n".join(lines)


def ratings_by_step(
    store: Store, game_name: str, marker: re.Pattern[str], anchor: str = "random"
) -> tuple[dict[int, tuple[float, float]], dict[str, tuple[float, float]]]:
    """({step: (Elo, ±95 %)} of agents whose identity `marker` matches (group 1: the step), {other agent: same})."""
    table = ratings.fit(store, game_name, anchor=anchor)
    steps, others = {}, {}
    for r in table.ratings:
        m = marker.search(r.agent)
        if m:
            steps[int(m.group(1))] = (r.elo, r.ci95)
        else:
            others[r.agent] = (r.elo, r.ci95)
    return dict(sorted(steps.items())), others


class ArenaEvaluator:
    """The learners' `evaluate` callback: arena matches of a checkpoint, stored, rated and plotted."""

    def __init__(
        self,
        game: GameSpec,
        agent_spec: Callable[[Path], str],
        db: str | Path,
        checkpoints: str | Path,
        plot: str | Path | None = None,
        title: str = "",
        label: str = "candidate",
        xlabel: str = "iteration",
        openings: str = "auto",
        workers: int = 1,
        progress: bool = True,
        backend: str = "local",
        ray_address: str | None = None,
        luck: str | None = None,
    ):
        if luck and not is_backgammon(game.name):
            raise ValueError(f"luck-adjusted evaluation is for backgammon, not {game}")
        self.game = game
        self.luck = luck or None  # the luck's reference evaluator, made on first use
        self._luck_agent: Agent | None = None
        self.agent_spec = agent_spec  # checkpoint -> the spec it plays as, e.g. "az:PATH,sims=0"
        self.db = Path(db)
        # a run's checkpoints are named iter-N.pt in its checkpoints folder; N is the step
        self.marker = re.compile(re.escape(Path(checkpoints).as_posix()) + r"/iter-(\d+)\.pt")
        self.plot = Path(plot) if plot else None
        self.title, self.label, self.xlabel = title, label, xlabel
        self.openings, self.workers, self.progress = openings, workers, progress
        self.backend, self.ray_address = backend, ray_address

    def __call__(self, request: EvalRequest) -> EvalReport:
        """Play every opponent's missing games, count them, refit the run's Elo, redraw its plot."""
        candidate = self.agent_spec(request.candidate)
        matches: dict[str, MatchSummary] = {}
        total = sum(o.games for o in request.opponents)
        anchors = [o.spec for o in request.opponents if o.spec]
        anchor = "random" if "random" in anchors else (anchors[0] if anchors else "random")
        with Store(self.db) as store, tqdm(
            total=total, desc=f"{request.step} eval", unit="game", disable=not self.progress, leave=False
        ) as bar:  # fmt: skip
            for k, opponent in enumerate(request.opponents):
                if opponent.games == 0:
                    continue
                spec = opponent.spec or self.agent_spec(opponent.checkpoint)  # type: ignore[arg-type]
                key = f"{request.run}:{k}"
                tasks = schedule(self.game, [(candidate, spec)], opponent.games, derive_seed(*request.seed, k),
                                 self.openings)  # fmt: skip
                task_key = TaskKeys(check_specs(self.game, [candidate, spec]))
                for _ in play_scheduled(store, key, tasks, self.workers, self.backend, self.ray_address,
                                        identities=task_key.identities):  # fmt: skip
                    bar.update(1)
                tally = Tally()
                by_key = {task_key(t): t for t in tasks}  # a game stored by another schedule counts once, here too
                played = store.games_by_key(set(by_key))
                for g in played:
                    t = by_key[g.game_key]  # type: ignore[index]
                    tally.add(t.a_player, g.payoffs, t.pair)
                matches[opponent.name] = tally.summary(opponent.name)
                if self.luck is not None:
                    matches[opponent.name] = self.with_luck(matches[opponent.name], store, played, by_key)
            elo, others = ratings_by_step(store, str(self.game), self.marker, anchor)
        baselines = {a: v[0] for a, v in others.items() if a in anchors}
        if self.plot is not None:
            curves = {self.label: (list(elo), [v[0] for v in elo.values()], [v[1] for v in elo.values()])}
            plot_curves(self.plot, curves, baselines, self.xlabel, "Elo (arena, Bradley-Terry)", self.title)
        return EvalReport(matches, elo, baselines)

    def with_luck(
        self, summary: MatchSummary, store: Store, played: list[StoredGame], by_key: dict[str | None, Task]
    ) -> MatchSummary:
        """`summary` with the candidate's luck-adjusted ppg ± s.e. and the raw ppg's s.e., paired as the games are
        (a match's payoff is ±1, so its luck in match-winning chance counts twice)."""
        if self._luck_agent is None:
            assert self.luck is not None
            self._luck_agent = make_evaluator(self.luck, self.game.make())
        lucks = stored_lucks(self._luck_agent, played, store)
        raw, adjusted, pairs = [], [], []
        for g in played:
            t, luck = by_key[g.game_key], lucks[g.id]
            scale = 2.0 if "match=" in g.game else 1.0
            raw.append(g.payoffs[t.a_player])
            adjusted.append(raw[-1] - scale * (luck.luck[t.a_player] - luck.luck[1 - t.a_player]))
            pairs.append(t.pair)
        luck_ppg = points_per_game(adjusted, pairs)
        return dataclasses.replace(summary, luck_ppg=luck_ppg, ppg_se=points_per_game(raw, pairs)[1])
