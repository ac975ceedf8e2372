"""Replay a game and score every turn with an agent: loss, error class, luck (docs/analysis.md).

A game is analysed per *turn* (a complete move: a checkers multi-jump, a backgammon play). At
each turn start the candidates are `games.turns(state, distinct=True)`; the agent values each
candidate's afterstate from the mover's view, in payoff units:

- from `Evaluation.turns` when the agent's `evaluate(state)` gives them (minimax, td, gnubg);
- otherwise by `evaluate(afterstate)` (alpha-beta: a search from there), negated because the
  other side moves next; a terminal afterstate scores its payoff.

loss = best − played (≥ 0) in the game's unit: win-probability points for games with payoffs in
[-1, 1] and no dice (a value v maps to (v + 1) / 2, so loss = Δv / 2), equity in points per game
for backgammon. Error classes use gnubg's thresholds for equity (doubtful ≥ 0.04, bad ≥ 0.08,
very bad ≥ 0.16) and the same thresholds halved for win probability (cubeless equity ≈ 2p − 1).
Backgammon's luck of a roll is the roller's equity after it (best play) minus the average over
all the rolls that could have come, valued by a separate, cheaper agent (gnubg's luck analysis
is 0-ply too).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import games
from games import Game, State
from games.agent import Agent, Evaluation, is_cube_decision
from games.backgammon.equity import MatchEquityTable, equity_to_mwc, match_score_of
from games.base import GameResult, apply_all, split_turns

MARKS = ("doubtful", "bad", "very bad")
EQUITY_THRESHOLDS = (0.04, 0.08, 0.16)  # gnubg's defaults (set analysis threshold ...), equity per game
WIN_PROBABILITY_THRESHOLDS = (0.02, 0.04, 0.08)  # the same, in win-probability points (equity ≈ 2p − 1)
MWC_THRESHOLDS = WIN_PROBABILITY_THRESHOLDS  # a match: in match-winning chance (normalised equity ≈ 2 mwc − 1)
VALUE_UNITS = ("value", "equity")  # Evaluation units whose scores are values in payoff units


class AnalysisError(ValueError):
    """The game cannot be analysed with this agent (no values, no value for a play, ...)."""


def uses_equity(game: Game) -> bool:
    """Whether the game has dice or payoffs beyond ±1 (backgammon): luck, rolls and error rates are reported."""
    return game.has_chance or game.max_payoff > 1


def is_match(game: Game) -> bool:
    """Whether the game is a match (`game.cube.match_length`): values are match-winning chances."""
    return game.cube is not None and game.cube.match_length > 0


def unit_name(game: Game) -> str:
    """The unit of losses and of the value curve: 'match-winning chance', 'equity' or 'win probability'."""
    if is_match(game):
        return "match-winning chance"
    return "equity" if uses_equity(game) else "win probability"


def thresholds(game: Game) -> tuple[float, float, float]:
    """(doubtful, bad, very bad): the smallest loss of each class, in the game's unit."""
    if is_match(game):
        return MWC_THRESHOLDS
    return EQUITY_THRESHOLDS if uses_equity(game) else WIN_PROBABILITY_THRESHOLDS


def in_unit(game: Game, value: float) -> float:
    """A value (payoff units, any view; a match: 2 mwc − 1) in the game's unit: equity as is, else (v + 1) / 2."""
    if is_match(game):
        return (value + 1.0) / 2.0
    return value if uses_equity(game) else (value / game.max_payoff + 1.0) / 2.0


def terminal_value(state: State, player: int) -> float:
    """A terminal afterstate's value for `player`: its payoff, or in a cube game the points per cube value (±1, 2, 3)."""
    cube = state.cube
    result = cube.game_result if cube is not None else None
    if result is not None:
        points = result.points / max(1, result.cube_value)
        return points if result.winner == player else -points
    return float(state.returns()[player])


def match_values(state: State, values: Sequence[float]) -> list[float]:
    """Cubeless equities per cube value (the mover's, at a match state) as 2 mwc − 1, gnubg's linear mapping:
    winning the cube's points is the match-winning chance after a win of them, losing them after a loss."""
    view = state.cube
    assert view is not None
    met = MatchEquityTable.load()
    score = match_score_of(view, state.current_player)
    return [v if math.isinf(v) else 2.0 * equity_to_mwc(v, score, view.value, met) - 1.0 for v in values]


def mark_of(loss: float, limits: tuple[float, float, float]) -> str:
    """The error class of a loss: '', 'doubtful', 'bad' or 'very bad' (a hair of slack for rounding)."""
    mark = ""
    for name, limit in zip(MARKS, limits, strict=True):
        if loss >= limit - 1e-9:
            mark = name
    return mark


