"""Head-to-head statistics from W/D/L counts: score, Elo difference ± margin, LOS.

The standard formulas (as cutechess-cli and most engine testers print them):
- score s = (W + D/2) / N; Elo difference = -400 · log10(1/s − 1);
- per-game variance σ² = (W(1 − s)² + D(½ − s)² + L(0 − s)²) / N, so the score's standard
  error is σ/√N and the 95 % margin is half the Elo width of s ± 1.96 σ/√N;
- likelihood of superiority LOS = ½ (1 + erf((W − L) / √(2(W + L)))).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass


def elo_from_score(score: float) -> float:
    """The Elo difference that gives expected score `score` (±inf at 0 and 1)."""
    if score <= 0:
        return -math.inf
    if score >= 1:
        return math.inf
    return -400 * math.log10(1 / score - 1)


def score_from_elo(elo: float) -> float:
    """The expected score at Elo difference `elo` (logistic)."""
    return 1 / (1 + 10 ** (-elo / 400))


@dataclass(frozen=True)
class HeadToHead:
    """A's results against B."""

    wins: int
    draws: int
    losses: int

    @property
    def n(self) -> int:
        """Games."""
        return self.wins + self.draws + self.losses

    @property
    def score(self) -> float:
        """A's score fraction."""
        return (self.wins + 0.5 * self.draws) / self.n

    @property
    def variance(self) -> float:
        """Per-game variance of A's score."""
        s = self.score
        return (self.wins * (1 - s) ** 2 + self.draws * (0.5 - s) ** 2 + self.losses * s**2) / self.n

    @property
    def elo(self) -> float:
        """Elo difference A − B."""
        return elo_from_score(self.score)

    @property
    def margin(self) -> float:
        """Half-width of the 95 % interval of the Elo difference."""
        se = math.sqrt(self.variance / self.n)
        hi = elo_from_score(min(self.score + 1.96 * se, 1.0))
        lo = elo_from_score(max(self.score - 1.96 * se, 0.0))
        return (hi - lo) / 2

    @property
    def los(self) -> float:
        """Likelihood that A is stronger than B (draws carry no information)."""
        decisive = self.wins + self.losses
        if decisive == 0:
            return 0.5
        return 0.5 * (1 + math.erf((self.wins - self.losses) / math.sqrt(2 * decisive)))

    def summary(self) -> str:
        """One line: score, Elo ± margin, LOS.

        Draws alone carry no spread to take an interval from (the formula's margin would be 0), so a pairing
        with no decisive game says so instead of printing ± 0.0.
        """
        if self.n and self.draws == self.n:
            elo = f"Elo {self.elo + 0.0:+.1f} (every game drawn: no interval)"
        elif math.isfinite(self.elo):
            elo = f"Elo {self.elo + 0.0:+.1f} ± {self.margin:.1f}"
        else:
            elo = f"Elo {'+' if self.elo > 0 else '-'}inf (every game {'won' if self.elo > 0 else 'lost'})"
        return f"+{self.wins} ={self.draws} -{self.losses}  score {100 * self.score:.1f}%  {elo}  LOS {100 * self.los:.1f}%"


def clustered_mean(values: Sequence[float], clusters: Sequence[object]) -> tuple[float, float]:
    """(mean of `values`, its cluster-robust standard error): samples sharing a `clusters` key (the positions of one
    game, the two games of a colour-swapped pair) are not independent, so the error is taken over the clusters' sums.

    se² = G/(G−1) · Σ_g (S_g − n_g·mean)² / n² for G clusters with sums S_g of n_g values; with one value per
    cluster it is the usual s/√n, with equal-sized clusters the error of the cluster means. NaN below two clusters.
    """
    n = len(values)
    if n != len(clusters):
        raise ValueError(f"{n} values but {len(clusters)} cluster keys")
    if n == 0:
        return 0.0, math.nan
    mean = sum(values) / n
    sums: dict[object, list[float]] = {}
    for key, x in zip(clusters, values, strict=True):
        acc = sums.setdefault(key, [0.0, 0])
        acc[0] += x
        acc[1] += 1
    g = len(sums)
    if g < 2:
        return mean, math.nan
    var = g / (g - 1) * sum((total - count * mean) ** 2 for total, count in sums.values()) / n**2
    return mean, math.sqrt(var)


def points_per_game(points: Sequence[float], pairs: Sequence[int | None] = ()) -> tuple[float, float]:
    """(mean points per game, its standard error) of one side's payoffs (money play: cube × 1/2/3).

    The two games of a colour-swapped pair share their dice, so their results are not independent:
    when every game belongs to a complete pair (`pairs[i]` names game i's pair), the error is taken
    over the pairs (n/2 independent samples); otherwise over the games. NaN error below two samples.
    """
    n = len(points)
    sizes = Counter(pairs) if len(pairs) == n and None not in pairs else Counter()
    complete = len(sizes) >= 2 and all(v == 2 for v in sizes.values())
    return clustered_mean(points, pairs if complete else range(n))


def ppg_text(points: Sequence[float], pairs: Sequence[int | None] = ()) -> str:
    """'ppg +0.123 ± 0.045' (± one standard error)."""
    mean, se = points_per_game(points, pairs)
    return f"ppg {mean + 0.0:+.3f} ± {se:.3f}" if math.isfinite(se) else f"ppg {mean + 0.0:+.3f}"
