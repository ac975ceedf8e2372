"""How a learner asks to have a checkpoint rated, without knowing who rates it.

Learners take an `evaluate` callback (`Evaluator`): they hand it an `EvalRequest` (the
checkpoint, the opponents, a seed) and get back an `EvalReport` (each match's W/D/L and
points, and the run's Elo by step where the rater fits one). The platform's rater is
`selfplay.arena.evaluate.ArenaEvaluator` (colour-swapped pairs in the arena, stored,
rated); tests and scripts may pass any callable. So training/ imports nothing from selfplay/.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Opponent:
    """One opponent of an evaluation: an agent spec, or another checkpoint of the same learner."""

    name: str  # the metrics key: the spec, or e.g. "vs_best"
    games: int  # games to play (even: colour-swapped pairs)
    spec: str | None = None  # an agent spec (`minimax`, `pubeval`, `alphabeta:depth=2`)
    checkpoint: Path | None = None  # or a checkpoint of this learner, played with the candidate's options


@dataclass(frozen=True)
class EvalRequest:
    """Rate `candidate` (a checkpoint written at `step`) against each opponent."""

    step: int  # the iteration (AlphaZero) or the games played (TD)
    candidate: Path
    opponents: tuple[Opponent, ...]
    seed: tuple[Any, ...]  # seed parts; opponent k's games are seeded from derive_seed(*seed, k)
    run: str  # names this evaluation's games in the store; opponent k's schedule is f"{run}:{k}"


@dataclass(frozen=True)
class MatchSummary:
    """The candidate's results against one opponent."""

    opponent: str
    wins: int
    draws: int
    losses: int
    points: float  # the candidate's payoffs summed
    losses_by_colour: tuple[int, int] = (0, 0)  # losses with the candidate as player 0 and as player 1
    # The luck-adjusted ppg and its standard error (backgammon with a luck evaluator: selfplay/arena/luck.py), and
    # the raw ppg's standard error beside it; None where no luck was taken.
    luck_ppg: tuple[float, float] | None = None
    ppg_se: float | None = None

    @property
    def games(self) -> int:
        """Games played."""
        return self.wins + self.draws + self.losses

    @property
    def score(self) -> float:
        """(wins + draws / 2) / games."""
        return (self.wins + 0.5 * self.draws) / self.games if self.games else 0.0

    @property
    def ppg(self) -> float:
        """Points per game."""
        return self.points / max(self.games, 1)

    def as_dict(self) -> dict[str, Any]:
        """For metrics.jsonl."""
        out = {"w": self.wins, "d": self.draws, "l": self.losses, "score": self.score, "ppg": self.ppg}
        if self.luck_ppg is not None:
            out.update(ppg_se=self.ppg_se, ppg_luck=self.luck_ppg[0], ppg_luck_se=self.luck_ppg[1])
        return out


@dataclass(frozen=True)
class EvalReport:
    """What an evaluation found."""

    matches: dict[str, MatchSummary]  # by Opponent.name
    elo: dict[int, tuple[float, float]] = field(default_factory=dict)  # the run's (Elo, ±95 %) by step
    baselines: dict[str, float] = field(default_factory=dict)  # the other agents' Elo on the same scale


Evaluator = Callable[[EvalRequest], EvalReport]