def check_evaluates(agent: Agent) -> None:
    """AnalysisError for an agent whose class gives no values at all (`evaluate` not implemented)."""
    if type(agent).evaluate is Agent.evaluate:
        raise AnalysisError(
            f"agent {agent.name!r} gives no values (it has no evaluate()); analyse with one that does, "
            "e.g. --agent minimax, alphabeta:depth=6, td:builtin or gnubg:ply=2"
        )


def score_turns(
    agent: Agent,
    state: State,
    candidates: Sequence[games.Turn],
    ev: Evaluation | None | bool = False,
    needed: set | None = None,
) -> list[float]:
    """Each candidate turn's value for the mover of `state`, in payoff units (see the module docstring).

    `ev` is the agent's evaluation of `state` when the caller has it already (False: ask for it).
    With `needed` (afterstate keys), candidates the agent's evaluation left out (a search's move
    filter pruned them) are valued only if needed — the played move, as gnubg's analysis does —
    and the others are -inf; without it (or when the evaluation ranks no turns) every one is valued.
    """
    mover = state.current_player
    if ev is False:
        ev = agent.evaluate(state)
    if ev is None or ev is True:
        raise AnalysisError(f"agent {agent.name!r} gives no value for the position {state.key()!r}")
    scored: dict[Any, float] = {}
    if ev.unit in VALUE_UNITS:
        plies = ev.turn_plies or (0,) * len(ev.turns)
        for (actions, score), ply in zip(ev.turns, plies, strict=True):
            if ply == plies[0]:  # values of one depth only: the filter's dropped plays are valued like any other
                scored.setdefault(apply_all(state, actions).key(), float(score))
    lazy = needed is not None and bool(scored)
    values = []
    for t in candidates:
        after = t.afterstate
        k = after.key()
        if k in scored:
            values.append(scored[k])
        elif after.is_terminal():
            values.append(terminal_value(after, mover))
        elif lazy and k not in needed:  # type: ignore[operator]
            values.append(-math.inf)  # pruned by the agent's search and not played: worse than its best
        elif after.is_chance() and (e := agent.evaluate(after)) is not None and e.value is not None:
            values.append(-float(e.value))  # the value for the player about to roll: the mover's opponent
        elif after.is_chance():
            raise AnalysisError(
                f"agent {agent.name!r} gave no value for the play {state.turn_to_string(t.actions)!r} and cannot"
                " value a position before the dice; analyse with an agent that scores every play (td, gnubg)"
            )
        else:
            e = agent.evaluate(after)
            if e is None or e.value is None:
                raise AnalysisError(f"agent {agent.name!r} gives no value after {state.turn_to_string(t.actions)!r}")
            values.append(float(e.value) if after.current_player == mover else -float(e.value))
    return values


def roll_luck(agent: Agent, chance: State, outcome: int) -> tuple[int, float]:
    """(the player who moves after the roll, the roll's luck for that player): gnubg's definition.

    Luck = the roller's equity after the roll (best play) minus its average over every outcome
    by probability. At the opening roll the outcome also decides who moves; each outcome is
    valued from the actual mover's view, so the average is ~0 and the luck is the equity gained.
    """
    after = chance.apply(outcome)
    roller = after.current_player
    total = 0.0
    actual = 0.0
    outcomes = chance.chance_outcomes()
    states = [chance.apply(o) for o, _ in outcomes]
    open_ = [s for s in states if not s.is_terminal()]
    evs = iter(agent.evaluate_many(open_))  # one engine call where the agent batches (gnubg)
    for (o, p), s in zip(outcomes, states, strict=True):
        if s.is_terminal():
            v = terminal_value(s, roller)
        else:
            v = max(score_turns(agent, s, games.turns(s, distinct=True), next(evs), needed=set()))
            if s.current_player != roller:
                v = -v
        total += p * v
        if o == outcome:
            actual = v
    return roller, actual - total


@dataclass
class MoveAnalysis:
    """One turn of the game, scored."""

    ply: int  # the turn's number in the game, 1 first (each side's move counts)
    player: int
    move: str  # the turn played, in the game's notation
    best: str  # the agent's best turn
    loss: float  # best − played, ≥ 0, in the game's unit
    mark: str  # '', 'doubtful', 'bad' or 'very bad'
    played: float  # the played turn's value for the mover, in the game's unit
    best_value: float  # the best turn's value for the mover, in the game's unit
    value0: float  # the position after the move, for player 0, in the game's unit (the curve)
    candidates: int  # distinct turns there were to choose from (1: forced)
    dice: str = ""  # backgammon: the roll played ('31')
    luck: float | None = None  # backgammon: the luck of the roll before this move, for the mover
    game_number: int = 0  # a match: which game of it the move is in, from 0
    cube: int = 1  # the cube's value at the move (equities are per cube value: normalised)
    cube_action: bool = False  # a cube decision (double or roll, take, drop or beaver), not a checker play

    @property
    def forced(self) -> bool:
        """Whether there was one possible turn only."""
        return self.candidates <= 1


