"""Sequential probability ratio test on game pairs (pentanomial model, as in fishtest).

Each colour-swapped pair scores 0, ¼, ½, ¾ or 1 (its two game scores averaged). H0: Elo =
elo0, H1: Elo = elo1, logistic Elo (score = 1 / (1 + 10^(-elo/400))). For each hypothesis the
pair-score distribution is the maximum-likelihood one with that mean score (M. Van den
Bergh's method: p_i = p̂_i / (1 + λ(a_i − s)), λ by safeguarded Newton), and
    LLR = N · Σ p̂_i · log(p1_i / p0_i)
with p̂ the observed pair frequencies (each count regularised by 1e-3, as fishtest does).
The test stops when LLR leaves (ln(β/(1−α)), ln((1−β)/α)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from selfplay.arena.stats import score_from_elo

PAIR_SCORES = (0.0, 0.25, 0.5, 0.75, 1.0)


def mle_with_mean(probs: Sequence[float], scores: Sequence[float], mean: float) -> np.ndarray:
    """The distribution closest in likelihood to `probs` over `scores` whose mean is `mean`."""
    p = [float(x) for x in probs]
    a = [float(x) - mean for x in scores]
    if not (min(a) < 0 < max(a)):
        raise ValueError(f"mean {mean} must lie strictly inside the scores' range")
    lo, hi = -1 / max(a), -1 / min(a)  # 1 + λ a_i > 0 for every i
    lam = 0.0
    for _ in range(100):
        # f(λ) = Σ p_i a_i / (1 + λ a_i) is decreasing; its root is the Lagrange multiplier.
        f = sum(pi * ai / (1 + lam * ai) for pi, ai in zip(p, a, strict=True))
        if f > 0:
            lo = lam
        else:
            hi = lam
        df = -sum(pi * ai * ai / (1 + lam * ai) ** 2 for pi, ai in zip(p, a, strict=True))
        newton = lam - f / df if df < 0 else None
        nxt = newton if newton is not None and lo < newton < hi else (lo + hi) / 2
        if abs(nxt - lam) < 1e-15:
            break
        lam = nxt
    q = np.array([pi / (1 + lam * ai) for pi, ai in zip(p, a, strict=True)])
    return q / q.sum()


def llr(counts: Sequence[float], elo0: float, elo1: float, scores: Sequence[float] = PAIR_SCORES) -> float:
    """Log-likelihood ratio of H1 (elo1) against H0 (elo0) for outcome `counts` over `scores`."""
    n = np.asarray(counts, dtype=float) + 1e-3
    total = n.sum()
    p_hat = n / total
    p0 = mle_with_mean(p_hat, scores, score_from_elo(elo0))
    p1 = mle_with_mean(p_hat, scores, score_from_elo(elo1))
    return float(total * np.sum(p_hat * np.log(p1 / p0)))


@dataclass
class SPRT:
    """The test's state: pair counts and the bounds."""

    elo0: float = 0.0
    elo1: float = 10.0
    alpha: float = 0.05
    beta: float = 0.05

    def __post_init__(self) -> None:
        if not (0 < self.alpha < 1 and 0 < self.beta < 1):
            raise ValueError("--alpha and --beta must be between 0 and 1")
        if self.elo1 <= self.elo0:
            raise ValueError("--elo1 must be greater than --elo0")
        self.counts = [0, 0, 0, 0, 0]

    @property
    def lower(self) -> float:
        """Accept H0 below this LLR."""
        return math.log(self.beta / (1 - self.alpha))

    @property
    def upper(self) -> float:
        """Accept H1 above this LLR."""
        return math.log((1 - self.beta) / self.alpha)

    def add_pair(self, score_a: float) -> None:
        """Record one pair by A's total score over its two games (0, 0.5, 1, 1.5 or 2)."""
        k = int(round(score_a * 2))
        if not 0 <= k <= 4 or abs(score_a * 2 - k) > 1e-9:
            raise ValueError(f"a pair scores 0, 0.5, 1, 1.5 or 2; got {score_a}")
        self.counts[k] += 1

    @property
    def llr(self) -> float:
        """The current log-likelihood ratio."""
        return llr(self.counts, self.elo0, self.elo1)

    def verdict(self) -> str | None:
        """'H0', 'H1' or None while undecided."""
        value = self.llr
        if value <= self.lower:
            return "H0"
        if value >= self.upper:
            return "H1"
        return None


@dataclass
class MeanSPRT:
    """A sequential test on a mean (the luck-adjusted ppg of colour-swapped pairs): H0 mean = mu0, H1 mean = mu1.

    Each pair gives one value x (the mean of its two games' luck-adjusted results); the model is normal with the
    variance estimated from the pairs so far (the generalised SPRT, as fishtest's normalised tests do):
        LLR = n · (mu1 − mu0) · (x̄ − (mu0 + mu1) / 2) / s²
    with the bounds of `SPRT`. No verdict before `min_pairs` pairs (the variance is not known before).
    """

    mu0: float = 0.0
    mu1: float = 0.1
    alpha: float = 0.05
    beta: float = 0.05
    min_pairs: int = 20

    def __post_init__(self) -> None:
        if not (0 < self.alpha < 1 and 0 < self.beta < 1):
            raise ValueError("--alpha and --beta must be between 0 and 1")
        if self.mu1 <= self.mu0:
            raise ValueError("--ppg1 must be greater than --ppg0")
        self.values: list[float] = []

    lower = SPRT.lower
    upper = SPRT.upper

    def add_pair(self, value: float) -> None:
        """Record one pair's value (its two games' mean luck-adjusted result for A)."""
        self.values.append(float(value))

    @property
    def llr(self) -> float:
        """The current log-likelihood ratio (0 below two pairs or with no spread)."""
        n = len(self.values)
        if n < 2:
            return 0.0
        x = np.asarray(self.values)
        var = float(x.var(ddof=1))
        if var <= 0:
            return 0.0
        return n * (self.mu1 - self.mu0) * (float(x.mean()) - (self.mu0 + self.mu1) / 2) / var

    def verdict(self) -> str | None:
        """'H0', 'H1' or None while undecided (always None before `min_pairs` pairs)."""
        if len(self.values) < self.min_pairs:
            return None
        return SPRT.verdict(self)  # type: ignore[arg-type]
