"""Gumbel root search (Danihelka et al., "Policy improvement by planning with Gumbel", ICLR 2022).

At the root, instead of PUCT: sample Gumbel noise g(a), consider the m actions with the largest
g(a) + logit(a) (Gumbel-top-k: m actions drawn without replacement from the prior), and spend the
simulations by **sequential halving**: in each of ⌈log2 m⌉ phases every remaining action gets an
equal share of visits, then the better half by g + logit + σ(q̂) goes on. The action played is the
survivor with the highest g + logit + σ(q̂); the policy target is the **improved policy**
softmax(logit + σ(completed q)), where unvisited actions take the mixed value v_mix.

    σ(q̂) = (c_visit + max_b N(b)) · c_scale · q̂        q̂: completed q min-max normalised to [0, 1]
    v_mix = (v̂ + Σ_b N(b) · Σ_{visited} π(a) q(a) / Σ_{visited} π(a)) / (1 + Σ_b N(b))

(c_visit = 50, c_scale = 0.1: the defaults of DeepMind's mctx library.) Interior nodes keep PUCT.
The functions here are pure (lists of floats per root action); mcts.search.TreeSearch uses them.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence


def considered_visits(m: int, n: int) -> list[int]:
    """For each of n simulations, the visit count an action must have to be chosen (sequential halving).

    Phase by phase (⌈log2 m⌉ of them, the considered set halving, never below 2), every considered action
    is brought up by max(1, ⌊n / (⌈log2 m⌉ · considered)⌋) visits; the schedule lists, simulation by
    simulation, the count the next visited action has before its visit.
    """
    if m <= 1:
        return list(range(n))
    phases = math.ceil(math.log2(m))
    sequence: list[int] = []
    visits = [0] * m
    considered = m
    while len(sequence) < n:
        extra = max(1, n // (phases * considered))
        for _ in range(extra):
            sequence.extend(visits[:considered])
            for i in range(considered):
                visits[i] += 1
        considered = max(2, considered // 2)
    return sequence[:n]


def gumbel_noise(k: int, rng: random.Random) -> list[float]:
    """k standard Gumbel samples, -log(-log(u)), from `rng`."""
    return [-math.log(-math.log(max(rng.random(), 1e-300))) for _ in range(k)]


def mixed_value(raw_value: float, priors: Sequence[float], q: Sequence[float], visits: Sequence[int]) -> float:
    """v_mix: the network's value mixed with the prior-weighted q of the visited actions (mover's view)."""
    total = sum(visits)
    mass = sum(p for p, n in zip(priors, visits, strict=True) if n > 0)
    if total == 0 or mass <= 0:
        return raw_value
    weighted = sum(p * v for p, v, n in zip(priors, q, visits, strict=True) if n > 0) / mass
    return (raw_value + total * weighted) / (1 + total)


def completed_q(raw_value: float, priors: Sequence[float], q: Sequence[float], visits: Sequence[int]) -> list[float]:
    """q(a) where visited, v_mix where not (mover's view, [-1, 1])."""
    v_mix = mixed_value(raw_value, priors, q, visits)
    return [v if n > 0 else v_mix for v, n in zip(q, visits, strict=True)]


def sigma(completed: Sequence[float], visits: Sequence[int], c_visit: float, c_scale: float) -> list[float]:
    """σ(q̂) per action: completed q min-max normalised to [0, 1], times (c_visit + max N) · c_scale."""
    lo, hi = min(completed), max(completed)
    scale = (c_visit + max(visits)) * c_scale
    if hi - lo < 1e-12:
        return [0.0 for _ in completed]
    return [scale * (v - lo) / (hi - lo) for v in completed]


def softmax(xs: Sequence[float]) -> list[float]:
    """The softmax of a list of floats (-inf gives 0)."""
    top = max(xs)
    es = [math.exp(x - top) if x > -math.inf else 0.0 for x in xs]
    total = sum(es)
    return [e / total for e in es]


def improved_policy(logits: Sequence[float], sig: Sequence[float]) -> list[float]:
    """softmax(logit + σ(completed q)) over the root actions: the policy target."""
    return softmax([lg + s for lg, s in zip(logits, sig, strict=True)])


def logits_of(priors: Sequence[float]) -> list[float]:
    """log π(a) (a zero prior counts as 1e-30)."""
    return [math.log(max(p, 1e-30)) for p in priors]