@dataclass
class Analysis:
    """A game analysed: the scored turns and what the summary needs."""

    game: Game
    agent: str
    unit: str
    thresholds: tuple[float, float, float]
    moves: list[MoveAnalysis] = field(default_factory=list)
    start_value0: float = 0.0  # the start position for player 0, in the game's unit
    names: tuple[str, str] = ("player 0", "player 1")
    luck_agent: str | None = None
    result: str = ""
    source: str = ""
    notes: list[str] = field(default_factory=list)  # e.g. cube decisions skipped (the agent gave no cube equities)
    game_results: dict[int, str] = field(default_factory=dict)  # a match: each game that ended within it (from 0)

    def summary(self) -> dict[str, Any]:
        """Per player: moves, unforced, errors by class, total and average loss (per unforced move), luck."""
        players = []
        for p in (0, 1):
            mine = [m for m in self.moves if m.player == p]
            unforced = [m for m in mine if not m.forced]
            total = sum(m.loss for m in mine)
            row: dict[str, Any] = {
                "player": p,
                "name": self.names[p],
                "moves": len(mine),
                "unforced": len(unforced),
                "errors": {name: sum(m.mark == name for m in mine) for name in MARKS},
                "total_loss": total,
                "average_loss": total / len(unforced) if unforced else 0.0,
            }
            if self.unit == "match-winning chance":
                row["error_rate_mwc"] = 100.0 * row["average_loss"]  # percent of match-winning chance a move
            elif self.unit == "equity":
                row["error_rate_mp"] = 1000.0 * row["average_loss"]  # normalised: equities are per cube value
            if self.game.has_chance:  # luck in cubeless equity per cube value (a match's too)
                lucks = [m.luck for m in mine if m.luck is not None]
                row["luck"] = sum(lucks) if lucks else None
                row["luck_rate_mp"] = 1000.0 * sum(lucks) / len(lucks) if lucks else None
            players.append(row)
        return {
            "game": self.game.name,
            "agent": self.agent,
            "luck_agent": self.luck_agent,
            "unit": self.unit,
            "thresholds": dict(zip(MARKS, self.thresholds, strict=True)),
            "result": self.result,
            "players": players,
        }

    def to_json(self) -> dict[str, Any]:
        """{"moves": [{"ply", "player", "move", "best", "loss", "mark", ...}], "summary": {...}}."""
        moves = []
        for m in self.moves:
            row = asdict(m)
            row["forced"] = m.forced
            if not self.game.has_chance:
                del row["dice"], row["luck"]
            if self.game.cube is None:
                del row["game_number"], row["cube"], row["cube_action"]
            moves.append(row)
        return {"moves": moves, "summary": self.summary()}


