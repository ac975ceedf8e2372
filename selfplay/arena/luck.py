"""Luck-adjusted results for backgammon pairings: each roll's luck by a reference evaluator taken off the result.

**The luck of a roll** (gnubg's definition): the evaluator's value, for the player who moves after the roll (the
roller), of the position after that roll (the roller's best play by the evaluator), minus the probability-weighted
mean of the same value over every roll that could have come (`mcts.rollout.roll_lucks`: one `Game.roll_batch` of all
21 rolls' plays and one call of the evaluator's static values, `Agent.afterstate_values`; an evaluator without them
is asked `evaluate_many`). It is taken in the unit of the result:

- cubeless games: the cubeless equity (points; win/loss scoring: P(win) − P(lose));
- money play: the cube's value at the roll times the cubeless equity, or times P(win) − P(lose) where gammons do
  not count (the Jacoby rule with the cube not turned, win/loss scoring): the cube is not in the evaluator, so the
  luck is cubeless luck scaled by the stake in play;
- matches: the match-winning chance (MWC) at the score if the game were played out at the cube's value (the
  evaluator's win/gammon chances through the shipped match equity table, `equity.dead_mwc`), the result being the
  match share (1 won, 0 lost).

**A game's luck** L_p is the sum of the luck of player p's own rolls (the opening roll counts for whoever moves
after it); rolls inside a scheduled opening (chosen by the schedule, not thrown) are left out. The luck-adjusted
result of seat a is

    adjusted_a = result_a − (L_a − L_b)      (b = 1 − a; result: points won, or the match share)

**Why its expectation is the raw one.** The luck of a player's roll for the other side is its negative (the values
are zero-sum, MWC complementary), so L_a − L_b = Σ_t ℓ_t, the luck of every roll from seat a's side. Each ℓ_t is a
function of the position before roll t (and the stake then: cube value, score, both fixed before the roll) and of
the roll, centred on the roll's own distribution: E[ℓ_t | everything before roll t] = 0, whatever the players do,
whatever the evaluator (it needs no model of play: the dice are fair and independent of the past). The ℓ_t are a
bounded martingale difference sequence over a game whose length has finite expectation, so E[Σ ℓ_t] = 0 (optional
stopping) and E[adjusted_a] = E[result_a]: the adjusted mean estimates the same expected points (or match share)
as the raw one. The evaluator decides only how much variance is left: with a perfect one and perfect play the
result telescopes to the evaluator's value of the start (after each roll the value is the next position's, so
result = V_0 + Σ ℓ_t exactly) and every game scores the same; with perfect play the rest is the players' errors.

The luck is cached in the store (schema v5, table `luck`: game id, evaluator, each seat's luck, rolls valued) under
`evaluator_key` (the method and the evaluator's identity, a checkpoint's hash included), so it is computed once per
game and evaluator. `luck_head_to_head` gives each pair of agents the raw and the adjusted ppg (or match share) with
their standard errors, clustered over colour-swapped pairs as the raw table is (`stats.points_per_game`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import games
from games.agent import Agent
from games.backgammon.equity import MatchEquityTable, Probabilities, dead_mwc, match_score_of
from games.backgammon.state import BackgammonState
from games.base import CHANCE, Game, State
from games.spec import GameSpec
from mcts.rollout import roll_values, start_player
from selfplay.agents import make_agent
from selfplay.arena.stats import points_per_game
from selfplay.arena.store import Store, StoredGame

DEFAULT_AGENT = "td:builtin,ply=0"
METHOD = "luck-v1"  # the cache key's prefix: a change to the definition above is a new key, never a stale entry
BATCH = 256  # chance nodes valued in one call of `roll_values` (it batches 32 at a time inside)


class LuckError(ValueError):
    """Luck that cannot be taken: not backgammon, or an evaluator that cannot value the rolls."""


@dataclass(frozen=True)
class Roll:
    """One roll of a game to value: its chance node (in the evaluator's cubeless game), the roll, and its stake."""

    node: State  # the chance node as the evaluator's (cubeless) game sees it
    outcome: int  # the roll that came (its chance outcome id)
    roller: int  # the player who moves after it
    seat: int  # whose luck it is (the roller)
    cube: int = 1  # the cube's value at the roll (money: the stake; a match: the game's cube)
    kind: str = "equity"  # 'equity', 'wins' (gammons do not count) or 'mwc' (a match)
    state: State | None = None  # the real (cube) state, for the match score


@dataclass(frozen=True)
class GameLuck:
    """One game's luck: each seat's sum over its own rolls (points, or MWC in a match) and the rolls valued."""

    luck: tuple[float, float]
    rolls: int

    def adjusted(self, seat: int, result: float) -> float:
        """`result` (seat's points or match share) less the seat's luck net of the opponent's."""
        return result - (self.luck[seat] - self.luck[1 - seat])


def is_backgammon(game: Game | str) -> bool:
    """Whether a game (or a stored game's spec text) is backgammon, with or without the cube."""
    name = game if isinstance(game, str) else game.name
    return name.split(",")[0] == "backgammon"


def evaluator_game(game: Game) -> Game:
    """The cubeless game the evaluator values rolls in: the game itself without the cube, else plain backgammon."""
    if not is_backgammon(game):
        raise LuckError(f"luck is taken for backgammon only, not {game.name!r}")
    return game if game.cube is None else games.make("backgammon")


def make_evaluator(spec: str, game: Game, seed: int = 0) -> Agent:
    """The reference evaluator of spec `spec` for `game`'s rolls (made for its cubeless twin, `evaluator_game`);
    LuckError at once for an agent that cannot value them (one roll is valued to find out)."""
    twin = evaluator_game(game)
    agent = make_agent(spec, twin, seed=seed)
    start = twin.initial_state()
    rolls_luck(agent, game_rolls(twin, [start.chance_outcomes()[0][0]], start=start))
    return agent


def evaluator_key(agent: Agent) -> str:
    """The cache key of an evaluator: the method's version and the agent's identity (its checkpoint's hash too)."""
    return f"{METHOD}:{agent.identity or agent.name}"


def _twin(state: State, twin: Game) -> State:
    """A chance node of a cube game as the same board, the same player to roll, in the cubeless game `twin`."""
    if state.cube is None:
        return state
    return BackgammonState(twin, state.boards, CHANCE, state.turn, ())  # type: ignore[attr-defined]


def game_rolls(game: Game, actions: Sequence[int], opening: int = 0, start: State | None = None) -> list[Roll]:
    """Every roll of a game played from `start` (default `game`'s initial state) by `actions`, the first `opening`
    steps (a scheduled opening) left out, with the stake each is valued at."""
    twin = evaluator_game(game)
    rules = game.cube  # the declared cube rules (None without the cube)
    match = rules is not None and rules.kind == "match"
    gammons = getattr(game, "scoring", "gammons") == "gammons"
    jacoby = rules is not None and rules.jacoby
    out = []
    state = game.initial_state() if start is None else start
    for i, a in enumerate(actions):
        if state.is_chance() and i >= opening:
            node = _twin(state, twin)
            roller = start_player(node.apply(a))
            cube = state.cube
            value = 1 if cube is None else int(cube.value)
            if match:
                kind = "mwc"
            elif not gammons or (cube is not None and jacoby and value == 1):
                kind = "wins"  # no gammons in the result: value the rolls without them
            else:
                kind = "equity"
            out.append(Roll(node, a, roller, roller, value, kind, state if match else None))
        state = state.apply(a)
    return out


def _stake_values(values: np.ndarray, roll: Roll, met: MatchEquityTable | None) -> np.ndarray:
    """[K] each outcome's value for the roller in the result's unit, from the evaluator's vectors [K, 1 + 2m]."""
    m = (values.shape[1] - 1) // 2
    if roll.kind == "equity":
        return roll.cube * values[:, 0]
    if roll.kind == "wins":
        if m and not np.isnan(values[:, 1]).any():
            return roll.cube * (values[:, 1] - values[:, 1 + m])
        return roll.cube * values[:, 0]  # an evaluator with no probabilities: its equity (still unbiased)
    if m < 3 or np.isnan(values[:, 1:]).any():
        raise LuckError("luck in a match needs an evaluator with win and gammon chances (td with a levels head)")
    assert roll.state is not None and met is not None
    score = match_score_of(roll.state, roll.roller)
    out = np.empty(len(values))
    for j, v in enumerate(values):
        w = min(max(float(v[1]), 0.0), 1.0)
        wg = min(max(float(v[2]), 0.0), w)
        wb = min(max(float(v[3]), 0.0), wg)
        lg = min(max(float(v[1 + m + 1]), 0.0), 1.0 - w)
        lb = min(max(float(v[1 + m + 2]), 0.0), lg)
        out[j] = dead_mwc(Probabilities(w, wg, wb, lg, lb), score, roll.cube, met)
    return out


def rolls_luck(agent: Agent, rolls: Sequence[Roll]) -> np.ndarray:
    """[N] each roll's luck for its roller in the result's unit (see the module docstring); 0 where none is taken."""
    met = MatchEquityTable.load() if any(r.kind == "mwc" for r in rolls) else None
    out = np.zeros(len(rolls))
    for lo in range(0, len(rolls), BATCH):
        chunk = rolls[lo : lo + BATCH]
        try:
            valued = roll_values(agent, [r.node for r in chunk], [r.roller for r in chunk])
        except ValueError as e:  # RolloutError: an agent with no values
            raise LuckError(str(e).splitlines()[0]) from None
        for i, (roll, values) in enumerate(zip(chunk, valued, strict=True)):
            if values is None:
                continue
            outcomes = roll.node.chance_outcomes()
            stake = _stake_values(values, roll, met)
            k = [o for o, _ in outcomes].index(roll.outcome)
            out[lo + i] = stake[k] - float(np.asarray([p for _, p in outcomes]) @ stake)
    return out


def game_luck(
    agent: Agent, game: Game, actions: Sequence[int], opening: int = 0, start: State | None = None
) -> GameLuck:
    """One game's luck by `agent` from `start` (default the initial state): each seat's sum over its own rolls."""
    rolls = game_rolls(game, actions, opening, start)
    sums = [0.0, 0.0]
    for r, x in zip(rolls, rolls_luck(agent, rolls), strict=True):
        sums[r.seat] += float(x)
    return GameLuck((sums[0], sums[1]), len(rolls))


def games_luck(
    agent: Agent,
    played: Sequence[tuple[Game, Sequence[int], int]],
    progress: Callable[[int], None] | None = None,
) -> list[GameLuck]:
    """The luck of each (game, actions, opening steps) by `agent`, the rolls of several games valued in one batch;
    `progress(n)` after every n games."""
    out: list[GameLuck] = []
    step = max(1, BATCH // 64)  # about 60 rolls a game: a few games fill a batch
    for lo in range(0, len(played), step):
        group = played[lo : lo + step]
        rolls = [game_rolls(g, a, o) for g, a, o in group]
        luck = rolls_luck(agent, [r for rs in rolls for r in rs])
        at = 0
        for rs in rolls:
            sums = [0.0, 0.0]
            for r, x in zip(rs, luck[at : at + len(rs)], strict=True):
                sums[r.seat] += float(x)
            at += len(rs)
            out.append(GameLuck((sums[0], sums[1]), len(rs)))
        if progress is not None:
            progress(len(group))
    return out


def stored_lucks(
    agent: Agent,
    stored: Iterable[StoredGame],
    db: Store | str | Path | None = None,
    progress: Callable[[int], None] | None = None,
    on_total: Callable[[int], None] | None = None,
) -> dict[int, GameLuck]:
    """{game id: its luck by `agent`} for every stored backgammon game; with `db` (a path, or an open writable
    Store), read from and written to its cache (only the games it lacks are valued). `on_total(n)` is told how many
    games need valuing, before any is."""
    wanted = [g for g in stored if is_backgammon(g.game)]
    key = evaluator_key(agent)
    cached: dict[int, tuple[float, float, int]] = {}
    owned = db is not None and not isinstance(db, Store)
    store = Store(db) if owned else db  # writable: the cache is written as it is filled
    try:
        if store is not None:
            cached = store.lucks(key, [g.id for g in wanted])
        todo = [g for g in wanted if g.id not in cached]
        if on_total is not None:
            on_total(len(todo))
        made = {name: GameSpec.parse(name).make() for name in {g.game for g in todo}}  # each spec's game, once
        for lo in range(0, len(todo), 50):  # the cache written every 50 games: an interrupted table keeps its work
            chunk = todo[lo : lo + 50]
            played = [(made[g.game], g.actions, len(g.opening)) for g in chunk]
            for g, luck in zip(chunk, games_luck(agent, played, progress), strict=True):
                cached[g.id] = (luck.luck[0], luck.luck[1], luck.rolls)
            if store is not None:
                store.record_lucks(key, [(g.id, *cached[g.id]) for g in chunk])
    finally:
        if owned and store is not None:
            store.close()
    return {g.id: GameLuck((cached[g.id][0], cached[g.id][1]), cached[g.id][2]) for g in wanted}


@dataclass(frozen=True)
class LuckLine:
    """One pair of agents' raw and luck-adjusted mean (ppg, or match share in matches) with standard errors."""

    games: int
    unit: str  # 'ppg' or 'match share'
    raw: tuple[float, float]  # (mean, s.e.)
    adjusted: tuple[float, float]
    luck: tuple[float, float]  # the first agent's mean net luck (L_a − L_b) and its s.e.

    @property
    def ratio(self) -> float:
        """Raw s.e. over adjusted s.e.: its square is how many times fewer games the adjusted result needs."""
        return self.raw[1] / self.adjusted[1] if self.adjusted[1] > 0 and self.raw[1] > 0 else math.nan


def luck_head_to_head(stored: Iterable[StoredGame], lucks: dict[int, GameLuck]) -> dict[tuple[str, str], LuckLine]:
    """Each pair of agents' backgammon games from the side of the first by name, raw and luck-adjusted; pairs are told
    apart by (run, pairing, pair) as `evaluate.head_to_head` does, so the errors are clustered the same way."""
    rows: dict[tuple[str, str], list[tuple[float, float, float, int | None]]] = {}
    pair_ids: dict[tuple[object, ...], int] = {}
    units: dict[tuple[str, str], str] = {}
    for g in stored:
        a, b = sorted(g.agents)
        if a == b or g.id not in lucks:
            continue
        seat = g.agents.index(a)
        match = "match=" in g.game
        result = g.score(seat) if match else g.payoffs[seat]
        pair = None if g.pair is None else pair_ids.setdefault((g.run, g.pairing, g.pair), len(pair_ids))
        luck = lucks[g.id]
        net = luck.luck[seat] - luck.luck[1 - seat]
        rows.setdefault((a, b), []).append((result, result - net, net, pair))
        units[(a, b)] = "match share" if match else "ppg"
    out = {}
    for key, r in sorted(rows.items()):
        pairs = [x[3] for x in r]
        out[key] = LuckLine(
            len(r),
            units[key],
            points_per_game([x[0] for x in r], pairs),
            points_per_game([x[1] for x in r], pairs),
            points_per_game([x[2] for x in r], pairs),
        )
    return out


def _pm(mean: float, se: float, unit: str = "ppg") -> str:
    if unit != "ppg":  # a match share: per cent (the net luck in MWC, signed)
        return f"{100 * mean + 0.0:+.1f}% ± {100 * se:.1f}%" if math.isfinite(se) else f"{100 * mean + 0.0:+.1f}%"
    return f"{mean + 0.0:+.3f} ± {se:.3f}" if math.isfinite(se) else f"{mean + 0.0:+.3f}"


def format_luck(lines: dict[tuple[str, str], LuckLine], evaluator: str) -> str:
    """One line per pair: raw and luck-adjusted ppg (or match share) ± s.e., and the s.e. ratio."""
    out = [f"luck-adjusted (luck by {evaluator}; ± one standard error, paired by shared dice)"]
    for (a, b), line in lines.items():
        ratio = f"  s.e. ÷{line.ratio:.1f} ({line.ratio**2:.1f}× fewer games)" if math.isfinite(line.ratio) else ""
        out.append(
            f"{a} vs {b}: {line.games} games  {line.unit} {_pm(*line.raw, line.unit)} raw,"
            f" {_pm(*line.adjusted, line.unit)} luck-adjusted  (net luck {_pm(*line.luck, line.unit)}){ratio}"
        )
    return "\n".join(out)