def analyse(
    game: Game,
    start: State,
    actions: Sequence[int],
    agent: Agent,
    agent_name: str | None = None,
    luck_agent: Agent | None = None,
    names: tuple[str, str] | None = None,
    progress: Callable[[int], None] | None = None,
) -> Analysis:
    """Score every turn of the game from `start` by `actions` (see the module docstring).

    `luck_agent` values the rolls for luck (games with dice; None: no luck figures). `progress`
    is called with 1 after each turn (a progress bar's update).
    """
    check_evaluates(agent)
    if luck_agent is not None:
        check_evaluates(luck_agent)
    limits = thresholds(game)
    out = Analysis(
        game,
        agent_name or agent.name,
        unit_name(game),
        limits,
        names=names or tuple(game.player_names),  # type: ignore[arg-type]
        luck_agent=(luck_agent.name if luck_agent is not None else None),
    )
    # a value difference in the unit: win probability and match-winning chance are (v + 1) / 2
    scale = {"win probability": 0.5 / game.max_payoff, "match-winning chance": 0.5}.get(out.unit, 1.0)
    pending_luck: float | None = None
    pending_roller = -1
    skipped_cube = 0
    ply = 0
    final = start
    first = True
    for turn_start, turn in split_turns(start, actions):
        final = apply_all(turn_start, turn)
        ended = final.cube.game_result if final.cube is not None and not final.is_terminal() else None
        if ended is not None and _game_of(final) != _game_of(turn_start):  # a game of a match ended
            out.game_results[_game_of(turn_start)] = game_result_text(game, ended)
        if turn_start.is_chance():
            if luck_agent is not None and not final.is_chance() and not final.is_terminal() and len(turn) == 1:
                pending_roller, pending_luck = roll_luck(luck_agent, turn_start, turn[0])
            continue
        candidates = games.turns(turn_start, distinct=True)
        mover = turn_start.current_player
        cube_action = is_cube_decision(turn_start)
        if cube_action:
            cube_values = score_cube(agent, turn_start, candidates)
            if cube_values is None:
                skipped_cube += 1
                continue
            values = cube_values
        else:
            values = score_turns(agent, turn_start, candidates, needed={final.key()})
            if is_match(game):  # cubeless equities per cube value -> the match's scale, 2 mwc - 1
                values = match_values(turn_start, values)
        if first:  # the curve starts at the first decision (after the opening roll, as gnubg's does)
            out.start_value0 = in_unit(game, max(values) if mover == 0 else -max(values))
            first = False
        played_key = final.key()
        index = next((i for i, t in enumerate(candidates) if t.afterstate.key() == played_key), None)
        if index is None:  # a record that ends in the middle of a turn: nothing complete to score
            break
        best = max(range(len(values)), key=lambda i: (values[i], -i))
        if values[index] >= values[best]:  # the played turn is (one of) the best: name it
            best = index
        loss = max(0.0, (values[best] - values[index]) * scale)
        ply += 1
        played_value = in_unit(game, values[index])
        move = MoveAnalysis(
            ply=ply,
            player=mover,
            move=turn_start.turn_to_string(candidates[index].actions),
            best=turn_start.turn_to_string(candidates[best].actions),
            loss=loss,
            mark=mark_of(loss, limits) if len(candidates) > 1 else "",
            played=played_value,
            best_value=in_unit(game, values[best]),
            value0=played_value if mover == 0 else in_unit(game, -values[index]),
            candidates=len(candidates),
            cube_action=cube_action,
        )
        view = turn_start.cube
        if view is not None:
            move.game_number, move.cube = view.game_number, view.value
        dice = getattr(turn_start, "dice", None)
        if game.has_chance and dice:
            move.dice = "".join(map(str, dice[:2]))
        if pending_luck is not None and pending_roller == mover:
            move.luck = pending_luck
        pending_luck = None
        out.moves.append(move)
        if progress is not None:
            progress(1)
    out.result = final.result_text() if final.is_terminal() else out.game_results.get(_game_of(final) - 1, "")
    if skipped_cube:
        out.notes.append(f"{skipped_cube} cube decision{'s' if skipped_cube != 1 else ''} not analysed: "
                         f"{out.agent} gives no cube equities (td and gnubg agents do)")  # fmt: skip
    return out


def score_cube(agent: Agent, state: State, candidates: Sequence[games.Turn]) -> list[float] | None:
    """Each cube action's value for the mover of a cube decision, from the agent's cube equities; None without them.

    `Evaluation.cube` is from the doubler's view: no double -> "no double"; double -> the better of
    "double, take" and "double, drop" for the taker (the lower for the doubler); at the take decision the
    taker's take/drop (a beaver is valued as a take) are their negations. Match-winning chances p become
    2p - 1, the match's payoff scale; money points are divided by the cube's value (normalised, as the plays).
    """
    ev = agent.evaluate(state)
    cube = ev.cube if ev is not None else None
    needed = ("no double", "double, take", "double, drop")
    if not cube or any(k not in cube for k in needed):
        return None
    per = 1.0 if ev.cube_units == "mwc" else float(state.cube.value)
    e = {k: (2 * cube[k] - 1 if ev.cube_units == "mwc" else cube[k] / per) for k in needed}
    doubler = {"roll": e["no double"], "double": min(e["double, take"], e["double, drop"])}
    taker = {"take": -e["double, take"], "beaver": -e["double, take"], "drop": -e["double, drop"]}
    table = doubler if state.cube.decision == "double" else taker
    return [table[state.action_to_string(t.actions[0])] for t in candidates]


def game_result_text(game: Game, result: GameResult) -> str:
    """'O wins (X dropped the double, 1 point)', 'X wins (gammon, cube 2, 4 points)': a game of a match that ended."""
    win, lose = game.player_names[result.winner], game.player_names[1 - result.winner]
    pts = f"{result.points} point{'s' if result.points != 1 else ''}"
    if result.kind == "drop":
        return f"{win} wins ({lose} dropped the double, {pts})"
    cube = f", cube {result.cube_value}" if result.cube_value > 1 else ""
    if result.kind == "resign":  # `Game.resign_game`: a game of a match resigned, no step ended it
        return f"{win} wins ({lose} resigned{cube}, {pts})"
    return f"{win} wins ({result.kind if result.kind != 'single' else 'single game'}{cube}, {pts})"


def _game_of(state: State) -> int:
    """Which game of a match `state` is in, from 0 (0 without the cube)."""
    return state.cube.game_number if state.cube is not None else 0


def count_turns(start: State, actions: Sequence[int]) -> int:
    """Decision turns in the game (the progress bar's total)."""
    return sum(1 for s, _ in split_turns(start, actions) if not s.is_chance())
